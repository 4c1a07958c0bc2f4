#include "scenarios/scenario.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace molesim::scenarios {

std::string one_line(const std::string& t) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(t.size());
  auto esc = [&](unsigned char c) { out += "\\x"; out += hex[c >> 4]; out += hex[c & 15]; };
  for (std::size_t i = 0; i < t.size();) {
    const auto c = static_cast<unsigned char>(t[i]);
    if (c == '\n') { out += "\\n"; ++i; continue; }
    if (c == '\r') { out += "\\r"; ++i; continue; }
    if (c == '\t') { out += "\\t"; ++i; continue; }
    if (c < 0x20 || c == 0x7f) { esc(c); ++i; continue; }
    if (c < 0x80) { out += static_cast<char>(c); ++i; continue; }
    // a well-formed UTF-8 sequence (no overlongs, no surrogates, <= U+10FFFF) is kept as it is
    std::size_t len = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    bool ok = len > 0 && i + len <= t.size();
    for (std::size_t k = 1; ok && k < len; ++k) ok = (static_cast<unsigned char>(t[i + k]) & 0xc0) == 0x80;
    if (ok && len == 3) {
      const auto c1 = static_cast<unsigned char>(t[i + 1]);
      ok = !(c == 0xe0 && c1 < 0xa0) && !(c == 0xed && c1 >= 0xa0);
    }
    if (ok && len == 4) {
      const auto c1 = static_cast<unsigned char>(t[i + 1]);
      ok = !(c == 0xf0 && c1 < 0x90) && !(c == 0xf4 && c1 >= 0x90);
    }
    if (!ok) { esc(c); ++i; continue; }
    out.append(t, i, len);
    i += len;
  }
  return out;
}

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}
std::string fmt_int(double v) { return std::to_string(static_cast<long long>(v)); }  // e.g. a seed's 4294967295

std::string allowed(const KeySpec& k) {
  switch (k.type) {
    case KType::Float: return "a number in [" + fmt(k.min) + ", " + fmt(k.max) + "]" + (k.unit.empty() ? "" : " " + k.unit);
    case KType::Int: return "an integer in [" + fmt_int(k.min) + ", " + fmt_int(k.max) + "]";
    case KType::Bool: return "true or false";
    case KType::FloatList: return "a list of numbers in [" + fmt(k.min) + ", " + fmt(k.max) + "]" + (k.unit.empty() ? "" : " " + k.unit);
    case KType::String: {
      if (k.choices.empty()) return "a string";  // free text, e.g. a file name
      std::string s = "one of ";
      for (std::size_t c = 0; c < k.choices.size(); ++c) s += (c ? ", \"" : "\"") + k.choices[c] + "\"";
      return s;
    }
  }
  return "";
}

// A user's key or value in a message: long ones shortened, so the message stays a readable line.
std::string clip(const std::string& v) {
  if (v.size() <= 120) return v;
  std::size_t cut = 100;
  while (cut > 0 && (static_cast<unsigned char>(v[cut]) & 0xc0) == 0x80) --cut;  // not inside a UTF-8 sequence
  return v.substr(0, cut) + "...(" + std::to_string(v.size()) + " bytes)";
}

std::string show(const toml::node& n) {
  std::ostringstream os;
  if (n.is_string()) os << '"' << *n.value<std::string>() << '"';
  else if (n.is_table()) os << "a table";
  else if (n.is_array()) os << *n.as_array();
  else if (auto* v = n.as_floating_point()) os << v->get();
  else if (auto* vi = n.as_integer()) os << vi->get();
  else if (auto* vb = n.as_boolean()) os << (vb->get() ? "true" : "false");
  else os << "a value";
  return clip(os.str());
}

// Convert and range-check one TOML node against its spec.
Value convert(const KeySpec& k, const toml::node& n, const std::string& where) {
  auto bad = [&](const std::string& why) {
    return InputError(where + ": " + k.key + " = " + show(n) + ": " + why + "; allowed: " + allowed(k));
  };
  auto num = [&](const toml::node& x, double& out) {
    if (auto* f = x.as_floating_point()) { out = f->get(); return true; }
    if (auto* i = x.as_integer()) { out = static_cast<double>(i->get()); return true; }
    return false;
  };
  switch (k.type) {
    case KType::Float: {
      double v;
      if (!num(n, v)) throw bad("not a number");
      if (!std::isfinite(v) || v < k.min || v > k.max) throw bad("out of range");
      return v;
    }
    case KType::Int: {
      auto* i = n.as_integer();
      if (!i) throw bad("not an integer");
      const double v = static_cast<double>(i->get());
      if (v < k.min || v > k.max) throw bad("out of range");
      return static_cast<long>(i->get());
    }
    case KType::Bool: {
      auto* b = n.as_boolean();
      if (!b) throw bad("not a boolean");
      return b->get();
    }
    case KType::String: {
      auto* s = n.as_string();
      if (!s) throw bad("not a string");
      if (!k.choices.empty() && std::find(k.choices.begin(), k.choices.end(), s->get()) == k.choices.end())
        throw bad("not a valid choice");
      return s->get();
    }
    case KType::FloatList: {
      auto* a = n.as_array();
      if (!a) throw bad("not a list");
      if (a->empty()) throw bad("empty list");
      std::vector<double> out;
      for (const auto& e : *a) {
        double v;
        if (!num(e, v)) throw bad("element is not a number");
        if (!std::isfinite(v) || v < k.min || v > k.max) throw bad("element out of range");
        out.push_back(v);
      }
      return out;
    }
  }
  throw bad("unsupported");
}

std::size_t index_of(const std::string& key) {
  const auto& s = schema();
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s[i].key == key) return i;
  return s.size();
}

void unknown(const std::string& key, const std::string& where) {
  // keys that were removed: say what replaced them
  if (key == "mole.slice_thickness")
    throw InputError(where + ": mole.slice_thickness was removed: the slice thickness b of the bed, the mole and every "
                     "projectile is derived from the disc masses, b = m/(rho_s pi r^2); allowed: set material.grain_density "
                     "(kg/m^3, default 2650) instead");
  throw InputError(where + ": unknown key '" + clip(key) + "' (did you mean '" + closest_key(key.substr(0, 200)) + "'?)");
}

void apply_table(Scenario& sc, const toml::table& t, const std::string& prefix, const std::string& where) {
  for (auto&& [k, node] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (node.is_table() && !find_key(key)) {  // a table given for a key is a type error (below)
      // only a prefix of a schema key can be a table: this also bounds the recursion (a dotted header
      // of 100,000 parts is an unknown key here, not 100,000 stack frames)
      const std::string dotted = key + ".";
      const bool known = std::any_of(schema().begin(), schema().end(),
                                      [&](const KeySpec& spec) { return spec.key.compare(0, dotted.size(), dotted) == 0; });
      const toml::table& sub = *node.as_table();
      if (!known) unknown(sub.empty() ? key : dotted + std::string(sub.begin()->first.str()), where);
      apply_table(sc, sub, key, where);
      continue;
    }
    const KeySpec* spec = find_key(key);
    if (!spec) unknown(key, where);
    sc.set_value(key, convert(*spec, node, where), where);
  }
}

std::string toml_value(const Value& v) {
  std::ostringstream os;
  os.precision(17);
  std::visit([&](const auto& x) {
    using T = std::decay_t<decltype(x)>;
    if constexpr (std::is_same_v<T, double>) {
      toml::value<double> tv(x);
      os << tv;
    } else if constexpr (std::is_same_v<T, long>) {
      os << x;
    } else if constexpr (std::is_same_v<T, bool>) {
      os << (x ? "true" : "false");
    } else if constexpr (std::is_same_v<T, std::string>) {
      os << toml::value<std::string>(x);
    } else {
      toml::array a;
      for (double d : x) a.push_back(d);
      os << a;
    }
  }, v);
  return os.str();
}

}  // namespace

const KeySpec* find_key(const std::string& key) {
  const std::size_t i = index_of(key);
  return i < schema().size() ? &schema()[i] : nullptr;
}

std::string closest_key(const std::string& key) {
  std::string best;
  std::size_t bd = static_cast<std::size_t>(-1);
  for (const auto& k : schema()) {
    const std::size_t d = edit_distance(key, k.key);
    if (d < bd) { bd = d; best = k.key; }
  }
  return best;
}

Scenario Scenario::defaults() {
  Scenario s;
  for (const auto& k : schema()) s.values_.push_back(k.def);
  s.origin = "<defaults>";
  return s;
}

namespace {
// toml++ builds, and later destroys, one nested table per part of a dotted key, recursively: a key
// of ~100,000 parts (a 200 kB line) overflows the stack (found by tests/fuzz/fuzz_scenario's
// regressions; under ASan 20,000 parts suffice).  Scenario keys have at most 3 parts, so a line
// whose key part - a [table] header, the text before '=', and any inline table - has more than 64
// dots is refused before parsing.  Dots in plain values (floats, strings) are not counted.
void check_key_depth(const std::string& text, const std::string& origin) {
  std::size_t pos = 0, line = 1;
  while (pos < text.size()) {
    std::size_t e = text.find('\n', pos);
    if (e == std::string::npos) e = text.size();
    const std::string_view l(text.data() + pos, e - pos);
    const std::size_t first = l.find_first_not_of(" \t");
    std::size_t dots = 0;
    if (first != std::string_view::npos && l[first] == '[') {
      dots = static_cast<std::size_t>(std::count(l.begin(), l.end(), '.'));
    } else {
      const std::size_t eq = l.find('=');
      const std::string_view key = l.substr(0, eq), value = eq == std::string_view::npos ? std::string_view{} : l.substr(eq);
      dots = static_cast<std::size_t>(std::count(key.begin(), key.end(), '.'));
      if (value.find('{') != std::string_view::npos) dots += static_cast<std::size_t>(std::count(value.begin(), value.end(), '.'));
    }
    if (dots > 64)
      throw InputError(origin + ":" + std::to_string(line) + ": a key of " + std::to_string(dots + 1) +
                       " dotted parts; allowed: the scenario keys (docs/scenarios.md), at most 3 parts");
    pos = e + 1;
    ++line;
  }
}
}  // namespace

Scenario Scenario::from_string(const std::string& text, const std::vector<std::string>& sets, const std::string& origin) {
  Scenario sc = defaults();
  sc.origin = origin;
  check_key_depth(text, origin);
  toml::table t;
  try {
    t = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin << ":" << e.source().begin.line << ":" << e.source().begin.column << ": TOML syntax error: " << e.description();
    throw InputError(os.str());
  }
  apply_table(sc, t, "", origin);
  for (const auto& a : sets) sc.set(a);
  return sc;
}

Scenario Scenario::load_file(const std::string& path, const std::vector<std::string>& sets) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError("scenario file '" + path + "' does not exist; allowed: a TOML file");
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError("scenario file '" + path + "' is not a regular file; allowed: a TOML file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("scenario file '" + path + "' cannot be read (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError("scenario file '" + path + "' cannot be read (" + std::strerror(errno) + ")");
  return from_string(ss.str(), sets, path);
}

void Scenario::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--set '" + clip(assignment) + "': expected key=value");
  const std::string key = assignment.substr(0, eq);
  const std::string val = assignment.substr(eq + 1);
  const KeySpec* spec = find_key(key);
  if (!spec) unknown(key, "--set");
  check_key_depth("v = " + val, "--set " + key);
  toml::table t;
  try {
    t = toml::parse("v = " + val);
  } catch (const toml::parse_error&) {
    t = toml::table{};
    t.insert("v", val);  // bare word: a string
  }
  set_value(key, convert(*spec, *t.get("v"), "--set"), "--set");
}

void Scenario::set_value(const std::string& key, const Value& v, const std::string&) {
  const std::size_t i = index_of(key);
  values_.at(i) = v;
}

const Value& Scenario::get(const std::string& key) const {
  const std::size_t i = index_of(key);
  if (i >= values_.size()) throw std::logic_error("scenario key not in schema: " + key);
  return values_[i];
}

double Scenario::f(const std::string& key) const { return std::get<double>(get(key)); }
long Scenario::i(const std::string& key) const { return std::get<long>(get(key)); }
bool Scenario::b(const std::string& key) const { return std::get<bool>(get(key)); }
const std::string& Scenario::s(const std::string& key) const { return std::get<std::string>(get(key)); }
const std::vector<double>& Scenario::fl(const std::string& key) const { return std::get<std::vector<double>>(get(key)); }

std::string Scenario::to_toml() const {
  // group by section (everything before the last dot)
  std::ostringstream os;
  std::string section = "\x01";
  const auto& s = schema();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto dot = s[i].key.rfind('.');
    const std::string sec = s[i].key.substr(0, dot);
    if (sec != section) {
      os << (i ? "\n" : "") << "[" << sec << "]\n";
      section = sec;
    }
    os << s[i].key.substr(dot + 1) << " = " << toml_value(values_[i]) << "\n";
  }
  return os.str();
}

}  // namespace molesim::scenarios

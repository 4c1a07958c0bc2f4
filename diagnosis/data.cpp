#include "diagnosis/data.hpp"

#include <H5Cpp.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <toml++/toml.h>

#include "io/h5.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::diagnosis {

using scenarios::InputError;
namespace h5 = io::h5;

void validate(const MeasuredRun& r, const std::string& where) {
  if (r.command != "impact" && r.command != "hammer")
    throw InputError(where + ": command = '" + r.command + "': allowed impact, hammer");
  for (std::size_t k = 0; k < r.stroke_depth.size(); ++k)
    if (!std::isfinite(r.stroke_depth[k]))
      throw InputError(where + ": stroke_depth of stroke " + std::to_string(k + 1) + " is not finite");
  // a stroke log (depth after each stroke, no time series): what a mole team has from a hammering run
  const bool stroke_log = r.t.empty() && r.depth.empty() && !r.stroke_depth.empty();
  if (stroke_log) {
    if (r.command != "hammer") throw InputError(where + ": a stroke log (stroke_depth without t and depth) needs command = 'hammer'");
    if (r.stroke_depth.size() < 2)
      throw InputError(where + ": the stroke log has " + std::to_string(r.stroke_depth.size()) + " stroke, need at least 2");
    if (!r.velocity.empty() || !r.acceleration.empty())
      throw InputError(where + ": velocity or acceleration without t: allowed only with a time series (t and depth)");
  }
  if (!stroke_log && r.t.size() < 3) throw InputError(where + ": t has " + std::to_string(r.t.size()) + " samples, need at least 3");
  if (r.depth.size() != r.t.size())
    throw InputError(where + ": depth has " + std::to_string(r.depth.size()) + " samples, t has " + std::to_string(r.t.size()));
  auto same = [&](const std::vector<double>& v, const char* name) {
    if (!v.empty() && v.size() != r.t.size())
      throw InputError(where + ": " + name + " has " + std::to_string(v.size()) + " samples, t has " + std::to_string(r.t.size()));
  };
  same(r.velocity, "velocity");
  same(r.acceleration, "acceleration");
  auto finite = [&](const std::vector<double>& v, const char* name) {
    for (std::size_t k = 0; k < v.size(); ++k)
      if (!std::isfinite(v[k])) throw InputError(where + ": " + name + " of sample " + std::to_string(k) + " is not finite");
  };
  finite(r.velocity, "velocity");
  finite(r.acceleration, "acceleration");
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    if (!std::isfinite(r.t[k]) || !std::isfinite(r.depth[k]))
      throw InputError(where + ": sample " + std::to_string(k) + " is not finite");
    if (k > 0 && !(r.t[k] > r.t[k - 1]))
      throw InputError(where + ": time is not increasing at sample " + std::to_string(k) + " (t = " + std::to_string(r.t[k]) + " s after " + std::to_string(r.t[k - 1]) + " s)");
  }
  for (const auto& s : r.set) {
    if (s.find('=') == std::string::npos) throw InputError(where + ": set entry '" + s + "': expected key=value");
  }
  if (r.command == "hammer" && r.stroke_depth.empty() && r.depth.empty())
    throw InputError(where + ": a hammer run needs depth or stroke_depth");
  if (std::isfinite(r.noise_sigma) && r.noise_sigma > 1.0)
    throw InputError(where + ": noise_sigma = " + std::to_string(r.noise_sigma) + " m: allowed [0, 1] m");
  if (r.acceleration_noise_sigma >= 0 && r.acceleration.empty())
    throw InputError(where + ": acceleration_noise_sigma without an acceleration column: allowed only with acceleration data");
}

// ---- HDF5 ----------------------------------------------------------------------------------------

namespace {
// A stored noise_sigma (m): a standard deviation, so finite and >= 0; above 1 m it is not a depth noise.
// (MeasuredRun::noise_sigma < 0 means "not given": a negative or NaN one must not pass as that.)
double given_noise_sigma(double v, const std::string& where) {
  if (!std::isfinite(v) || v < 0.0 || v > 1.0) {
    std::ostringstream os;
    os << where << " = " << v << ": allowed a standard deviation in [0, 1] m";
    throw InputError(os.str());
  }
  return v;
}

// A stored acceleration_noise_sigma (m/s^2): finite, >= 0, at most 1e6 m/s^2 (~1e5 g).
double given_accel_sigma(double v, const std::string& where) {
  if (!std::isfinite(v) || v < 0.0 || v > 1e6) {
    std::ostringstream os;
    os << where << " = " << v << ": allowed a standard deviation in [0, 1e6] m/s^2";
    throw InputError(os.str());
  }
  return v;
}

std::vector<std::string> read_string_array(const H5::Group& g, const std::string& name) {
  H5::Attribute a = g.openAttribute(name);
  H5::DataType type = a.getDataType();
  std::vector<std::string> out;
  const hssize_t n = a.getSpace().getSimpleExtentNpoints();
  if (type.getClass() != H5T_STRING) throw InputError("attribute '" + name + "' is not a string array");
  if (n == 0) return out;
  H5::StrType st = a.getStrType();
  if (st.isVariableStr()) {
    std::vector<char*> buf(static_cast<std::size_t>(n), nullptr);
    a.read(st, buf.data());
    for (auto* p : buf) out.emplace_back(p ? p : "");
    H5::DataSet::vlenReclaim(buf.data(), st, a.getSpace());
  } else {
    const std::size_t len = st.getSize();
    std::vector<char> buf(len * static_cast<std::size_t>(n));
    a.read(st, buf.data());
    for (hssize_t k = 0; k < n; ++k) {
      std::string s(buf.data() + k * len, len);
      out.push_back(s.substr(0, s.find('\0')));
    }
  }
  return out;
}

void write_string_array(H5::Group& g, const std::string& name, const std::vector<std::string>& v) {
  H5::StrType st(H5::PredType::C_S1, H5T_VARIABLE);
  hsize_t dims[1] = {v.size()};
  H5::DataSpace sp(1, dims);
  H5::Attribute a = g.createAttribute(name, st, sp);
  std::vector<const char*> p;
  for (const auto& s : v) p.push_back(s.c_str());
  if (!v.empty()) a.write(st, p.data());
}
}  // namespace

Dataset read_h5(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError("--data '" + path + "': no such file");
  Dataset d;
  d.origin = path;
  H5::H5File f;
  try {
    f.openFile(path, H5F_ACC_RDONLY);
  } catch (const H5::Exception&) {
    throw InputError("--data '" + path + "': not a readable HDF5 file");
  }
  H5::Group root = f.openGroup("/");
  for (hsize_t k = 0; k < root.getNumObjs(); ++k) {
    const std::string name = root.getObjnameByIdx(k);
    if (root.getObjTypeByIdx(k) != H5G_GROUP) continue;
    const std::string where = path + ":/" + name;
    H5::Group g = root.openGroup(name);
    MeasuredRun r;
    r.name = name;
    try {
      if (!g.attrExists("command")) throw InputError(where + ": attribute 'command' missing (impact or hammer)");
      r.command = h5::attr_str(g, "command");
      if (g.attrExists("set")) r.set = read_string_array(g, "set");
      if (g.attrExists("noise_sigma")) r.noise_sigma = given_noise_sigma(h5::attr_double(g, "noise_sigma"), where + ": attribute noise_sigma");
      if (g.attrExists("acceleration_noise_sigma"))
        r.acceleration_noise_sigma = given_accel_sigma(h5::attr_double(g, "acceleration_noise_sigma"), where + ": attribute acceleration_noise_sigma");
      // t and depth, or (a hammer's stroke log) stroke_depth alone
      const bool log_only = !h5::has(g, "t") && !h5::has(g, "depth") && h5::has(g, "stroke_depth");
      if (!log_only)
        for (const char* req : {"t", "depth"})
          if (!h5::has(g, req)) throw InputError(where + ": dataset '" + std::string(req) + "' missing (t and depth are required, or stroke_depth alone for a hammer's stroke log)");
      if (!log_only) {
        r.t = h5::read(g, "t");
        r.depth = h5::read(g, "depth");
      }
      if (h5::has(g, "velocity")) r.velocity = h5::read(g, "velocity");
      if (h5::has(g, "acceleration")) r.acceleration = h5::read(g, "acceleration");
      if (h5::has(g, "stroke_depth")) r.stroke_depth = h5::read(g, "stroke_depth");
    } catch (const H5::Exception& e) {
      throw InputError(where + ": unreadable (" + e.getDetailMsg() + ")");
    }
    validate(r, where);
    d.runs.push_back(std::move(r));
  }
  if (d.runs.empty()) throw InputError("--data '" + path + "': no run groups (one group per condition, see docs/diagnosis.md)");
  return d;
}

void write_h5(const std::string& path, const Dataset& d) {
  h5::AtomicH5 f(path);
  H5::Group root = f.root();
  h5::attr(root, "format", "molesim measured data v1 (docs/diagnosis.md)");
  for (const auto& r : d.runs) {
    H5::Group g = root.createGroup(r.name);
    h5::attr(g, "command", r.command);
    write_string_array(g, "set", r.set);
    if (r.noise_sigma >= 0.0) h5::attr(g, "noise_sigma", r.noise_sigma);
    if (r.acceleration_noise_sigma >= 0.0) h5::attr(g, "acceleration_noise_sigma", r.acceleration_noise_sigma);
    if (!r.t.empty() || r.stroke_depth.empty()) {  // a stroke log has neither
      h5::write(g, "t", r.t);
      h5::write(g, "depth", r.depth);
    }
    if (!r.velocity.empty()) h5::write(g, "velocity", r.velocity);
    if (!r.acceleration.empty()) h5::write(g, "acceleration", r.acceleration);
    if (!r.stroke_depth.empty()) h5::write(g, "stroke_depth", r.stroke_depth);
  }
  f.commit();
}

// ---- CSV + TOML manifest -------------------------------------------------------------------------

namespace {
// "depth [mm]" -> ("depth", factor to SI)
struct Column {
  std::string quantity;
  double factor = 1.0;
};

Column parse_header(const std::string& raw, const std::string& where) {
  std::string h = raw;
  while (!h.empty() && (h.back() == ' ' || h.back() == '\r')) h.pop_back();
  while (!h.empty() && h.front() == ' ') h.erase(h.begin());
  const auto lb = h.find('['), rb = h.find(']');
  if (lb == std::string::npos || rb == std::string::npos || rb < lb)
    throw InputError(where + ": column '" + h + "' has no unit; write e.g. 't [s]', 'depth [mm]'");
  std::string q = h.substr(0, lb), u = h.substr(lb + 1, rb - lb - 1);
  while (!q.empty() && q.back() == ' ') q.pop_back();
  static const std::map<std::string, std::map<std::string, double>> units = {
      {"t", {{"s", 1.0}, {"ms", 1e-3}, {"us", 1e-6}}},
      {"depth", {{"m", 1.0}, {"mm", 1e-3}, {"cm", 1e-2}}},
      {"stroke_depth", {{"m", 1.0}, {"mm", 1e-3}, {"cm", 1e-2}}},
      {"velocity", {{"m/s", 1.0}, {"mm/s", 1e-3}, {"cm/s", 1e-2}}},
      {"acceleration", {{"m/s^2", 1.0}, {"m/s2", 1.0}, {"g", 9.80665}}},
      {"stroke", {{"-", 1.0}, {"#", 1.0}, {"", 1.0}}},
      {"run", {{"-", 1.0}, {"#", 1.0}, {"", 1.0}}},
  };
  auto qi = units.find(q);
  if (qi == units.end()) throw InputError(where + ": unknown column '" + q + "': allowed t, depth, velocity, acceleration, stroke_depth, stroke, run");
  auto ui = qi->second.find(u);
  if (ui == qi->second.end()) {
    std::string allowed;
    for (const auto& [k, v] : qi->second) allowed += (allowed.empty() ? "" : ", ") + k;
    throw InputError(where + ": column '" + q + "' in unit '" + u + "': allowed " + allowed);
  }
  return {q, ui->second};
}

// A stroke log with a `run` column holds several hammering runs (sessions) one after the other: run j
// becomes its own condition, named "<name>_run<j>", with the manifest's sets and, from run 2 on,
// mole.initial_depth = the last depth of run j - 1 (a session starts where the one before ended).
std::vector<MeasuredRun> split_runs(const MeasuredRun& r, const std::vector<double>& run) {
  std::vector<MeasuredRun> out;
  for (std::size_t k = 0; k < run.size(); ++k) {
    if (k == 0 || run[k] != run[k - 1]) {
      MeasuredRun q = r;
      q.name = r.name + "_run" + std::to_string(static_cast<long>(run[k]));
      q.stroke_depth.clear();
      if (k > 0) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "mole.initial_depth=%.17g", r.stroke_depth[k - 1]);
        q.set.push_back(buf);
      }
      out.push_back(std::move(q));
    }
    out.back().stroke_depth.push_back(r.stroke_depth[k]);
  }
  return out;
}

std::vector<MeasuredRun> read_csv(const std::string& path, MeasuredRun r) {
  // a regular file only: a device (/dev/zero, a terminal, a FIFO) would never end or never answer
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError("'" + path + "': no such CSV file (a regular file is needed)");
  std::ifstream in(path);
  if (!in) throw InputError("'" + path + "': cannot open the CSV file");
  std::string line;
  if (!std::getline(in, line)) throw InputError("'" + path + "': empty CSV file (a header with units is needed)");
  std::vector<Column> cols;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cols.push_back(parse_header(cell, path + ":1"));
  }
  std::map<std::string, std::vector<double>> data;
  std::vector<std::string> seen;
  for (const auto& c : cols) {
    if (data.count(c.quantity)) throw InputError(path + ":1: column '" + c.quantity + "' appears twice");
    data[c.quantity];
  }
  // a time series (t, depth, ...) or a stroke log (stroke, depth: the depth after each stroke)
  const bool log = data.count("stroke") > 0;
  if (log && (data.count("velocity") || data.count("acceleration") || data.count("stroke_depth")))
    throw InputError(path + ":1: a stroke log (column 'stroke') has columns stroke, depth and optionally t (the time of each stroke); allowed no velocity, acceleration or stroke_depth");
  if (log && !data.count("depth")) throw InputError(path + ":1: a stroke log needs the column 'depth' (after each stroke)");
  if (!log && data.count("run")) throw InputError(path + ":1: column 'run' splits a stroke log into hammering runs; allowed only with the column 'stroke'");
  if (!log && (!data.count("t") || !data.count("depth"))) throw InputError(path + ":1: columns 't' and 'depth' are required (or 'stroke' and 'depth' for a stroke log)");
  long lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line == "\r" || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    std::size_t c = 0;
    while (std::getline(ss, cell, ',')) {
      if (c >= cols.size()) throw InputError(path + ":" + std::to_string(lineno) + ": more cells than the " + std::to_string(cols.size()) + " columns of the header");
      std::size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(cell, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      while (used < cell.size() && (cell[used] == ' ' || cell[used] == '\r')) ++used;
      if (used == 0 || used != cell.size() || !std::isfinite(v))
        throw InputError(path + ":" + std::to_string(lineno) + ": cell '" + cell + "' of column '" + cols[c].quantity + "' is not a finite number");
      data[cols[c].quantity].push_back(v * cols[c].factor);
      ++c;
    }
    if (c != cols.size()) throw InputError(path + ":" + std::to_string(lineno) + ": " + std::to_string(c) + " cells, the header has " + std::to_string(cols.size()));
  }
  if (log) {
    const std::vector<double>& st = data["stroke"];
    const bool runs = data.count("run") > 0;
    const std::vector<double> run = runs ? data["run"] : std::vector<double>(st.size(), 1.0);
    for (std::size_t k = 0; k < st.size(); ++k) {
      // the runs 1, 2, 3, ... in order; a new run's strokes go on counting or start again at 1
      if (run[k] != (k == 0 ? 1.0 : run[k - 1]) && !(k > 0 && run[k] == run[k - 1] + 1.0))
        throw InputError(path + ": stroke log row " + std::to_string(k + 1) + " has run " + std::to_string(run[k]) +
                         "; allowed the runs 1, 2, 3, ... in order, each a block of rows");
      const bool new_run = k > 0 && run[k] != run[k - 1];
      const bool ok = k == 0 ? st[k] == 1.0 : (st[k] == st[k - 1] + 1.0 || (new_run && st[k] == 1.0));
      if (!ok)
        throw InputError(path + ": stroke log row " + std::to_string(k + 1) + " has stroke " + std::to_string(st[k]) +
                         (runs ? "; allowed the strokes 1, 2, 3, ... in order, one row each (a new run may start again at 1)"
                               : "; allowed the strokes 1, 2, 3, ... in order, one row each"));
    }
    const std::vector<double>& ts = data["t"];
    for (std::size_t k = 1; k < ts.size(); ++k)
      if (!(ts[k] > ts[k - 1]))
        throw InputError(path + ": stroke log row " + std::to_string(k + 1) + ": time is not increasing (t = " + std::to_string(ts[k]) + " s)");
    r.stroke_depth = data["depth"];  // the time of each stroke is checked, not compared
    if (runs) return split_runs(r, run);
    return {r};
  }
  r.t = data["t"];
  r.depth = data["depth"];
  if (data.count("velocity")) r.velocity = data["velocity"];
  if (data.count("acceleration")) r.acceleration = data["acceleration"];
  if (data.count("stroke_depth")) {
    // stroke_depth has one value per stroke, not per sample: only the leading non-padded cells count
    r.stroke_depth = data["stroke_depth"];
  }
  return {r};
}
}  // namespace

Dataset read_csv_manifest(const std::string& manifest_path) {
  if (!std::filesystem::exists(manifest_path)) throw InputError("--data '" + manifest_path + "': no such file");
  toml::table tbl;
  try {
    tbl = toml::parse_file(manifest_path);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << manifest_path << ":" << e.source().begin.line << ": " << e.description();
    throw InputError(os.str());
  }
  Dataset d;
  d.origin = manifest_path;
  const auto dir = std::filesystem::path(manifest_path).parent_path();
  auto* runs = tbl["run"].as_array();
  if (!runs || runs->empty()) throw InputError(manifest_path + ": no [[run]] entries (each: name, file, command, set)");
  for (std::size_t k = 0; k < runs->size(); ++k) {
    const std::string where = manifest_path + ": run " + std::to_string(k + 1);
    auto* t = runs->get(k)->as_table();
    if (!t) throw InputError(where + ": expected a table");
    for (const auto& [key, v] : *t) {
      const std::string ks(key.str());
      if (ks != "name" && ks != "file" && ks != "command" && ks != "set" && ks != "noise_sigma" && ks != "acceleration_noise_sigma")
        throw InputError(where + ": unknown key '" + ks + "': allowed name, file, command, set, noise_sigma, acceleration_noise_sigma");
    }
    MeasuredRun r;
    auto name = (*t)["name"].value<std::string>();
    auto file = (*t)["file"].value<std::string>();
    if (!name) throw InputError(where + ": 'name' (string) missing");
    if (!file) throw InputError(where + ": 'file' (string, a CSV path relative to the manifest) missing");
    r.name = *name;
    r.command = (*t)["command"].value_or(std::string("impact"));
    if (auto* s = (*t)["set"].as_array()) {
      for (const auto& e : *s) {
        auto str = e.value<std::string>();
        if (!str) throw InputError(where + ": 'set' must be an array of \"key=value\" strings");
        r.set.push_back(*str);
      }
    }
    if (t->contains("noise_sigma")) {
      auto ns = (*t)["noise_sigma"].value<double>();
      if (!ns) throw InputError(where + ": noise_sigma must be a number (m): allowed [0, 1]");
      r.noise_sigma = given_noise_sigma(*ns, where + ": noise_sigma");
    }
    if (t->contains("acceleration_noise_sigma")) {
      auto ns = (*t)["acceleration_noise_sigma"].value<double>();
      if (!ns) throw InputError(where + ": acceleration_noise_sigma must be a number (m/s^2): allowed [0, 1e6]");
      r.acceleration_noise_sigma = given_accel_sigma(*ns, where + ": acceleration_noise_sigma");
    }
    const auto csv = (dir / *file).string();
    for (MeasuredRun& q : read_csv(csv, r)) {
      validate(q, where + " (" + csv + (q.name != r.name ? ", " + q.name : std::string()) + ")");
      d.runs.push_back(std::move(q));
    }
  }
  return d;
}

Dataset read_data(const std::string& path) {
  const auto ext = std::filesystem::path(path).extension().string();
  if (ext == ".h5" || ext == ".hdf5") return read_h5(path);
  if (ext == ".toml") return read_csv_manifest(path);
  throw InputError("--data '" + path + "': unknown extension '" + ext + "': allowed .h5, .hdf5 (HDF5 layout) or .toml (CSV manifest)");
}

}  // namespace molesim::diagnosis

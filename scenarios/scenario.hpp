#pragma once
// Scenario files: TOML, every key declared once in the schema (schema.cpp) with type, unit, range and
// documentation.  Loading = defaults <- file <- --set overrides, each key validated; unknown keys are
// rejected with the closest valid name.  The resolved scenario (every key) is what results store, so
// a run is reproducible from its result file.
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace molesim::scenarios {

// The text as one printable line: control characters (a newline in a quoted TOML key or a --set
// value) and bytes that are not UTF-8 are written as escapes (\n, \xff).
std::string one_line(const std::string& text);

// Bad input: the app prints the message on one line and exits with code 2.
struct InputError : std::runtime_error {
  explicit InputError(const std::string& what) : std::runtime_error(one_line(what)) {}
};

enum class KType { Float, Int, Bool, String, FloatList };
using Value = std::variant<double, long, bool, std::string, std::vector<double>>;

struct KeySpec {
  std::string key;     // dotted, e.g. "bed.width"
  KType type;
  Value def;
  double min = 0.0, max = 0.0;        // inclusive range for numbers (and list elements)
  std::vector<std::string> choices;   // for strings
  std::string unit;
  std::string doc;
};

const std::vector<KeySpec>& schema();
const KeySpec* find_key(const std::string& key);
std::string closest_key(const std::string& key);
std::string schema_markdown();   // docs/scenarios.md is generated from this

class Scenario {
 public:
  static Scenario load_file(const std::string& path, const std::vector<std::string>& sets = {});
  static Scenario from_string(const std::string& toml_text, const std::vector<std::string>& sets = {},
                              const std::string& origin = "<string>");
  static Scenario defaults();

  double f(const std::string& key) const;
  long i(const std::string& key) const;
  bool b(const std::string& key) const;
  const std::string& s(const std::string& key) const;
  const std::vector<double>& fl(const std::string& key) const;
  const Value& value(const std::string& key) const { return get(key); }

  // Apply one "key=value" override (value parsed as TOML, else taken as a string).
  void set(const std::string& assignment);
  void set_value(const std::string& key, const Value& v, const std::string& origin);
  std::string to_toml() const;   // the resolved scenario, every key
  std::string origin;            // file name

 private:
  std::vector<Value> values_;    // parallel to schema()
  const Value& get(const std::string& key) const;
};

}  // namespace molesim::scenarios

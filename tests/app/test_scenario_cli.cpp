// Scenario loading (scenarios/scenario.hpp) and the molesim binary's handling of bad input:
// unknown keys, out-of-range values and wrong types are rejected with messages naming the key, the
// value, the allowed range (and for unknown keys the closest valid key); the app prints one line on
// stderr and exits with code 2.
#include <catch2/catch.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "scenarios/effects_catalog.hpp"
#include "scenarios/scenario.hpp"

using molesim::scenarios::InputError;
using molesim::scenarios::Scenario;

namespace {

std::string error_of(const std::string& toml, const std::vector<std::string>& sets = {}) {
  try {
    Scenario::from_string(toml, sets);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("Scenario: unknown key names the key and the closest valid one", "[granular][scenario]") {
  const std::string msg = error_of("[bed]\nwidht = 0.3\n");
  INFO(msg);
  CHECK(has(msg, "unknown key 'bed.widht'"));
  CHECK(has(msg, "did you mean 'bed.width'"));
  const std::string msg2 = error_of("[material]\neta_m = 1e4\n");
  INFO(msg2);
  CHECK(has(msg2, "'material.eta_m'"));
  CHECK((has(msg2, "'material.eta_n'") || has(msg2, "'material.eta_t'")));
  const std::string msg3 = error_of("", {"run.dtt=1e-5"});
  INFO(msg3);
  CHECK(has(msg3, "'run.dtt'"));
  CHECK(has(msg3, "'run.dt'"));
}

TEST_CASE("Scenario: out-of-range values and wrong types name key, value and allowed range", "[granular][scenario]") {
  {
    const std::string msg = error_of("[bed]\nwidth = 100.0\n");
    INFO(msg);
    CHECK(has(msg, "bed.width"));
    CHECK(has(msg, "100"));
    CHECK(has(msg, "[0.005, 10]"));
  }
  {
    const std::string msg = error_of("[material]\nmu = -0.5\n");
    INFO(msg);
    CHECK(has(msg, "material.mu"));
    CHECK(has(msg, "-0.5"));
    CHECK(has(msg, "[0, 10]"));
  }
  {
    const std::string msg = error_of("[bed]\nparticles = \"many\"\n");
    INFO(msg);
    CHECK(has(msg, "bed.particles"));
    CHECK(has(msg, "\"many\""));
    CHECK(has(msg, "an integer in [10, "));
  }
  {
    const std::string msg = error_of("[bed]\nparticles = 1.5\n");  // a float where an integer is needed
    INFO(msg);
    CHECK(has(msg, "bed.particles"));
    CHECK(has(msg, "1.5"));
  }
  {
    const std::string msg = error_of("[bed]\nbottom = \"soft\"\n");
    INFO(msg);
    CHECK(has(msg, "bed.bottom"));
    CHECK(has(msg, "\"soft\""));
    CHECK(has(msg, "\"absorbing\""));
    CHECK(has(msg, "\"standard\""));
  }
  {
    const std::string msg = error_of("", {"material.k=-1"});
    INFO(msg);
    CHECK(has(msg, "material.k"));
    CHECK(has(msg, "-1"));
    CHECK(has(msg, "[0.001, 1e+09]"));
  }
  {
    const std::string msg = error_of("[bed\nwidth = 0.1\n");  // TOML syntax error: line reported
    INFO(msg);
    CHECK(has(msg, "TOML syntax error"));
  }
}

TEST_CASE("Scenario: --set overrides the file, and valid files load", "[granular][scenario]") {
  const std::string toml = "[bed]\nwidth = 0.2\nparticles = 500\n[material]\ndamping = \"always\"\n";
  const Scenario a = Scenario::from_string(toml);
  CHECK(a.f("bed.width") == 0.2);
  CHECK(a.i("bed.particles") == 500);
  CHECK(a.s("material.damping") == "always");
  CHECK(a.f("material.k") == Scenario::defaults().f("material.k"));  // untouched key keeps its default
  const Scenario b = Scenario::from_string(toml, {"bed.width=0.3", "material.damping=loading", "run.integrator=\"verlet\""});
  CHECK(b.f("bed.width") == 0.3);
  CHECK(b.i("bed.particles") == 500);
  CHECK(b.s("material.damping") == "loading");
  CHECK(b.s("run.integrator") == "verlet");
  // the resolved scenario round-trips
  const Scenario c = Scenario::from_string(b.to_toml());
  CHECK(c.f("bed.width") == 0.3);
  CHECK(c.s("run.integrator") == "verlet");
  CHECK_THROWS_AS(Scenario::from_string("", {"bed.width"}), InputError);  // no '='
}

namespace {

struct Run {
  int code = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct TempDir {
  std::filesystem::path p;
  TempDir() {
    p = std::filesystem::temp_directory_path() / ("molesim_cli_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(p, ec);
  }
};

Run run_molesim(const TempDir& d, const std::string& args) {
  const std::string out = (d.p / "stdout.txt").string(), err = (d.p / "stderr.txt").string();
  const std::string cmd = std::string("'") + MOLESIM_BINARY + "' " + args + " >'" + out + "' 2>'" + err + "'";
  const int rc = std::system(cmd.c_str());
  Run r;
  r.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

long lines(const std::string& s) {
  long n = 0;
  for (char ch : s) n += ch == '\n';
  if (!s.empty() && s.back() != '\n') ++n;
  return n;
}

}  // namespace

TEST_CASE("molesim binary: bad scenario file -> exit 2 and one line on stderr naming the key", "[granular][scenario][cli]") {
  TempDir d;
  const std::string bad = (d.p / "bad.toml").string();
  std::ofstream(bad) << "[bed]\nparticles = 300\nwidht = 0.03\n";
  for (const std::string sub : {"check", "impact"}) {
    const std::string args = sub + " '" + bad + "'" + (sub == "impact" ? " --quiet --no-plot --out '" + (d.p / "out").string() + "'" : "");
    const Run r = run_molesim(d, args);
    INFO(sub << ": stderr = " << r.err);
    CHECK(r.code == 2);
    CHECK(lines(r.err) == 1);
    CHECK(has(r.err, "bed.widht"));
    CHECK(has(r.err, "bed.width"));
  }
  // out of range through --set on a valid file
  const std::string good = (d.p / "good.toml").string();
  std::ofstream(good) << "[bed]\nparticles = 300\n";
  const Run r = run_molesim(d, "check '" + good + "' --set bed.gravity=1000");
  INFO("stderr = " << r.err);
  CHECK(r.code == 2);
  CHECK(lines(r.err) == 1);
  CHECK(has(r.err, "bed.gravity"));
  CHECK(has(r.err, "1000"));
  CHECK(has(r.err, "[0, 100]"));
  // and the valid file with a valid --set is accepted and resolved
  const Run ok = run_molesim(d, "check '" + good + "' --set bed.gravity=3.71");
  INFO("stderr = " << ok.err);
  CHECK(ok.code == 0);
  CHECK(has(ok.out, "gravity = 3.71"));
  CHECK(has(ok.out, "particles = 300"));
}

TEST_CASE("molesim binary: missing scenario file -> exit 2, one line naming the file", "[granular][scenario][cli]") {
  TempDir d;
  const std::string missing = (d.p / "no_such_scenario.toml").string();
  for (const std::string sub : {"check", "impact"}) {
    const std::string args = sub + " '" + missing + "'" + (sub == "impact" ? " --quiet --no-plot --out '" + (d.p / "out").string() + "'" : "");
    const Run r = run_molesim(d, args);
    INFO(sub << ": stderr = " << r.err);
    CHECK(r.code == 2);
    CHECK(lines(r.err) == 1);
    CHECK(has(r.err, "no_such_scenario.toml"));
  }
}

TEST_CASE("molesim bench: a tiny run writes the benchmark summary and bad options exit 2", "[granular][cli][bench]") {
  TempDir d;
  const std::string out = (d.p / "bench").string();
  const Run r = run_molesim(d, "bench --particles 400 --steps 20 --threads 1 --quiet --out '" + out + "'");
  INFO("stderr = " << r.err);
  REQUIRE(r.code == 0);
  const std::string s = slurp(out + "/summary.json");
  for (const char* key : {"\"particle_steps_per_s\"", "\"force_evaluations_per_s\"", "\"particles\"", "\"steps\": 20",
                          "\"threads\": 1", "\"integrator\": \"verlet\"", "\"peak_rss_bytes\"", "\"wall_s\""})
    CHECK(has(s, key));
  const Run bad = run_molesim(d, "bench --particles 5 --out '" + out + "'");
  CHECK(bad.code == 2);
}

TEST_CASE("molesim effects: the catalogue as JSON (nine effects with parameters) and as a table", "[granular][cli][effects]") {
  TempDir d;
  const Run r = run_molesim(d, "effects --json");
  INFO("stderr = " << r.err);
  REQUIRE(r.code == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);  // throws (fails) on invalid JSON
  REQUIRE(j.is_array());
  CHECK(j.size() == 9);
  for (const char* name : {"rotation", "rolling_resistance", "hertz", "cohesion", "hull_friction", "overburden",
                           "tether_drag", "reflecting_bottom", "hammer_restitution"}) {
    INFO(name);
    bool found = false;
    for (const auto& e : j) {
      if (e["name"] != name) continue;
      found = true;
      CHECK(!e["description"].get<std::string>().empty());
      REQUIRE(e["parameters"].is_array());
      CHECK(!e["parameters"].empty());
      for (const auto& p : e["parameters"]) {
        for (const char* f : {"name", "unit", "min", "max", "default"}) CHECK(p.contains(f));
        CHECK(p["min"].get<double>() <= p["default"].get<double>());
        CHECK(p["default"].get<double>() <= p["max"].get<double>());
        // every parameter is a real scenario key
        CHECK(molesim::scenarios::find_key("effects." + std::string(name) + "." + p["name"].get<std::string>()) != nullptr);
      }
    }
    CHECK(found);
  }
  const Run t = run_molesim(d, "effects");
  CHECK(t.code == 0);
  CHECK(has(t.out, "effects.cohesion.bond_number"));
  CHECK(has(t.out, "hammer_restitution  (mole only)"));
}

TEST_CASE("molesim impact, tips, hammer: --set switches an effect on and sets its parameter", "[granular][cli][effects]") {
  TempDir d;
  const std::string f = (d.p / "tiny.toml").string();
  std::ofstream(f) << "[run]\nduration = 0.01\nplot = false\nthreads = 1\n[bed]\nparticles = 1500\nwidth = 0.06\ncache = false\n"
                      "relax_max_time = 0.2\n[penetrator]\nshape = \"disc\"\nradius = 0.006\n[tips]\nangles_deg = [60]\nogive = false\n"
                      "[mole]\nlength = 0.06\ninitial_depth = 0.03\nsettle_time = 0.005\n[hammer]\nstrokes = 1\nstroke_max_time = 0.005\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"impact", "--set effects.cohesion.enabled=true --set effects.cohesion.bond_number=20"},
      {"tips", "--set effects.hull_friction.enabled=true --set effects.hull_friction.mu=0.5"},
      {"hammer", "--set effects.hammer_restitution.enabled=true --set effects.hammer_restitution.loss=0.25"}};
  for (const auto& [cmd, sets] : cases) {
    const std::string out = (d.p / cmd).string();
    const Run r = run_molesim(d, cmd + " '" + f + "' " + sets + " --quiet --no-plot --out '" + out + "'");
    INFO(cmd << ": stderr = " << r.err);
    CHECK(r.code == 0);
    const std::string toml = slurp(out + "/scenario.toml");  // the resolved scenario the run used
    CHECK(has(toml, "enabled = true"));
    CHECK((has(toml, "bond_number = 20") || has(toml, "mu = 0.5") || has(toml, "loss = 0.25")));
  }
  // a bad parameter value is rejected with the key and range (exit 2)
  const Run bad = run_molesim(d, "impact '" + f + "' --set effects.hertz.exponent=7 --quiet --no-plot --out '" + (d.p / "bad").string() + "'");
  CHECK(bad.code == 2);
  CHECK(has(bad.err, "effects.hertz.exponent"));
}

// The sim-to-real diagnosis: the measured-data layout (HDF5 and CSV + manifest, with its errors), the
// noise estimate it relies on, and a short blind self-check (a hidden effect must be named, a null
// case must not raise an alarm).
#include <catch2/catch.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "diagnosis/data.hpp"
#include "diagnosis/diagnose.hpp"
#include "diagnosis/selfcheck.hpp"
#include "scenarios/scenario.hpp"

namespace fs = std::filesystem;
using molesim::diagnosis::Dataset;
using molesim::diagnosis::MeasuredRun;
using molesim::scenarios::InputError;

namespace {
struct TempDir {
  fs::path p;
  explicit TempDir(const std::string& tag) {
    p = fs::temp_directory_path() / ("molesim_diag_" + tag + "_" + std::to_string(::getpid()));
    fs::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
};
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST_CASE("Measured data: HDF5 layout round trip keeps every dataset and attribute", "[diagnosis]") {
  TempDir d("h5");
  Dataset ds;
  MeasuredRun r;
  r.name = "v3";
  r.set = {"penetrator.speed=3.0", "penetrator.mass=0.02"};
  r.noise_sigma = 2e-4;
  for (int k = 0; k < 50; ++k) {
    r.t.push_back(1e-3 * k);
    r.depth.push_back(0.01 * std::sqrt(k));
    r.velocity.push_back(0.5 * k);
  }
  ds.runs.push_back(r);
  const std::string f = (d.p / "data.h5").string();
  molesim::diagnosis::write_h5(f, ds);
  const Dataset back = molesim::diagnosis::read_h5(f);
  REQUIRE(back.runs.size() == 1);
  CHECK(back.runs[0].name == "v3");
  CHECK(back.runs[0].command == "impact");
  CHECK(back.runs[0].set == r.set);
  CHECK(back.runs[0].noise_sigma == 2e-4);
  CHECK(back.runs[0].depth == r.depth);
  CHECK(back.runs[0].velocity == r.velocity);
  CHECK(back.runs[0].acceleration.empty());
  CHECK(back.runs[0].acceleration_noise_sigma == -1.0);
  CHECK_FALSE(fs::exists(f + ".tmp-" + std::to_string(::getpid())));
  // an accelerometer column with its own noise
  ds.runs[0].acceleration.assign(r.t.size(), -9.5);
  ds.runs[0].acceleration_noise_sigma = 0.7;
  molesim::diagnosis::write_h5(f, ds);
  const Dataset acc = molesim::diagnosis::read_h5(f);
  CHECK(acc.runs[0].acceleration == ds.runs[0].acceleration);
  CHECK(acc.runs[0].acceleration_noise_sigma == 0.7);
  // a NaN acceleration or a sigma without the column: one line naming the run
  ds.runs[0].acceleration[7] = std::nan("");
  molesim::diagnosis::write_h5(f, ds);
  CHECK(has(error_of([&] { molesim::diagnosis::read_h5(f); }), "acceleration of sample 7 is not finite"));
  ds.runs[0].acceleration.clear();
  molesim::diagnosis::write_h5(f, ds);
  CHECK(has(error_of([&] { molesim::diagnosis::read_h5(f); }), "acceleration_noise_sigma without an acceleration column"));
}

TEST_CASE("Measured data: CSV with units converts to SI and bad files name the file and line", "[diagnosis]") {
  TempDir d("csv");
  std::ofstream(d.p / "a.csv") << "t [ms],depth [mm],velocity [mm/s]\n0,-1.0,3000\n1,2.0,2900\n2,4.5,2800\n3,6.0,2500\n";
  std::ofstream(d.p / "m.toml") << "[[run]]\nname = \"a\"\nfile = \"a.csv\"\ncommand = \"impact\"\nset = [\"penetrator.speed=3.0\"]\nnoise_sigma = 1e-4\n";
  const Dataset ds = molesim::diagnosis::read_data((d.p / "m.toml").string());
  REQUIRE(ds.runs.size() == 1);
  CHECK(ds.runs[0].t[3] == Approx(3e-3));
  CHECK(ds.runs[0].depth[2] == Approx(4.5e-3));
  CHECK(ds.runs[0].velocity[0] == Approx(3.0));
  CHECK(ds.runs[0].set.front() == "penetrator.speed=3.0");

  auto manifest = [&](const std::string& csv) {
    std::ofstream(d.p / "b.csv") << csv;
    std::ofstream(d.p / "b.toml") << "[[run]]\nname = \"b\"\nfile = \"b.csv\"\n";
    return error_of([&] { molesim::diagnosis::read_data((d.p / "b.toml").string()); });
  };
  std::string m = manifest("t [s],velocity [m/s]\n0,1\n1,2\n2,3\n");
  INFO(m);
  CHECK(has(m, "'t' and 'depth' are required"));
  m = manifest("t [s],depth [inch]\n0,1\n1,2\n2,3\n");
  CHECK(has(m, "unit 'inch'"));
  CHECK(has(m, "allowed cm, m, mm"));
  m = manifest("t [s],depth [m]\n0,0.1\n2,0.2\n1,0.3\n3,0.4\n");
  CHECK(has(m, "time is not increasing at sample 2"));
  m = manifest("t [s],depth [m]\n0,0.1\n1,abc\n2,0.3\n");
  CHECK(has(m, "b.csv:3"));
  CHECK(has(m, "'abc'"));
  m = manifest("t,depth [m]\n0,0.1\n1,0.2\n2,0.3\n");
  CHECK(has(m, "has no unit"));
  // a noise_sigma that is not a standard deviation is refused (not silently taken as "not given")
  for (const char* bad : {"-1e-4", "nan", "2.0", "\"0.1\""}) {
    std::ofstream(d.p / "n.toml") << "[[run]]\nname = \"a\"\nfile = \"a.csv\"\nnoise_sigma = " << bad << "\n";
    m = error_of([&] { molesim::diagnosis::read_data((d.p / "n.toml").string()); });
    INFO(bad << ": " << m);
    CHECK(has(m, "noise_sigma"));
    CHECK(has(m, "allowed"));
  }
  // a CSV must be a regular file (a device would never end)
  std::ofstream(d.p / "dev.toml") << "[[run]]\nname = \"a\"\nfile = \"/dev/zero\"\n";
  m = error_of([&] { molesim::diagnosis::read_data((d.p / "dev.toml").string()); });
  CHECK(has(m, "regular file"));
  m = error_of([&] { molesim::diagnosis::read_data((d.p / "nope.h5").string()); });
  CHECK(has(m, "no such file"));
  m = error_of([&] { molesim::diagnosis::read_data((d.p / "a.csv").string()); });
  CHECK(has(m, "unknown extension"));
}

TEST_CASE("Measured data: a hammering run's stroke log (stroke -> depth) in CSV and HDF5, and its errors", "[diagnosis]") {
  // what a mole team logs: the depth after each stroke (optionally the time of each stroke), no time
  // series; it becomes the condition's stroke_depth observable (docs/diagnosis.md, "Measured data in")
  TempDir d("log");
  std::ofstream(d.p / "log.csv") << "stroke [-],t [s],depth [mm]\n1,0,31.5\n2,3.7,33.0\n3,7.4,34.1\n4,11.1,34.9\n";
  std::ofstream(d.p / "m.toml") << "[[run]]\nname = \"run1\"\nfile = \"log.csv\"\ncommand = \"hammer\"\nset = [\"mole.initial_depth=0.03\"]\n";
  const Dataset ds = molesim::diagnosis::read_data((d.p / "m.toml").string());
  REQUIRE(ds.runs.size() == 1);
  CHECK(ds.runs[0].t.empty());
  CHECK(ds.runs[0].depth.empty());
  REQUIRE(ds.runs[0].stroke_depth.size() == 4);
  CHECK(ds.runs[0].stroke_depth[3] == Approx(34.9e-3));
  // the same log through the HDF5 layout: a group with stroke_depth alone
  const std::string f = (d.p / "log.h5").string();
  molesim::diagnosis::write_h5(f, ds);
  const Dataset back = molesim::diagnosis::read_h5(f);
  REQUIRE(back.runs.size() == 1);
  CHECK(back.runs[0].t.empty());
  CHECK(back.runs[0].stroke_depth == ds.runs[0].stroke_depth);

  auto manifest = [&](const std::string& csv, const std::string& command = "hammer") {
    std::ofstream(d.p / "b.csv") << csv;
    std::ofstream(d.p / "b.toml") << "[[run]]\nname = \"b\"\nfile = \"b.csv\"\ncommand = \"" << command << "\"\n";
    return error_of([&] { molesim::diagnosis::read_data((d.p / "b.toml").string()); });
  };
  std::string m = manifest("stroke [-],depth [mm]\n1,30\n2,31\n4,32\n");
  INFO(m);
  CHECK(has(m, "b.csv"));
  CHECK(has(m, "row 3 has stroke 4"));
  CHECK(has(m, "allowed the strokes 1, 2, 3"));
  m = manifest("stroke [-],t [s],depth [mm]\n1,0,30\n2,3.7,31\n3,3.7,32\n");
  CHECK(has(m, "row 3: time is not increasing"));
  m = manifest("stroke [-],depth [mm]\n1,30\n2,nan\n3,32\n");
  CHECK(has(m, "b.csv:3"));
  CHECK(has(m, "not a finite number"));
  m = manifest("stroke [-],depth [mm]\n1,30\n2,31\n", "impact");
  CHECK(has(m, "needs command = 'hammer'"));
  m = manifest("stroke [-],depth [mm]\n1,30\n", "hammer");
  CHECK(has(m, "need at least 2"));
  m = manifest("stroke [-],t [s]\n1,0\n2,3.7\n");
  CHECK(has(m, "needs the column 'depth'"));
  m = manifest("stroke [-],depth [mm],velocity [m/s]\n1,30,0\n2,31,0\n");
  CHECK(has(m, "allowed no velocity"));
  // a `run` column: several hammering runs (sessions) in one log, each its own condition, a later one
  // starting where the one before ended; strokes may go on counting or start again at 1
  for (const char* csv : {"run [-],stroke [-],depth [mm]\n1,1,30\n1,2,31\n1,3,31.5\n2,1,31.6\n2,2,32.0\n",
                          "run [-],stroke [-],depth [mm]\n1,1,30\n1,2,31\n1,3,31.5\n2,4,31.6\n2,5,32.0\n"}) {
    std::ofstream(d.p / "r.csv") << csv;
    std::ofstream(d.p / "r.toml") << "[[run]]\nname = \"s\"\nfile = \"r.csv\"\ncommand = \"hammer\"\nset = [\"mole.initial_depth=0.029\"]\n";
    const Dataset rs = molesim::diagnosis::read_data((d.p / "r.toml").string());
    REQUIRE(rs.runs.size() == 2);
    CHECK(rs.runs[0].name == "s_run1");
    CHECK(rs.runs[1].name == "s_run2");
    CHECK(rs.runs[0].stroke_depth.size() == 3);
    REQUIRE(rs.runs[1].stroke_depth.size() == 2);
    CHECK(rs.runs[1].stroke_depth[0] == Approx(31.6e-3));
    CHECK(rs.runs[0].set == std::vector<std::string>{"mole.initial_depth=0.029"});
    REQUIRE(rs.runs[1].set.size() == 2);  // the manifest's, then where run 2 starts (the later one wins)
    CHECK(rs.runs[1].set[1].rfind("mole.initial_depth=", 0) == 0);
    CHECK(std::stod(rs.runs[1].set[1].substr(19)) == rs.runs[0].stroke_depth.back());
  }
  m = manifest("run [-],stroke [-],depth [mm]\n1,1,30\n1,2,31\n3,3,32\n3,4,33\n");
  CHECK(has(m, "row 3 has run 3"));
  CHECK(has(m, "allowed the runs 1, 2, 3"));
  m = manifest("run [-],stroke [-],depth [mm]\n1,1,30\n1,2,31\n1,1,32\n");
  CHECK(has(m, "row 3 has stroke 1"));
  m = manifest("run [-],stroke [-],depth [mm]\n1,1,30\n1,2,31\n2,3,32\n");
  CHECK(has(m, "b_run2"));
  CHECK(has(m, "need at least 2"));
  m = manifest("run [-],t [s],depth [mm]\n1,0,30\n1,1,31\n");
  CHECK(has(m, "column 'run'"));
}

TEST_CASE("Measured data: the HDF5 reader rejects a run without depth and a wrong command", "[diagnosis]") {
  TempDir d("h5bad");
  Dataset ds;
  MeasuredRun r;
  r.name = "x";
  r.t = {0, 1, 2};
  r.depth = {0, 1e-3, 2e-3};
  r.command = "hammer";
  ds.runs.push_back(r);
  const std::string f = (d.p / "bad.h5").string();
  molesim::diagnosis::write_h5(f, ds);
  CHECK(molesim::diagnosis::read_h5(f).runs[0].command == "hammer");
  ds.runs[0].command = "drill";
  molesim::diagnosis::write_h5(f, ds);
  const std::string m = error_of([&] { molesim::diagnosis::read_h5(f); });
  INFO(m);
  CHECK(has(m, "command = 'drill'"));
  CHECK(has(m, "allowed impact, hammer"));
}

namespace {
int run(const std::string& args, const fs::path& dir, std::string* err = nullptr) {
  const std::string e = (dir / "stderr.txt").string();
  const std::string cmd = std::string("'") + MOLESIM_BINARY + "' " + args + " >/dev/null 2>'" + e + "'";
  const int rc = std::system(cmd.c_str());
  if (err) {
    std::ifstream in(e);
    std::stringstream ss;
    ss << in.rdbuf();
    *err = ss.str();
  }
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
}  // namespace

TEST_CASE("diagnose: bad input is one line and exit code 2", "[diagnosis][cli]") {
  TempDir d("cli");
  std::string err;
  CHECK(run("diagnose --data '" + (d.p / "missing.h5").string() + "' --out '" + (d.p / "o").string() + "'", d.p, &err) == 2);
  CHECK(has(err, "no such file"));
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  CHECK(run("diagnose --selfcheck --effects cohesion,magic --out '" + (d.p / "o").string() + "'", d.p, &err) == 2);
  INFO(err);
  CHECK(has(err, "'magic'"));
  CHECK(run("diagnose --selfcheck --case-kinds null,nul --out '" + (d.p / "k").string() + "'", d.p, &err) == 2);
  CHECK(has(err, "'nul'"));
  CHECK(has(err, "allowed: null, effect, out_of_library"));
  CHECK_FALSE(fs::exists(d.p / "k"));  // refused before the output directory is made
  CHECK(run("export-data --condition 'penetrator.sped=2' --out '" + (d.p / "x.h5").string() + "'", d.p, &err) == 2);
  CHECK(has(err, "penetrator.speed"));
}

// The self-check's detectability of a hidden truth: a change along a calibration direction is what a
// recalibration hides (z = 0 whatever its size), a change orthogonal to it keeps its full RMS in units
// of sigma_tot = 1 / weight.  Two conditions, depth on a grid of 200 times, weight 1 / (2 mm).
TEST_CASE("detectability: calibration directions are projected out, the rest is counted in sigma_tot", "[diagnosis]") {
  using namespace molesim::diagnosis;
  RowBasis B;
  std::vector<Trace> base(2), along(2), across(2);
  const double sig = 2e-3;
  std::vector<double> col;
  for (int c = 0; c < 2; ++c) {
    for (int k = 0; k < 200; ++k) {
      const double t = 1e-4 * k;
      base[c].t.push_back(t);
      base[c].depth.push_back(0.02 * std::sqrt(t / 0.02));
      // along: 3 x the calibration direction (a linear ramp); across: a zero-mean square wave of 1.5 sigma,
      // orthogonal to the ramp over each condition's rows by symmetry (+ on the first and last quarter)
      along[c].t.push_back(t);
      along[c].depth.push_back(base[c].depth.back() + 3.0 * sig * (t / 0.02));
      across[c].t.push_back(t);
      across[c].depth.push_back(base[c].depth.back() + ((k < 50 || k >= 150) ? 1.5 : -1.5) * sig);
      B.cond.push_back(c);
      B.obs.push_back(0);
      B.phase.push_back(k < 100 ? 1 : 2);
      B.band.push_back(0);
      B.t.push_back(t);
      B.weight.push_back(1.0 / sig);
      col.push_back((t / 0.02));
    }
  }
  B.J.push_back(col);
  const Detectability a = detectability(B, along, base), x = detectability(B, across, base);
  CHECK(a.z_raw > 1.0);
  CHECK(a.z < 1e-6);
  CHECK(x.z == Approx(1.5).epsilon(1e-6));
  CHECK(x.z_cell_max == Approx(1.5).epsilon(1e-6));
  RowBasis none = B;
  none.J.clear();
  CHECK(detectability(none, along, base).z == Approx(a.z_raw));
  // with the calibration's prior a recalibration b costs |b|^2 / sigma_p^2: along = 3 J keeps the share
  // lambda / (|J|^2 + lambda) of itself, lambda = 1 / sigma_p^2; the orthogonal change is untouched
  RowBasis pri = B;
  pri.prior_sigma = 0.05;
  double jj = 0;
  for (double v : col) jj += v * v;
  const double lam = 1.0 / (0.05 * 0.05);
  const Detectability ap = detectability(pri, along, base);
  CHECK(ap.z == Approx(a.z_raw * lam / (jj + lam)).epsilon(1e-9));
  CHECK(ap.z_no_prior < 1e-6);
  CHECK(detectability(pri, across, base).z == Approx(1.5).epsilon(1e-6));
  // within the calibration's bounds: mimicking along = 3 J needs b = 3; with o + b <= 1 the rest 2 J
  // stays visible (z = 2/3 z_raw), and when reality already sits at o = 0.5, 2.5 J (5/6 z_raw)
  RowBasis box = B;
  box.lo = {-1.0};
  box.hi = {1.0};
  CHECK(detectability(box, along, base).z == Approx(a.z_raw * 2.0 / 3.0).epsilon(1e-9));
  CHECK(detectability(box, along, base, {0.5}).z == Approx(a.z_raw * 2.5 / 3.0).epsilon(1e-9));
  CHECK(detectability(box, across, base, {0.5}).z == Approx(1.5).epsilon(1e-6));
}

// A short blind self-check on the built-in model (2,000 discs, three impact speeds): case 0 hides an
// effect (tether drag on the projectile, 0.8-1.2 N, reality on the same packing with dt x 0.8 and
// another stiffness), case 1 hides nothing.  The diagnosis, given two candidates, must name the
// effect and shrink the held-out gap, and must not raise an alarm on the null case.
TEST_CASE("diagnose --selfcheck: a hidden effect is named and a null case stays quiet", "[diagnosis][selfcheck]") {
  TempDir d("self");
  std::string err;
  const int rc = run("diagnose --selfcheck --cases 2 --twin dt --truths tether_drag --effects tether_drag,overburden --quiet --out '" + d.p.string() + "'", d.p, &err);
  INFO(err);
  REQUIRE(rc == 0);
  std::ifstream in(d.p / "selfcheck.json");
  const auto j = nlohmann::json::parse(in);
  INFO(j.dump(1).substr(0, 4000));
  REQUIRE(j["cases"].size() == 2);
  CHECK(j["cases"][0]["kind"] == "effect");
  CHECK(j["cases"][0]["correct"] == true);
  CHECK(j["cases"][0]["heldout_shrink_of_truth"].get<double>() > 0.3);
  // the hidden strength is recovered, with k and mu refitted alongside, within three standard
  // deviations of the method's interval (the larger of the model-based one, widened for correlated
  // residuals, and the leave-one-condition-out jackknife; docs/diagnosis.md), and resolved: three of
  // those deviations stay clear of zero drag.  Measured on beds of this code, cold cache, 1 and 2
  // threads: 0.770 +- 0.097 N (jackknife) for a hidden 0.854 N.
  const auto& top = j["cases"][0]["ranking"][0];
  const double truth = j["cases"][0]["truth"]["strength"].get<double>(), fitted = top["params"]["force"].get<double>();
  const double sd = 0.5 * (top["interval"]["force"][1].get<double>() - top["interval"]["force"][0].get<double>());
  CHECK(std::abs(fitted - truth) < 3.0 * sd);
  CHECK(fitted > 3.0 * sd);
  // detectability: what a recalibration leaves of the hidden drag (z; measured 1.18 of z_raw 5.9 on
  // this case: k and mu mimic most of it linearly); the null case has no hidden difference to measure;
  // the "clearly detectable" scores follow the threshold
  const double z = j["cases"][0]["detectability"]["z"].get<double>();
  CHECK(z > 0.0);
  CHECK(z <= j["cases"][0]["detectability"]["z_raw"].get<double>());
  CHECK(j["cases"][0]["detectability"]["clearly_detectable"] == (z >= j["detectable_z_threshold"].get<double>()));
  CHECK_FALSE(j["cases"][1].contains("detectability"));
  CHECK(j["n_detectable"] == (z >= 3.0 ? 1 : 0));
  CHECK(j["top1_accuracy_detectable"].is_null() == (z < 3.0));
  CHECK(j["cases"][1]["kind"] == "null");
  CHECK(j["cases"][1]["verdict"] == "none");
  // the nested check (the candidate chosen inside each fold): one choice per held-out condition, and
  // for the named drag the procedure's held-out gap shrinks too (the verdict requires min_shrink 0.3)
  const auto& nested = j["cases"][0]["nested_heldout"];
  REQUIRE(nested.is_object());
  CHECK(nested["folds"].size() == 3);
  CHECK(nested["shrink"].get<double>() >= 0.3);
  CHECK(nested["heldout_gap_after"].get<double>() < nested["heldout_gap_before"].get<double>());
  // scores over all cases carry their counts and 95 % intervals; every case says whether its stated
  // intervals covered reality's k (the cases move k) and the drag
  const auto& sc = j["scores"];
  CHECK(sc["top1_all_effect_cases"]["n"] == 1);
  CHECK(sc["null_false_alarms"]["n"] == 1);
  CHECK(sc["null_false_alarms"]["ci95"][1].get<double>() > 0.5);  // one null case says little
  CHECK(j["cases"][0]["interval_coverage"].contains("material.k"));
  CHECK(j["cases"][0]["interval_coverage"].contains("strength"));
  CHECK(j["cases"][1]["interval_coverage"]["material.k"]["from"] == "baseline calibration");
  CHECK(fs::exists(d.p / "selfcheck.md"));
}

TEST_CASE("diagnose --selfcheck --reality lammps: reality from LAMMPS's own pair granular, k and mu off", "[diagnosis][selfcheck][lammps]") {
  // The self-check's reality is not the model's twin: the LAMMPS engine with pair granular, another packing
  // with 0.7 x the large grains' fraction, k and mu both drawn off.  A hidden tether drag of 0.8-1.2 N on
  // the penetrator (an effect on the body, applied by the LAMMPS engine's own body integrator) must still
  // be named, and a null case must stay quiet; every case records how its reality was made.
  TempDir d("self_lmp");
  std::string err;
  // the built-in model on the small bed of the other tests (600 discs, 0.02 s), 2 iterations: ~1 min
  const std::string small = " --set bed.particles=600 --set bed.width=0.04 --set run.duration=0.02";
  const int rc = run("diagnose --selfcheck --reality lammps --cases 2 --truths tether_drag --effects tether_drag --ensemble 2 --iterations 2" + small +
                     " --quiet --out '" + d.p.string() + "'", d.p, &err);
  INFO(err);
  if (rc == 2 && has(err, "built without LAMMPS")) return;  // no LAMMPS engine in this build
  REQUIRE(rc == 0);
  std::ifstream in(d.p / "selfcheck.json");
  const auto j = nlohmann::json::parse(in);
  INFO(j.dump(1).substr(0, 4000));
  CHECK(j["reality"] == "lammps");
  REQUIRE(j["cases"].size() == 2);
  for (const auto& c : j["cases"]) {
    REQUIRE_FALSE(c.contains("skipped"));
    CHECK(has(c["truth"]["reality"].get<std::string>(), "lammps pair granular"));
    CHECK(c["truth"].contains("material_mu_factor"));
  }
  CHECK(j["cases"][0]["kind"] == "effect");
  CHECK(j["cases"][0]["verdict"] == "effect");
  CHECK(j["cases"][0]["top"] == "tether_drag");
  CHECK(j["cases"][1]["kind"] == "null");
  CHECK(j["cases"][1]["verdict"] == "none");
  // the model must share the switches LAMMPS has: a user model with the paper's loading-only damping is refused
  std::ofstream(d.p / "m.toml") << molesim::diagnosis::selfcheck_model_toml();
  CHECK(run("diagnose --selfcheck --reality lammps --model '" + (d.p / "m.toml").string() + "' --cases 1 -q --out '" + (d.p / "x").string() + "'", d.p, &err) == 2);
  CHECK(has(err, "material.damping = 'loading'"));
  CHECK(run("diagnose --reality lammps --data x.h5 -q --out '" + (d.p / "y").string() + "'", d.p, &err) == 2);
  CHECK(has(err, "only with --selfcheck"));
}

// The Wilson interval inverts the score test: its bounds p solve |p_hat - p| = z sqrt(p (1 - p) / n)
// (z = 1.96), and for k = 0 the upper bound is z^2 / (n + z^2) (0.161 for 0 of 20: the false-alarm
// bound of a 20-null-case self-check).
TEST_CASE("selfcheck --case-kinds: the first case of one kind is the mix's first case of that kind", "[diagnosis][selfcheck]") {
  // The progress callback reports a case before anything of it runs; it stops the self-check there, so
  // no model runs.  The mix (selfcheck.cpp): 1, 5, 9, ... null; 3, 15, 27, ... out of the library; the
  // rest effects.  A case of another kind is skipped after its random draws, so case 3 here draws what
  // case 3 of the mix draws (its eta_t factor x3, case 15's x4: the mix's rule by index).
  struct Stop {};
  const auto model = molesim::scenarios::Scenario::from_string(molesim::diagnosis::selfcheck_model_toml(), {}, "t");
  const auto first = [&](std::vector<std::string> kinds) {
    molesim::diagnosis::SelfcheckOptions o;
    o.cases = 10;
    o.kinds = std::move(kinds);
    std::string seen;
    o.progress = [&](int, int, const std::string& what) {
      seen = what;
      throw Stop{};
    };
    try {
      molesim::diagnosis::selfcheck(model, molesim::diagnosis::selfcheck_conditions(), o);
    } catch (const Stop&) {
    }
    return seen;
  };
  CHECK(first({"null"}) == "null (case 1)");
  CHECK(first({"out_of_library"}) == "out_of_library material.eta_t=3180.0 (case 3)");  // 1060 x 3
  CHECK(first({"null", "out_of_library"}) == "null (case 1)");
  CHECK(first({"effect"}).rfind("effect ", 0) == 0);
  CHECK(has(first({"effect"}), "(case 0)"));
}

TEST_CASE("wilson95: the bounds solve the score equation", "[diagnosis]") {
  const double z = 1.96;
  for (auto [k, n] : std::vector<std::pair<int, int>>{{0, 20}, {1, 20}, {12, 32}, {4, 4}, {7, 16}}) {
    const auto ci = molesim::diagnosis::wilson95(k, n);
    const double ph = static_cast<double>(k) / n;
    INFO(k << " of " << n << ": " << ci[0] << " - " << ci[1]);
    CHECK(ci[0] <= ph);
    CHECK(ci[1] >= ph);
    for (double p : ci) {
      if ((p == 0.0 && k == 0) || (p == 1.0 && k == n)) continue;
      CHECK(std::abs(std::abs(ph - p) - z * std::sqrt(p * (1 - p) / n)) < 1e-12);
    }
  }
  CHECK(molesim::diagnosis::wilson95(0, 20)[1] == Approx(z * z / (20 + z * z)).epsilon(1e-12));
  CHECK(molesim::diagnosis::wilson95(0, 20)[0] == 0.0);
}

TEST_CASE("diagnose: a 'none' says what could hide, and its smallest detectable strength predicts detection", "[diagnosis][cli]") {
  // data without any effect: the verdict is none, and every candidate gets its smallest detectable
  // strength at these conditions and at one more condition (docs/diagnosis.md, step 7).  Then data with the hidden tether drag at
  // half and at twice that strength: the diagnosis must stay quiet below it and name the drag above it
  // (measured: 0.175 N; at 0.4 and 0.7 x none, at 1.4 and 2.5 x "effect: tether_drag", z 16.5 and 62.8).
  TempDir d("hide");
  const std::string small = " --set bed.particles=600 --set bed.width=0.04 --set run.duration=0.02";
  const std::string diag = " --effects tether_drag,overburden,cohesion --iterations 5 --ensemble 2 --workers 2 -q --no-plot";
  std::string err;
  const auto json_of = [&](const fs::path& dir) {
    std::ifstream in(dir / "diagnosis.json");
    return nlohmann::json::parse(in);
  };
  REQUIRE(run("export-data" + small + " --workers 2 --out '" + (d.p / "clean.h5").string() + "'", d.p, &err) == 0);
  REQUIRE(run("diagnose --data '" + (d.p / "clean.h5").string() + "'" + small + diag + " --out '" + (d.p / "clean").string() + "'", d.p, &err) == 0);
  const auto j = json_of(d.p / "clean");
  REQUIRE(j["verdict"] == "none");
  REQUIRE(j["what_could_hide"]["effects"].size() == 3);
  double mds = 0.0;
  for (const auto& e : j["what_could_hide"]["effects"]) {
    INFO(e.dump());
    CHECK(e["absorbed_by_recalibration"].get<double>() >= 0.0);
    CHECK(e["absorbed_by_recalibration"].get<double>() <= 1.0);
    if (e["effect"] == "tether_drag") mds = e["min_detectable_strength"].get<double>();
  }
  REQUIRE(mds > 0.0);
  // which one more condition would lower it (step 7): for the drag one lowers it, and the prediction is
  // tested below with data at a strength between the two smallest detectable strengths (measured: the
  // first condition at penetrator.speed=1.0 takes the drag's from 0.175 to 0.082 N)
  std::string extra;
  double mds_extra = 0.0;
  CHECK(j["what_could_hide"]["extra_conditions_tried"].size() >= 2);
  CHECK(j["what_could_hide"]["extra_condition_runs"].get<long>() > 0);
  for (const auto& e : j["what_could_hide"]["effects"])
    if (e["effect"] == "tether_drag" && e["extra_condition"].is_string()) {
      extra = e["extra_condition"].get<std::string>();
      mds_extra = e["extra_condition_min_detectable_strength"].get<double>();
    }
  REQUIRE_FALSE(extra.empty());
  REQUIRE(mds_extra < 0.8 * mds);
  {
    std::ifstream in(d.p / "clean" / "report.md");
    std::stringstream ss;
    ss << in.rdbuf();
    CHECK(has(ss.str(), "What could hide here"));
    CHECK(has(ss.str(), "one more condition"));
    CHECK_FALSE(has(ss.str(), "explains these data"));
  }
  {
    // the drag at the geometric mean of the two: hidden in the data's three speeds, named once the
    // suggested condition is added (the first condition with the one control changed)
    const double s_mid = std::sqrt(mds * mds_extra);
    const std::string cond = extra.rfind("penetrator.speed=", 0) == 0 ? extra : "penetrator.speed=2.0 " + extra;
    const std::string drag = " --set effects.tether_drag.enabled=true --set effects.tether_drag.force=" + std::to_string(s_mid);
    const std::string three = " --condition penetrator.speed=2.0 --condition penetrator.speed=3.0 --condition penetrator.speed=4.0";
    for (const bool with_extra : {false, true}) {
      const std::string tag = with_extra ? "extra" : "three";
      const fs::path data = d.p / (tag + ".h5"), out = d.p / tag;
      REQUIRE(run("export-data" + small + drag + three + (with_extra ? " --condition '" + cond + "'" : std::string()) +
                      " --workers 2 --out '" + data.string() + "'", d.p, &err) == 0);
      REQUIRE(run("diagnose --data '" + data.string() + "'" + small + diag + " --out '" + out.string() + "'", d.p, &err) == 0);
      const auto r = json_of(out);
      INFO(tag << " (" << s_mid << " N, extra condition " << cond << "): " << r["verdict"]);
      if (!with_extra) {
        CHECK(r["verdict"] == "none");
      } else {
        CHECK(r["verdict"] == "effect");
        CHECK(r["ranking"][0]["effect"] == "tether_drag");
      }
    }
  }
  for (const double fac : {0.5, 2.0}) {
    const std::string tag = fac < 1.0 ? "below" : "above";
    const fs::path data = d.p / (tag + ".h5"), out = d.p / tag;
    REQUIRE(run("export-data" + small + " --set effects.tether_drag.enabled=true --set effects.tether_drag.force=" +
                    std::to_string(fac * mds) + " --workers 2 --out '" + data.string() + "'", d.p, &err) == 0);
    REQUIRE(run("diagnose --data '" + data.string() + "'" + small + diag + " --out '" + out.string() + "'", d.p, &err) == 0);
    const auto r = json_of(out);
    INFO(tag << " (" << fac * mds << " N): " << r["verdict"]);
    if (fac < 1.0) {
      CHECK(r["verdict"] == "none");
    } else {
      CHECK(r["verdict"] == "effect");
      CHECK(r["ranking"][0]["effect"] == "tether_drag");
    }
  }
}

TEST_CASE("diagnose: data of one condition get a diagnosis that says its numbers are in sample", "[diagnosis][cli]") {
  // one condition leaves no condition to hold out: the diagnosis still runs (the hidden drag is found
  // and fitted), and diagnosis.json and report.md say that its "held-out" numbers are in sample
  TempDir d("one");
  const std::string small = " --set bed.particles=600 --set bed.width=0.04 --set run.duration=0.02";
  std::string err;
  REQUIRE(run("export-data" + small + " --condition 'penetrator.speed=3.0' --set effects.tether_drag.enabled=true"
              " --set effects.tether_drag.force=0.5 --workers 2 --out '" + (d.p / "one.h5").string() + "'", d.p, &err) == 0);
  REQUIRE(run("diagnose --data '" + (d.p / "one.h5").string() + "'" + small +
              " --effects tether_drag,overburden --iterations 3 --ensemble 2 --workers 2 -q --no-plot --out '" + (d.p / "o").string() + "'", d.p, &err) == 0);
  std::ifstream in(d.p / "o" / "diagnosis.json");
  const auto j = nlohmann::json::parse(in);
  CHECK(j["heldout_check"] == false);
  CHECK(j["verdict"] == "effect");
  CHECK(j["ranking"][0]["effect"] == "tether_drag");
  std::ifstream rin(d.p / "o" / "report.md");
  std::stringstream ss;
  ss << rin.rdbuf();
  CHECK(has(ss.str(), "One condition only"));
  CHECK(has(ss.str(), "in sample (one condition)"));
}

namespace {
// The small model of the diagnosis tests: the self-check model on 600 discs, 0.02 s.
molesim::scenarios::Scenario small_model() {
  return molesim::scenarios::Scenario::from_string(molesim::diagnosis::selfcheck_model_toml(),
                                                   {"bed.particles=600", "bed.width=0.04", "run.duration=0.02"}, "<small model>");
}
}  // namespace

TEST_CASE("diagnose: an accelerometer column is compared as the casing's mean acceleration over each sample", "[diagnosis]") {
  // The exporter writes a_k = (v(t_k + dt/2) - v(t_k - dt/2)) / dt and the diagnosis reads the model the
  // same way (Row::h = dt/2 from the data's own spacing): on the model's own bed, without noise, every
  // acceleration residual is zero (a different window, e.g. the instantaneous v', would not be).
  using namespace molesim::diagnosis;
  const auto model = small_model();
  const std::vector<std::vector<std::string>> conds = {{"penetrator.speed=2.0"}, {"penetrator.speed=4.0"}};
  const Dataset data = synthesize(model, conds, {}, 0.0, 1, true, 2, 5e-4, "impact", Gauge{0.0, 0.0, 0.0});
  REQUIRE(data.runs[0].acceleration.size() == data.runs[0].t.size());
  // a 2 m/s disc stops within 0.02 s: its deceleration is many g
  double amin = 0;
  for (double a : data.runs[0].acceleration) amin = std::min(amin, a);
  CHECK(amin < -5 * 9.81);
  DiagnoseOptions opt;
  opt.effects = {"tether_drag"};
  opt.ensemble = 1;
  opt.calib_iterations = 1;
  opt.workers = 2;
  opt.extra_conditions = false;
  opt.what_could_hide = false;
  const Diagnosis d = diagnose(model, data, opt);
  long na = 0;
  double worst = 0;
  for (std::size_t i = 0; i < d.problem.rows.size(); ++i)
    if (d.problem.rows[i].obs == kAcceleration) {
      ++na;
      CHECK(d.problem.rows[i].h == Approx(2.5e-4).epsilon(1e-9));
      worst = std::max(worst, std::abs(d.calibration.r_si(static_cast<long>(i))));
    }
  CHECK(na == static_cast<long>(data.runs[0].t.size() + data.runs[1].t.size()));
  CHECK(worst < 1e-9);
  CHECK(d.verdict.verdict == "none");
}

TEST_CASE("diagnose: a depth offset and a late clock are fitted as nuisance, not called a gap", "[diagnosis]") {
  // Data from the model with the gauge's zero 1 mm off and its clock 2 ms late.  Without the nuisance
  // the shift (several mm against 0.1 mm of noise) is a gap; with it the data are explained.  During
  // entry the disc moves at about v0, so depth(t + tau) + delta = depth(t) + v0 tau + delta: the data fix
  // delta + v0 tau (the depth the data show at t = 0), and only the deceleration's shape splits the two.
  // That combination must come back within the resolution of the comparison, three combined standard
  // deviations (measurement noise and the model's bed-to-bed scatter of depth).
  using namespace molesim::diagnosis;
  const auto model = small_model();
  const std::vector<std::vector<std::string>> conds = {{"penetrator.speed=2.0"}, {"penetrator.speed=4.0"}};
  const double delta = 1e-3, tau = 2e-3;
  const Dataset data = synthesize(model, conds, {}, 1e-4, 3, true, 2, 5e-4, "impact", Gauge{5.0, delta, tau});
  DiagnoseOptions opt;
  opt.effects = {"tether_drag"};
  opt.ensemble = 2;
  opt.calib_iterations = 3;
  opt.workers = 2;
  opt.extra_conditions = false;
  opt.what_could_hide = false;
  opt.nested = false;
  const Diagnosis without = diagnose(model, data, opt);
  CHECK(without.verdict.verdict != "none");
  CHECK(without.gaps.worst >= 0);
  CHECK(without.nuisance_fit.depth_offset.empty());
  opt.nuisance.depth_offset_sigma = 2e-3;
  opt.nuisance.time_origin_sigma = 3e-3;
  const Diagnosis with = diagnose(model, data, opt);
  CHECK(with.verdict.verdict == "none");
  REQUIRE(with.nuisance_fit.depth_offset.size() == 2);
  double sig_m = 0;
  for (std::size_t i = 0; i < with.problem.rows.size(); ++i)
    if (with.problem.rows[i].obs == kDepth) sig_m = std::max(sig_m, with.noise.sig_model(static_cast<long>(i)));
  const double resolution = 3.0 * std::sqrt(1e-4 * 1e-4 + 1.5 * sig_m * sig_m);
  for (std::size_t c = 0; c < 2; ++c) {
    const double v0 = c == 0 ? 2.0 : 4.0;
    const double seen = with.nuisance_fit.depth_offset[c] + v0 * with.nuisance_fit.time_origin[c];
    INFO("condition " << c << ": delta " << with.nuisance_fit.depth_offset[c] << " m, tau " << with.nuisance_fit.time_origin[c]
                      << " s, resolution " << resolution << " m");
    CHECK(std::abs(seen - (delta + v0 * tau)) < resolution);
    CHECK(std::abs(with.nuisance_fit.time_origin[c]) <= 4 * 3e-3 + 1e-12);
  }
  CHECK(with.gaps.base_gap < without.gaps.base_gap);
}

TEST_CASE("diagnose --bed-covariance: the rows of a trajectory move together, and the weights say so", "[diagnosis]") {
  // Another packing moves a whole trajectory: the bed-to-bed deviations of neighbouring depth rows are
  // strongly correlated (measured 0.95 at lag 1 on the 2,000-disc model), which diagonal weights ignore.
  // With the covariance in the weights, residuals made of those beds' deviations and the measurement
  // noise whiten into nearly uncorrelated innovations: their lag-1 correlation falls well below the raw one.  On data of
  // the model's own kind (another bed, no effect) the verdict stays "none".
  using namespace molesim::diagnosis;
  const auto model = small_model();
  const std::vector<std::vector<std::string>> conds = {{"penetrator.speed=2.0"}, {"penetrator.speed=4.0"}};
  const Dataset data = synthesize(model, conds, {"bed.seed=40"}, 1e-4, 5, true, 2, 5e-4, "impact");
  DiagnoseOptions opt;
  opt.effects = {"tether_drag"};
  opt.ensemble = 2;
  opt.calib_iterations = 2;
  opt.workers = 2;
  opt.extra_conditions = false;
  opt.what_could_hide = false;
  opt.nested = false;
  opt.bed_covariance = true;
  const Diagnosis d = diagnose(model, data, opt);
  REQUIRE(d.noise.covariance);
  REQUIRE(d.noise.rho.size() > static_cast<std::size_t>(kDepth));
  REQUIRE(d.noise.rho[kDepth].size() > 1);
  CHECK(d.noise.rho[kDepth][0] == 1.0);
  CHECK(d.noise.rho[kDepth][1] > 0.8);
  // lag-1 correlation along each condition's depth rows, of the raw (diagonally weighted) and of the
  // whitened deviations of the scatter beds
  auto lag1 = [&](const std::vector<Eigen::VectorXd>& devs) {
    double num = 0, den = 0;
    for (const auto& v : devs)
      for (const auto& rows : d.problem.rows_in) {
        long prev = -1;
        for (long i : rows) {
          if (d.problem.rows[static_cast<std::size_t>(i)].obs != kDepth) continue;
          den += v(i) * v(i);
          if (prev >= 0) num += v(i) * v(prev);
          prev = i;
        }
      }
    return den > 0 ? num / den : 0.0;
  };
  std::vector<Eigen::VectorXd> raw;
  for (const auto& v : d.noise.dev) {
    // undo the whitening per block: x = L (W x)
    Eigen::VectorXd x = Eigen::VectorXd::Zero(v.size());
    for (std::size_t b = 0; b < d.noise.blocks.size(); ++b) {
      const auto& idx = d.noise.blocks[b];
      Eigen::VectorXd wb(static_cast<long>(idx.size()));
      for (std::size_t k = 0; k < idx.size(); ++k) wb(static_cast<long>(k)) = v(idx[k]);
      const Eigen::VectorXd xb = d.noise.chol[b] * wb;
      for (std::size_t k = 0; k < idx.size(); ++k) x(idx[k]) = xb(static_cast<long>(k));
    }
    raw.push_back(x);
  }
  // a residual of that kind: reality is one more packing about the mean of M (variance 1 + 1/M times a
  // bed's deviation from the K beds' mean, K / (K - 1) of that) plus the measurement noise
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 1.0);
  const double K = static_cast<double>(d.noise.dev.size()), M = d.noise.ensemble;
  std::vector<Eigen::VectorXd> resid, white;
  for (const auto& x : raw) {
    Eigen::VectorXd e = x * std::sqrt((1.0 + 1.0 / M) * K / (K - 1.0));
    for (long i = 0; i < e.size(); ++i) e(i) += d.problem.sigma(i) * g(rng);
    resid.push_back(e);
    white.push_back(d.noise.white(e));
  }
  const double r_raw = lag1(resid), r_white = lag1(white);
  INFO("lag-1 correlation of residuals made of the scatter beds' depth deviations and noise: raw " << r_raw << ", whitened " << r_white);
  // white innovations: a lag-1 correlation of n pairs scatters by 1/sqrt(n) about 0 (n ~ 300 here: 0.06);
  // 0.15 is ~2.7 of that
  CHECK(r_raw > 0.3);
  CHECK(std::abs(r_white) < 0.15);
  CHECK(d.verdict.verdict == "none");
}

TEST_CASE("diagnose --jacobian broyden: the same drag named from fewer model runs", "[diagnosis][cli]") {
  // Data with a hidden 0.5 N tether drag (about 3x its smallest detectable strength on this model,
  // 0.175 N: the 'what could hide' test) at three speeds, diagnosed twice: finite-difference Jacobians
  // at every Levenberg-Marquardt iteration, and Broyden's (finite differences once in the calibration,
  // the refits starting from the calibration's J and the fingerprint already run, secant updates).
  // Both must rank the drag first and agree on its strength within three of their combined standard
  // deviations; the refits must take at most half the runs (1 point per batch instead of 1 + 3).  The
  // verdicts are not asserted equal: on this packing (seed 5, 5 iterations) the finite-difference run
  // said `unexplained`, Broyden's `effect`, both with the drag first (2026-12-24).
  TempDir d("broyden");
  const std::string small = " --set bed.particles=600 --set bed.width=0.04 --set run.duration=0.02";
  const std::string diag = " --effects tether_drag,overburden --iterations 3 --ensemble 2 --workers 2 -q --no-plot";
  std::string err;
  REQUIRE(run("export-data" + small + " --set bed.seed=5 --set effects.tether_drag.enabled=true --set effects.tether_drag.force=0.5 --workers 2 --out '" +
                  (d.p / "drag.h5").string() + "'", d.p, &err) == 0);
  const auto diagnose = [&](const std::string& jac) {
    INFO(err);
    REQUIRE(run("diagnose --data '" + (d.p / "drag.h5").string() + "'" + small + diag + " --jacobian " + jac + " --out '" + (d.p / jac).string() + "'",
                d.p, &err) == 0);
    std::ifstream in(d.p / jac / "diagnosis.json");
    return nlohmann::json::parse(in);
  };
  const auto fd = diagnose("finite-difference"), br = diagnose("broyden");
  const auto runs_of = [](const nlohmann::json& j, const std::string& prefix) {
    long n = 0;
    for (const auto& s : j["model_runs_by_stage"])
      if (s["stage"].get<std::string>().rfind(prefix, 0) == 0) n += s["runs"].get<long>();
    return n;
  };
  INFO("finite differences: " << fd["verdict"] << ", " << fd["model_runs"] << " runs " << fd["model_runs_by_stage"].dump());
  INFO("broyden: " << br["verdict"] << ", " << br["model_runs"] << " runs " << br["model_runs_by_stage"].dump());
  CHECK(fd["jacobian"] == "finite-difference");
  CHECK(br["jacobian"] == "broyden");
  for (const auto* j : {&fd, &br}) {
    CHECK((*j)["verdict"] != "none");  // the drag is seen
    CHECK((*j)["ranking"][0]["effect"] == "tether_drag");
    long total = 0;
    for (const auto& s : (*j)["model_runs_by_stage"]) total += s["runs"].get<long>();
    CHECK(total == (*j)["model_runs"].get<long>());  // every run is counted in one stage
  }
  const auto strength = [](const nlohmann::json& j) { return j["ranking"][0]["params"]["force"].get<double>(); };
  const auto sd = [](const nlohmann::json& j) {
    return 0.5 * (j["ranking"][0]["interval"]["force"][1].get<double>() - j["ranking"][0]["interval"]["force"][0].get<double>());
  };
  CHECK(std::abs(strength(fd) - strength(br)) < 3.0 * std::hypot(sd(fd), sd(br)));
  CHECK(runs_of(br, "refit") <= runs_of(fd, "refit") / 2);
  CHECK(runs_of(br, "calibration") < runs_of(fd, "calibration"));
  CHECK(br["model_runs"].get<long>() < fd["model_runs"].get<long>());
  // --stop-at-noise on top (DiagnoseOptions::noise_stop): a fit also ends when its next step promises
  // less than the noise of comparing two ensemble means.  It can only end fits sooner, so never more
  // runs; the drag must still be first, its strength within three combined sd of the full fit's, and
  // every fit must say how it ended.
  REQUIRE(run("diagnose --data '" + (d.p / "drag.h5").string() + "'" + small + diag + " --jacobian broyden --stop-at-noise --out '" +
                  (d.p / "noise").string() + "'", d.p, &err) == 0);
  std::ifstream in(d.p / "noise" / "diagnosis.json");
  const auto ns = nlohmann::json::parse(in);
  INFO("broyden, stop at noise: " << ns["verdict"] << ", " << ns["model_runs"] << " runs " << ns["model_runs_by_stage"].dump() << " "
                                  << ns["fit_ends"].dump());
  CHECK(ns["stop_at_noise"] == true);
  CHECK(br["stop_at_noise"] == false);
  CHECK(ns["ranking"][0]["effect"] == "tether_drag");
  CHECK(std::abs(strength(ns) - strength(br)) < 3.0 * std::hypot(sd(ns), sd(br)));
  CHECK(ns["model_runs"].get<long>() <= br["model_runs"].get<long>());
  const std::set<std::string> ends = {"iterations", "tolerance", "noise"};
  CHECK(ends.count(ns["fit_ends"]["calibration"]["stopped"].get<std::string>()) == 1);
  CHECK(ns["fit_ends"]["calibration"]["noise_floor"].get<double>() > 0.0);  // the noise of these runs is never zero
  for (const auto& [name, e] : ns["fit_ends"]["refits"].items()) CHECK(ends.count(e["stopped"].get<std::string>()) == 1);
  CHECK(ns["fit_ends"]["refits"].contains("tether_drag"));
}

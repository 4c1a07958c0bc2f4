#pragma once
// What the commands of `molesim` share: the common options of a run command, the progress line, the
// run directory (prepare: scenario, DIR, bed, checkpoints; write_outputs: results.h5, summary.json,
// scenario.toml, results.xmf, all atomic; the plots), and one entry point per command (cmd_*.cpp).
// main.cpp only parses the options and dispatches.  Bad input: InputError, one line, exit code 2.
#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <H5Cpp.h>

#include "granular/state.hpp"
#include "io/checkpoint.hpp"
#include "io/results.hpp"
#include "runs/bench.hpp"
#include "runs/progress.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::app {

using scenarios::Scenario;
using runs::BenchOptions;
using runs::Progress;
using nlohmann::json;

struct Common {
  std::string scenario;
  std::vector<std::string> sets;
  std::string out;
  bool quiet = false;
  bool no_plot = false;
};

// ---- progress (progress.cpp) --------------------------------------------------------------------
struct ProgressLine;
struct ProgressHandle {
  Progress fn;  // empty when quiet
  std::shared_ptr<ProgressLine> line;
  void finish() const;
};
// One line on stderr, only when stderr is a terminal and not quiet; else an empty handle.
ProgressHandle progress_fn(bool quiet, const std::string& unit, std::vector<std::string> phases = {});

// ---- the run directory (run_dir.cpp) ------------------------------------------------------------
// What every run command does first: load and validate the scenario, create DIR, build or load the
// bed, and (run.checkpoint_every > 0) start the checkpoints; or, for `molesim resume DIR`, all of it
// from DIR's checkpoint manifest.
struct Prepared {
  Scenario sc;
  molesim::granular::BedState bed;
  io::BedInfo bed_info;
  std::chrono::steady_clock::time_point t0;
  std::unique_ptr<io::Checkpoints> ck;  // null: checkpoints off
};
Prepared prepare(const Common& o, const std::string& command);
// threads > 0: resume on that many threads (run.threads of the resumed scenario; the results do not
// depend on it, docs/checkpoints.md); 0: the original run's count.
Prepared prepare_resume(const std::string& dir, std::string& command, int threads = 0);
void prepare_out(const std::string& dir);
double seconds_since(std::chrono::steady_clock::time_point t0);
// summary.json's common part: the command, the scenario file, the bed (analysis::bed_json), the ranks.
json base_summary(const Scenario& sc, const std::string& command, const io::BedInfo& bi);
// results.h5 (scenario and command attributes + the command's groups), summary.json, scenario.toml;
// each written under a temporary name and renamed.  A run stopped by a blow-up (`incomplete`
// non-empty) writes the same files, marked: root attribute and summary key `incomplete`.
void write_outputs(const Common& o, const Scenario& sc, const std::string& command,
                   const std::function<void(H5::Group&)>& groups, json summary, const std::string& incomplete = "");
// tools/plot.py (or plot_diagnosis.py) on DIR; a missing python or script is a note, not an error.
void plot(const std::string& dir, const std::string& kind, bool quiet);
// Exit code of a run stopped by a blow-up (docs/hdf5.md, README): its results are written, marked.
constexpr int kExitBlowUp = 3;
int blow_up_exit(const Common& o, const std::string& incomplete);

// ---- the commands --------------------------------------------------------------------------------
int cmd_impact(const Common& o, Prepared p);  // cmd_runs.cpp
int cmd_tips(const Common& o, Prepared p);
int cmd_hammer(const Common& o, Prepared p);

struct BenchOpts {
  BenchOptions run;
  std::string out;
  bool quiet = false;
};
int cmd_bench(const BenchOpts& b);            // cmd_bench.cpp
int cmd_effects(bool as_json);                  // cmd_bed.cpp

struct DataOpts {
  std::string model, out;
  std::vector<std::string> conditions, sets;
  double noise = 1e-4, sample_every = 5e-4;
  double accel_noise = -1.0;     // m/s^2: < 0: no acceleration column
  double depth_offset = 0.0, time_origin = 0.0;  // what the synthetic gauge adds: depth + offset, read at t - origin
  unsigned seed = 1;
  bool no_sigma = false;
  std::string command = "impact";
  int workers = 0;
};
struct DiagOpts {
  std::string model, data, out, effects, truths, case_kinds, calibrate = "material.k,material.mu";
  std::vector<std::string> sets;
  bool selfcheck = false, quiet = false, no_plot = false;
  int cases = 10, workers = 0, iterations = 5, ensemble = 4;
  std::string twin = "alternate";
  std::string reality = "native";
  unsigned seed = 1;
  double noise = 1e-4;
  double ambiguity = 2.0;
  bool no_extra_conditions = false;
  bool bed_covariance = false;
  std::string jacobian = "finite-difference";
  bool stop_at_noise = false;
  double depth_offset_sigma = 0.0, time_origin_sigma = 0.0;  // nuisance priors (0: not fitted)
};
int cmd_export_data(const DataOpts& o);        // cmd_diagnose.cpp
int cmd_diagnose(const DiagOpts& o);

struct ExportOpts {
  std::string scenario;
  bool bench = false;
  long particles = 15000;
  std::vector<std::string> sets;
  std::string format = "lammps";
  std::string out;
  std::string scenario_out;
  bool with_penetrator = false;
  bool quiet = false;
  bool particles_given = false;
};
int cmd_export_bed(const ExportOpts& e);        // cmd_bed.cpp

}  // namespace molesim::app

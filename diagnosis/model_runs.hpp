#pragma once
// Runs of the model for the diagnosis: the model scenario + a condition's overrides + calibration
// values + effect switches, as single impacts or hammering runs, many at once.
//
// The bed: one relaxed bed per distinct set of bed.* overrides, built (or loaded from the cache) with
// the MODEL's material before any run, and shared by every run on it.  Calibration parameters and
// effects therefore act from the start of each run on the same packing (the packing is part of the
// experiment, not of the contact law); see docs/diagnosis.md.  Effects that change the bed's
// equilibrium (overburden, cohesion, ...: scenarios::settle_needed) settle it once per distinct bed and
// effect settings, also with the model's material, and every condition and calibration value shares
// that settled bed (a settle costs ~10 runs of the self-check model).
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "granular/state.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::diagnosis {

struct RunSpec {
  std::string command = "impact";     // impact | hammer
  std::vector<std::string> sets;      // applied in order after the model scenario
};

// A model trajectory on its own clock (t = 0 at release / at the first stroke).
struct Trace {
  std::vector<double> t, depth, velocity;  // depth of the reference point (m, + down)
  std::vector<double> stroke_depth;        // hammer: tip depth at the end of each stroke
  double wall_s = 0.0;
  std::string error;                       // non-empty: the model refused this run (tolerant batches)
};

class ModelRunner {
 public:
  ModelRunner(scenarios::Scenario model, int workers);
  // Runs every spec (concurrently on `workers` threads, each simulation on one thread, so results do
  // not depend on the number of workers).  A spec run before (same command and sets) is taken from
  // memory: a run is a deterministic function of its scenario.  Beds are prepared serially first (HDF5 is not thread-safe).
  // With tolerate_input_errors, a run the model refuses (InputError, e.g. a stiffer contact than
  // run.dt allows) comes back with Trace::error set instead of aborting the batch.
  std::vector<Trace> run(const std::vector<RunSpec>& specs, bool tolerate_input_errors = false);
  long runs_done() const { return runs_; }
  double sim_wall_s() const { return wall_; }
  const scenarios::Scenario& model() const { return model_; }
  std::function<void(long done, long total)> on_progress;  // after each run (called from one thread)
  // The scenario a spec resolves to (model <- sets), validated: throws InputError on a bad key.
  scenarios::Scenario resolve(const RunSpec& s) const;

 private:
  const granular::BedState& bed_for(const scenarios::Scenario& sc);
  std::string settle_key(const scenarios::Scenario& sc) const;  // "" when sc's effects leave the bed's equilibrium alone
  scenarios::Scenario model_;
  int workers_;
  std::map<std::string, granular::BedState> beds_;
  std::map<std::string, granular::BedState> settled_;  // beds settled under effects, by settle_key
  std::map<std::string, Trace> done_;  // every run so far, by command and sets: a repeated spec is not run again
  long runs_ = 0;
  double wall_ = 0.0;
};

// Linear interpolation of a trace quantity at time t (held at the last value after the run ended:
// a run stops once the penetrator is at rest).
double sample_at(const std::vector<double>& t, const std::vector<double>& v, double tq);

}  // namespace molesim::diagnosis

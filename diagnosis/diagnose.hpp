#pragma once
// The sim-to-real gap diagnosis (docs/diagnosis.md has the method with its equations).  Every model
// prediction is the mean over `ensemble` beds, the same beds at every parameter point (DEM is chaotic:
// single-run differences are mostly chaos).
//  1. calibrate the baseline's parameters (Levenberg-Marquardt in log-parameters, finite-difference
//     Jacobian) on the measured conditions;
//  2. localise the gap: normalised residuals per observable x phase x depth band, judged against the
//     noise level (measurement noise + the model's own bed-to-bed scatter);
//  3. attribute: screen each candidate effect by its fingerprint (the change it makes to the
//     observables) regressed against the residual, orthogonal to the calibration directions, scored
//     by the held-out (leave-one-condition-out) gap; refit the best ones (main strength together
//     with the calibration parameters, Levenberg-Marquardt with real runs); verify them on held-out
//     conditions with real runs; try the best pair;
//  4. verdict: effect | none | unexplained.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "diagnosis/data.hpp"
#include "diagnosis/model_runs.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::diagnosis {

struct DiagnoseOptions {
  std::vector<std::string> effects;                                 // empty: every effect that acts on the data's command
  std::vector<std::string> calibrate = {"material.k", "material.mu"};
  int workers = 0;                                                  // concurrent runs (0: all cores)
  int calib_iterations = 5;
  int ensemble = 4;                                                 // beds every model prediction is averaged over (common to all parameter points)
  double prior_sigma = 0.25;                                        // prior on log calibration parameters (+-28 %)
  double calib_range = 1.5;                                         // calibration bounds: model value / 1.5 ... x 1.5
  int refit_top = 3;                                                // candidates refitted (with k, mu) by real runs
  std::size_t max_samples = 240;                                    // per condition and observable
  double significance = 3.0;                                        // z threshold of a gap cell
  double min_shrink = 0.3;                                          // held-out shrink that makes a verdict "effect"
  double max_gap_after = 2.0;                                       // ... and the held-out gap (RMS / sigma) it must leave at most: closed
  std::function<void(const std::string& stage, long done, long total)> progress;
};

struct Series {           // one condition's curves on the data's time grid, for the report plots
  std::string name;
  std::vector<double> t, data, baseline, best;  // depth (m)
};

// The compared rows and what the diagnosis judged them against: enough to ask, from outside, how far
// a given change of the trajectories stands out of the noise after recalibration (the self-check's
// detectability of its hidden truth).
struct RowBasis {
  std::vector<int> cond, obs, phase, band;    // obs: 0 depth, 1 velocity, 2 stroke depth
  std::vector<double> t;                      // s (stroke index for stroke depth)
  std::vector<double> weight;                 // 1 / sigma_tot (measurement noise and bed-to-bed scatter)
  std::vector<std::vector<double>> J;         // weighted calibration directions w_i dy_i/dlog(theta_j), one per parameter
  double prior_sigma = 0.0;                   // the calibration's prior on log(theta) (0: none, a recalibration is free)
  std::vector<double> lo, hi;                 // the calibration's bounds on log(theta / theta_model) (empty: none)
};

struct DiagnoseResult {
  nlohmann::json json;      // diagnosis.json
  std::vector<Series> series;
  std::string report_md;    // report.md (figures are added by tools/plot.py)
  RowBasis basis;
};

// How far the change from `without` to `with` (one trace per condition, noise-free) stands out of what
// the diagnosis of `basis` can see: d_i = w_i (y_with,i - y_without,i), less what a recalibration b
// can mimic, b = argmin |d - J b|^2 + |o + b|^2 / sigma_p^2 within the calibration's bounds,
// lo <= o + b <= hi (the calibration's own prior and range: a recalibration is neither free nor
// unbounded; o = log(theta_without / theta_model), the calibration values of `without`), RMS over the
// rows in units of sigma_tot ("z", the unit of the held-out gap); the same
// with a free recalibration (plain least squares: the most any recalibration could hide, "z_no_prior"),
// before any recalibration ("z_raw"), and the largest RMS of one observable x phase x depth band cell
// after it ("z_cell_max").
struct Detectability {
  double z = 0, z_no_prior = 0, z_raw = 0, z_cell_max = 0;
};
Detectability detectability(const RowBasis& basis, const std::vector<Trace>& with, const std::vector<Trace>& without,
                            const std::vector<double>& theta_offset = {});
// The same with the change averaged over several packings: d = mean over q of w (y_with[q] - y_without[q]).
Detectability detectability(const RowBasis& basis, const std::vector<std::vector<Trace>>& with,
                            const std::vector<std::vector<Trace>>& without, const std::vector<double>& theta_offset = {});

DiagnoseResult diagnose(const scenarios::Scenario& model, const Dataset& data, const DiagnoseOptions& opt);

}  // namespace molesim::diagnosis

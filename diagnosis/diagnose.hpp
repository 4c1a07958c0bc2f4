#pragma once
// The sim-to-real gap diagnosis (docs/diagnosis.md has the method with its equations), as named
// stages over a typed result (Diagnosis below); every model prediction is the mean over `ensemble`
// beds, the same beds at every parameter point (DEM is chaotic: single-run differences are mostly chaos).
//  data          the measured runs as compared rows, phases, depth bands, held-out folds  (Problem)
//  noise         the model's own bed-to-bed scatter: the weight 1/sigma_tot of every row  (Noise, step 1)
//  calibration   the baseline's parameters by Levenberg-Marquardt in log-parameters with a prior
//                (diagnosis/lm.hpp)                                                        (Calibration, step 2)
//  gap map       normalised residuals per observable x phase x depth band against the noise,
//                and the baseline's held-out gap                                            (GapMap, step 3)
//  screening     each candidate effect's fingerprint regressed against the residual,
//                orthogonal to the calibration directions, scored by the held-out gap       (Screening, step 4)
//  refit         the best ones refitted with real runs, strength and calibration together   (Refits, step 4)
//  verification  the refits checked with real runs on held-out conditions; the best pair    (Verification, step 4)
//  nested        the candidate choice repeated inside each fold, held-out gap of the procedure (NestedCheck, step 5)
//  verdict       effect | ambiguous | none | unexplained, and the ranking                    (Verdict, step 6)
// diagnosis.json and report.md are written from the result (diagnosis/report.hpp).
#include <Eigen/Core>
#include <array>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "diagnosis/data.hpp"
#include "diagnosis/model_runs.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::diagnosis {

// Nuisance parameters of the measurement (step 2b), per condition: a depth offset delta (the depth
// gauge's zero; added to depth and stroke-depth rows) and a time origin tau (the data's t = 0 against
// the model's release or first stroke; the model is read at t + tau).  Each has a Gaussian prior of
// width sigma (0: not fitted).  They are profiled out (variable projection): every model prediction
// is followed by the (delta, tau) of each condition that minimise
// |w (z - y(t + tau) - delta)|^2 + delta^2 / sigma_delta^2 + tau^2 / sigma_tau^2 over that condition's
// rows, so that every later stage (calibration, fingerprints, held-out gaps) sees predictions with the
// nuisance already fitted.  A held-out condition's nuisance is fitted on its own rows: an offset of a
// new run is not predictable from the others, and these two parameters per condition are the price.
struct NuisanceSpec {
  double depth_offset_sigma = 0.0;     // m
  double time_origin_sigma = 0.0;      // s
  bool any() const { return depth_offset_sigma > 0 || time_origin_sigma > 0; }
};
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
  bool what_could_hide = true;                                      // a "none": each candidate's smallest detectable strength (step 7)
  bool extra_conditions = true;                                     // ... and which one extra condition would lower it most (runs)
  bool nested = true;                                               // the candidate choice repeated inside every held-out fold (step 5)
  bool bed_covariance = false;                                      // weights from the bed-to-bed covariance across rows, not its variance alone (step 1)
  NuisanceSpec nuisance;                                            // per-condition depth offset and time origin (step 2b; off by default)
  double ambiguity_dchi2 = 2.0;                                     // runner-up within this held-out chi^2 (effective rows): ambiguous
  // Jacobians of the calibration and the refits: finite differences at every iteration (false) or
  // finite differences once, the refits starting from the calibration's directions and the
  // fingerprint already run, and Broyden's secant update after each batch (true; lm.hpp, docs/diagnosis.md "Cost")
  bool broyden = false;
  // the calibration and the refits also stop when the next step's predicted gain is below the noise
  // of comparing two ensemble means (lm.hpp cost_noise; docs/diagnosis.md "Cost"): fewer runs where
  // the fit would only sample the chaos
  bool noise_stop = false;
  std::function<void(const std::string& stage, long done, long total)> progress;
};

struct Series {           // one condition's curves on the data's time grid, for the report plots
  std::string name;
  std::vector<double> t, data, baseline, best;  // depth (m)
};

// ---- the stages of a diagnosis, in the order they run ----------------------------------------------

enum Observable { kDepth = 0, kVelocity = 1, kStroke = 2, kAcceleration = 3 };

// One compared sample: a measured value of one observable at one time (or stroke) of one condition.
struct Row {
  int cond = 0, obs = kDepth, phase = 0, band = 0;
  double t = 0.0;        // s (stroke index for kStroke)
  double value = 0.0;    // measured, SI
  double sigma = 1.0;    // measurement noise (SI)
  // acceleration: the model's value is the velocity's central difference over +-h, h half the data's
  // sampling interval, (v(t + h) - v(t - h)) / 2h: what an accelerometer read once per sample sees of
  // the casing's (spiky, grain by grain) acceleration, its mean over one sample
  double h = 0.0;
};

// 1. data: the measured runs as compared rows, their phases and depth bands, and the
//    leave-one-condition-out folds every held-out number uses (docs/diagnosis.md, steps 1 and 3).
struct Problem {
  std::vector<Row> rows;
  std::vector<std::string> cond_names;
  std::vector<std::vector<std::string>> cond_sets;
  std::vector<double> noise;           // per condition, depth noise used (m)
  std::vector<bool> noise_estimated;
  std::string command;
  double max_depth = 0.0;
  int nbands = 4;
  std::vector<std::array<double, 4>> phase_times;  // per condition: contact, 0.8 v0, 0.2 v0, max depth
  Eigen::VectorXd value, sigma;                    // per row: measured value, measurement noise
  std::vector<std::vector<long>> rows_in;          // row indices per condition
  std::vector<std::vector<long>> train, test;      // per fold (= held-out condition): the other rows, its rows
  std::vector<long> every;                         // 0 ... rows - 1
  // One condition: there is nothing to hold out.  The one fold then trains and tests on all rows, so
  // every "held-out" number is an in-sample one (the fit to the data it is judged on); the report and
  // diagnosis.json say so (heldout_check = false), and a shrink there shows a fit, not a prediction.
  bool in_sample = false;
};

struct NuisanceFit {                   // per condition, at the calibrated baseline or under the best entry
  std::string effect;                  // the best entry's effect (empty: the baseline)
  std::vector<double> depth_offset, time_origin;
};

// The calibration parameters: fitted in log, within a factor calib_range of the model's values.
struct Parameters {
  std::vector<std::string> names;
  Eigen::VectorXd theta0, lo, hi;      // log of the model's values, bounds (log)
  double prior_sigma = 0.25;           // Gaussian prior on log(theta) around theta0
};

// 2. noise: the model's own bed-to-bed scatter on the rows and the weight of every residual,
//    w = 1 / sigma_tot, sigma_tot^2 = sigma_noise^2 + (1 + 1/M) sigma_model^2 (step 1).
struct Noise {
  int ensemble = 1;                    // M: beds every prediction is averaged over
  Eigen::VectorXd sig_model, sig_tot, w;
  // The weights as a whitening of residuals (and of model differences, calibration directions), x -> W x
  // with W^T W = C^-1.  Diagonal (the default): W = diag(w).  With the bed-to-bed covariance
  // (DiagnoseOptions::bed_covariance, step 1): per block of rows (one condition x observable, in time
  // order) C_b = diag(sigma_n^2) + (1 + 1/M) S_b, S_b(i, j) = sigma_m,i sigma_m,j rho(|i - j|), and
  // W_b = L_b^-1 (C_b = L_b L_b^T): each whitened row is the row's innovation given the block's earlier rows.
  bool covariance = false;
  std::vector<std::vector<long>> blocks;   // rows of each block, in order
  std::vector<Eigen::MatrixXd> chol;       // L_b
  std::vector<std::vector<double>> rho;    // per observable: the pooled, tapered correlation by lag (rows)
  Eigen::VectorXd white(const Eigen::VectorXd& x) const;
  Eigen::MatrixXd white(const Eigen::MatrixXd& x) const;
  // x given on the rows `rows` (a subset of whole blocks, e.g. one condition's), whitened as those rows
  Eigen::VectorXd white_on(const std::vector<long>& rows, const Eigen::VectorXd& x) const;
  // Each scatter bed's weighted deviation from their mean, w (y_q - mean_q y): samples of the bed-to-bed
  // covariance across the rows (a packing moves a whole trajectory, not one row).  A fit's parameters
  // move by A^-1 J^T d_q when reality is bed q instead of the mean: the "chaos" part of every interval.
  std::vector<Eigen::VectorXd> dev;
};

// One iteration of a Levenberg-Marquardt fit as logged: the parameter values tried (by name) and
// the cost, or why the model refused the point.
struct FitStep {
  int iteration = 0;
  std::vector<std::pair<std::string, double>> values;
  double cost = 0.0;
  std::string rejected;
};

// How a fit ended (LmResult::stopped: "iterations", "tolerance", "noise" with DiagnoseOptions::noise_stop,
// "start" or "refused"), and with the noise stop the gain the linear model promised for the next step
// against sqrt(2) x the cost's noise there (cost units).
struct FitEnd {
  std::string stopped;
  double predicted_gain = 0.0, noise_floor = 0.0;
};

// 3. calibration: the baseline's parameters fitted without any effect (step 2), and the weighted
//    residual and calibration directions everything after it is judged with.
struct Calibration {
  Eigen::VectorXd theta;               // fitted (log)
  Eigen::VectorXd y;                   // prediction there (ensemble mean)
  Eigen::MatrixXd J;                   // dy/dtheta there (unweighted)
  Eigen::MatrixXd Jw;                  // w J: the calibration directions
  Eigen::VectorXd r_si, r;             // residual z - y (SI) and weighted, w (z - y)
  Eigen::VectorXd theta_sd;            // one standard deviation of theta (log), Cov = s^2 (J_w^T J_w + prior)^-1,
                                       // s^2 = max(1, chi^2/dof) (1 + rho)/(1 - rho) (as the refits' intervals)
  std::vector<FitStep> log;
  FitEnd end;
};

// A cell of the gap map: one observable x phase x depth band.
struct GapCell {
  int obs = 0, phase = 0, band = 0;
  std::vector<long> idx;               // its rows
  double chi2n = 0, z = 0, rms_si = 0, bias_si = 0, t0 = 0, t1 = 0, neff = 0;
  bool significant = false;
};

// 4. gap map: where the calibrated model departs from the data beyond the noise (step 3), and the
//    held-out gap of the baseline every candidate is compared with.
struct GapMap {
  std::vector<GapCell> cells;
  int worst = -1;                      // the most significant significant cell (-1: none)
  std::vector<long> region;            // rows of the significant cells (sorted)
  Eigen::VectorXd e_base;              // held-out residuals of the baseline (weighted)
  double base_gap = 0, base_gap_region = 0;
  std::vector<double> condition_gap;   // the baseline's held-out gap per condition
};

// A candidate effect of the library: its main strength key and how the strength is read.
struct Candidate {
  std::string name, key;
  double lo = 0, hi = 1, def = 0;
  double null_value = 0;               // strength at which the effect does nothing (NaN: a switch)
};

struct Screen {
  std::size_t k = 0;                   // the candidate
  double cos2 = 0, beta = 0, fp_norm = 0, shrink = 0, gap_after = 0, gap_after_region = 0;
  std::string refused;                 // the model refused the run (e.g. dt too large for this effect)
  Eigen::VectorXd fp;                  // weighted fingerprint
  Eigen::VectorXd y;                   // prediction at the default strength
};

// 5. screening: every candidate's linear fingerprint against the residual (step 4).
struct Screening {
  bool ran = false;                    // a significant gap and at least one candidate
  std::vector<Candidate> candidates;
  std::vector<Screen> screens;         // one per candidate, in candidate order
  std::vector<std::size_t> order;      // screens by held-out shrink, best first
};

struct Refit {
  std::size_t k = 0;                   // the candidate
  double s_all = 0, s_lo = 0, s_hi = 0;
  double s_lo2 = 0, s_hi2 = 0;         // two standard deviations
  Eigen::VectorXd theta_sd;            // one standard deviation of the calibration fitted with it (log), the
                                       // larger of the model-based and the jackknife estimates as for the strength
  double residual_rho = 0;             // lag-1 autocorrelation of the refit's residual (widens the interval)
  std::string interval_from;           // "model" or "jackknife": the larger of the two estimates
  Eigen::VectorXd theta;               // calibration fitted together with the effect (log)
  double gap_after = 0, gap_after_region = 0, shrink = 0, shrink_region = 0;
  std::vector<double> s_fold;
  std::vector<Eigen::VectorXd> theta_fold;  // calibration of each fold (log), fitted without its condition
  bool verified = false;
  Eigen::VectorXd e_heldout;           // its held-out residuals (weighted; from runs once verified)
  double heldout_rho = 0;              // lag-1 autocorrelation of e_heldout along each series
  double base = 0, base_region = 0;    // held-out baseline gap this entry is compared with
  Eigen::VectorXd y_all;
  std::vector<FitStep> fit_log;
  FitEnd fit_end;
};

// 6. refits: the best screened candidates refitted with real runs, the calibration together with
//    the effect's strength, held-out numbers from linear refits per fold (step 4).
struct Refits {
  std::vector<Refit> refits;           // by linearised held-out shrink, best first
  std::map<std::size_t, std::string> refused;  // candidate -> why the model refused its refit
};

struct Pair {
  std::size_t a = 0, b = 0;            // candidates
  double s_a = 0, s_b = 0;             // their strengths (each one's own refit)
  double gap_before = 0, gap_after = 0, shrink = 0;
  bool better_than_best_single = false;
};

// 7. held-out verification: the refits checked with real runs on the conditions they were not
//    fitted to (and ranked by that), and the best pair (step 4).
struct Verification {
  double base = 0, base_region = 0;    // the baseline's verified held-out gaps
  Eigen::VectorXd e_base;              // the baseline's held-out residuals from runs (empty: refused)
  std::vector<Refit> refits;           // verified ones first, then by shrink
  std::optional<Pair> pair;
};

// 8. nested held-out check: the candidate CHOICE repeated inside every fold, so that the held-out
//    condition takes no part in choosing what predicts it (step 5).  Per fold c, on the other
//    conditions only: every screened candidate's linear model (calibration directions + fingerprint)
//    scored by an inner leave-one-condition-out over them (in sample when they are one condition), and
//    the alternative with the smallest inner gap chosen, the baseline (no effect) among them; condition c
//    is then predicted with real runs by what the fold
//    chose, at the strength and calibration fitted without c.  The procedure's held-out gap is the RMS
//    of these predictions over all conditions.
struct FoldChoice {
  int cond = 0;
  std::string effect;                  // empty: the fold chose no effect (the baseline)
  double strength = 0;
  double inner_before = 0, inner_after = 0;  // the inner held-out gaps of the baseline and of the choice
  bool from_verification = false;      // its prediction reused a verification run (else: its own run)
};
struct NestedCheck {
  bool ran = false;
  std::vector<FoldChoice> folds;
  double before = 0, after = 0, shrink = 0;  // the verified baseline's held-out gap, the procedure's
  int agree = 0;                       // folds that chose the overall best entry
};

// An entry of the ranking: a refitted candidate (with interval, calibration, fit) or a screened one.
struct HeldOutGaps {                   // RMS / sigma_tot on held-out conditions, overall and in the gap region
  double before = 0, after = 0, shrink = 0;
  double before_region = 0, after_region = 0, shrink_region = 0;  // shrink_region: refitted only
};
struct StrengthInterval {              // one standard deviation (refitted only); lo2, hi2: two
  double lo = 0, hi = 0, lo2 = 0, hi2 = 0, residual_rho = 0;
  std::string from;                    // "model" or "jackknife"
};
struct RankedEffect {
  std::string effect, param;           // the effect and the short name of its main strength key
  double strength = 0;
  HeldOutGaps gaps;
  double fingerprint_rms = 0;
  std::string method;
  bool refitted = false;               // refitted only from here on
  StrengthInterval interval;
  std::vector<double> fold_strengths;
  std::vector<std::pair<std::string, double>> calibration;
  std::vector<std::pair<std::string, std::array<double, 2>>> calibration_interval;  // one standard deviation
  std::vector<FitStep> fit_iterations;
  FitEnd fit_end;
  bool verified_with_runs = false;
};

// 9. verdict: effect | ambiguous | none | unexplained, the rule it was judged by and the ranking (step 6).
//    ambiguous: the best entry closes the gap, and so does the runner-up (both verified with runs), whose
//    held-out chi^2 counted in effective independent rows, n_eff (g_2^2 - g_1^2) with
//    n_eff = N (1 - rho)/(1 + rho), exceeds the best's by less than ambiguity_dchi2 (2: a likelihood
//    ratio below e, "substantial support" for both in Burnham & Anderson's scale).
struct Verdict {
  std::string verdict = "none";
  double significance = 0, cell_rms_over_noise = 2.0, min_shrink = 0, max_gap_after = 0;
  double ambiguity_dchi2 = 0;
  std::string runner_up;               // the runner-up the best entry was compared with (verified)
  double runner_up_dchi2 = -1;         // its held-out chi^2 excess over the best (effective rows); < 0: none compared
  std::vector<RankedEffect> ranking;
};

// 10. what could hide behind a "none" (step 7): per candidate effect, what its fingerprint at the
//    library's default strength leaves once a recalibration has absorbed what it can, and so the
//    smallest strength that would make a cell of the gap map significant.
//    d = w (y(s_def) - y(calibrated)), b = argmin |d - J b|^2 + |b|^2 / sigma_p^2 (the calibration's
//    prior, centred on the calibrated point: the fingerprint is small), l = d - J b, deflated per row by
//    the calibration's own uncertainty as the gap map does.  A cell c of the map (its rows, n_eff from the
//    data's residual there) is significant when its chi^2/n = X_c + m_c (X_c: the cell's chi^2/n in these
//    data, below the bars; m_c: the mean of l^2 over it) passes both bars, X_c + m_c > 4 and
//    (X_c + m_c - 1) / sqrt(2 / n_eff) > significance.  The trace is linear in the strength near its null,
//    m_c quadratic, so the smallest detectable strength is s_null + (s_def - s_null) min_c sqrt(m_needed,c / m_c).  absorbed = 1 - |l|^2 / |d|^2 (before the
//    deflation) is the share of the fingerprint the recalibration mimics (near 1: degenerate with it),
//    mostly through `partner`.
struct HiddenEffect {
  std::string effect, param;
  double null_strength = 0, default_strength = 0;  // NaN null: a switch (on / off)
  double cell_z_default = 0;                       // the most sensitive cell's significance at the default
  std::string cell;                                // that cell: observable / phase / depth band
  double min_detectable = 0;                       // NaN: the effect leaves no trace here (or a switch not seen)
  bool beyond_range = false;                       // min_detectable is above the library's range for it
  double absorbed = 0;
  std::string partner;                             // the calibration parameter that absorbs most of it
  std::string refused;                             // the model refused the effect's run
  // The one extra condition (of Sensitivity::options) that would lower min_detectable most, with the
  // smallest detectable strength and the absorbed share once its rows are added; empty: none helps.
  std::string extra_condition;
  double extra_min_detectable = 0, extra_absorbed = 0;
};
// 10b. which extra condition would break a degeneracy (step 7): the data's first condition run again
//    with one control changed (impact: penetrator.speed or .mass x 0.5, x 2; hammer: mole.stroke x 0.7,
//    x 1.4, mole.initial_depth x 1.5), on the same beds at the calibrated point, its calibration
//    directions and every candidate's fingerprint; its rows (the first condition's times and weights)
//    are added to the data's and the recalibration and the smallest detectable strength recomputed,
//    the new condition's own cell taken at chi^2/n = 1 (no data there yet: the noise alone) with
//    n_eff from the data's lag-1 correlation.  The one with the smallest strength is named per effect.
struct ExtraCondition {
  std::string set;                 // e.g. "penetrator.speed=1.8"
  std::string refused;             // the model refused its runs
};
struct Sensitivity {
  bool ran = false;
  std::vector<HiddenEffect> effects;
  std::vector<ExtraCondition> options;  // the extra conditions tried (empty: extra_conditions off)
  long extra_runs = 0;
};

struct Diagnosis {
  Problem problem;
  Parameters parameters;
  Noise noise;
  Calibration calibration;
  GapMap gaps;
  Screening screening;
  Refits refits;
  Verification verification;
  NestedCheck nested;
  Verdict verdict;
  Sensitivity sensitivity;             // for a "none" verdict
  NuisanceSpec nuisance;
  NuisanceFit nuisance_fit;            // at the baseline; empty when no nuisance is fitted
  NuisanceFit nuisance_best;           // under the best refitted entry (empty: none)
  long model_runs = 0;
  std::vector<std::pair<std::string, long>> runs_by_stage;  // model runs per stage, in the order the stages ran
  bool broyden = false;                                     // DiagnoseOptions::broyden
  bool noise_stop = false;                                  // DiagnoseOptions::noise_stop
  double sim_wall_s = 0.0;
};

// The compared rows and what the diagnosis judged them against: enough to ask, from outside, how far
// a given change of the trajectories stands out of the noise after recalibration (the self-check's
// detectability of its hidden truth).
struct RowBasis {
  std::vector<int> cond, obs, phase, band;    // obs: 0 depth, 1 velocity, 2 stroke depth, 3 acceleration
  std::vector<double> t;                      // s (stroke index for stroke depth)
  std::vector<double> h;                      // acceleration rows: the half-window of Row::h
  std::vector<double> weight;                 // 1 / sigma_tot (measurement noise and bed-to-bed scatter)
  std::function<Eigen::VectorXd(const Eigen::VectorXd&)> whiten;  // set: the diagnosis's full whitening (Noise::white) of an SI difference, used instead of weight
  std::vector<std::vector<double>> J;         // weighted calibration directions w_i dy_i/dlog(theta_j), one per parameter
  double prior_sigma = 0.0;                   // the calibration's prior on log(theta) (0: none, a recalibration is free)
  std::vector<double> lo, hi;                 // the calibration's bounds on log(theta / theta_model) (empty: none)
};

// What a diagnosis writes next to its JSON and uses outside: the overlays of the report and the
// compared rows (detectability below).
std::vector<Series> overlay_series(const Diagnosis& d);
RowBasis row_basis(const Diagnosis& d);

// Names of what the rows are grouped by, as diagnosis.json and report.md give them.
const char* observable_name(int obs);
std::string phase_name(const Problem& p, int phase);
std::array<double, 2> depth_band(const Problem& p, int band);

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

Diagnosis diagnose(const scenarios::Scenario& model, const Dataset& data, const DiagnoseOptions& opt);

}  // namespace molesim::diagnosis

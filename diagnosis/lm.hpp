#pragma once
// A bounded Levenberg-Marquardt least-squares fit with a finite-difference Jacobian and an optional
// Gaussian prior on the leading parameters (docs/diagnosis.md, steps 2 and 4: the calibration and the
// joint refit of an effect's strength with the calibration).
//
//   cost(p) = |w (z - y(p))|^2 + |p_head - c|^2 / sigma^2      (p_head: the first c.size() parameters)
//
// Why this shape: every evaluation of y is a batch of expensive, chaotic model runs, so the point and
// its n finite-difference neighbours are asked for TOGETHER (one batch per iteration, run
// concurrently), the iteration count is small and fixed, and a point the model refuses (e.g. a
// contact stiffer than the time step can carry) rejects the step instead of ending the fit.  The
// finite-difference steps are signed by the caller (backwards at an upper bound, where a forward step
// would be clamped away); each step is capped per parameter and clamped into [lo, hi].
//
// The Jacobian (docs/diagnosis.md, "Cost"): by default finite differences at every iteration, n + 1
// points per batch.  With `broyden`, finite differences once (or the caller's J0, e.g. the
// calibration's directions and an effect's fingerprint, already run) and afterwards Broyden's
// rank-one secant update from every trial point, one point per batch:
//   J <- J + (dy - J s) (D s)^T / (s^T D s),   s = p_trial - p_best, dy = y_trial - y_best,
// the least change of J in the norm scaled by D = diag(1 / h_j^2) (h the finite-difference steps at the
// start: log stiffness and an effect's strength are in different units) that makes J s = dy exact
// (Broyden 1965; Dennis & Schnabel 1996, ch. 8).  A secant over a whole step is a derivative of a
// chaotic ensemble mean over a larger interval than a 10 % finite difference, so it is no noisier.  After
// two steps in a row that did not lower the cost, the next batch takes finite differences again.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

namespace molesim::diagnosis {

// The model at several points at once: y at each point, or why it refused one of them.
struct LmEvaluation {
  std::vector<Eigen::VectorXd> y;
  std::string refused;  // non-empty: no prediction (the step is rejected; at the start point the fit ends)
};

struct LmProblem {
  Eigen::VectorXd data, weight;   // z and w of the cost (one per row)
  // set: the cost's weighting as a whitening W (cost |W (z - y)|^2, J_w = W J) instead of diag(weight)
  std::function<Eigen::MatrixXd(const Eigen::MatrixXd&)> whiten;
  Eigen::VectorXd lo, hi;         // bounds of each parameter
  Eigen::VectorXd max_step;       // a step moves parameter j by at most max_step(j)
  Eigen::VectorXd tolerance;      // converged: the next step moves no parameter j by tolerance(j) or more
  // Gaussian prior on the first prior_centre.size() parameters (the others get a tiny ridge only)
  Eigen::VectorXd prior_centre;
  double prior_sigma = 1.0;
  int iterations = 5;             // model batches at most (at least 1)
  // signed finite-difference step of every parameter at p
  std::function<Eigen::VectorXd(const Eigen::VectorXd& p)> fd_step;
  // y at every point (iteration: 0-based index of the batch, for progress and for telling a refused
  // start from a refused trial step)
  std::function<LmEvaluation(int iteration, const std::vector<Eigen::VectorXd>& points)> model;
  // Broyden updates instead of finite differences after the first batch (above)
  bool broyden = false;
  // with broyden: dy/dp known at the start (rows x n, unweighted): no finite differences in batch 1
  Eigen::MatrixXd J0;
  // with J0: points whose y is known (already run); the one nearest the start (norm D) gives the first secant
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> known;
  // with broyden: one more batch at the end, the n finite-difference neighbours of the best point, so the
  // J returned (which the intervals are built from) is the model's local one, not the secant's (the
  // secant steers the steps well but does not converge to the Jacobian: docs/diagnosis.md, "Cost")
  bool final_fd = false;
  // set: the standard deviation of the cost at a point whose ensemble-mean prediction is y, from the
  // ensemble's own chaos (diagnose.cpp, cost_noise).  The fit then also stops when the next step's
  // predicted gain (the linearised cost at the best point minus at the step) is below sqrt(2) times it,
  // the noise of comparing two points each run on their own: such a step can neither be confirmed nor
  // refuted by a run, and trying it only samples the chaos (docs/diagnosis.md, "Cost").
  std::function<double(const Eigen::VectorXd& y)> cost_noise;
};

// One batch of the fit: the point tried and its cost, or why the model refused it.
struct LmStep {
  int iteration = 0;              // 1-based
  Eigen::VectorXd p;
  double cost = 0.0;
  std::string rejected;           // non-empty: the model refused the point (p, cost unset)
};

struct LmResult {
  Eigen::VectorXd p, y;           // best point and its prediction
  Eigen::MatrixXd J;              // dy/dp there (unweighted; by finite differences, or with broyden the secant's unless final_fd)
  double cost = 1e300;
  std::vector<LmStep> log;
  std::string refused;            // non-empty: the model refused the start point (nothing fitted)
  int points = 0;                 // parameter points asked of the model (each is one ensemble of runs per condition)
  int fd_batches = 0;             // batches that took finite differences
  // why the fit ended: "iterations" (the cap), "tolerance" (the next step moves no parameter by its
  // tolerance), "noise" (the next step's predicted gain is below the cost's noise, cost_noise), "start"
  // (no parameter), "refused" (the model refused the start point)
  std::string stopped;
  double noise_floor = 0.0;       // with cost_noise: sqrt(2) x the cost's noise at the best point when the fit ended
  double predicted_gain = 0.0;    // the linearised gain of the step the fit would have tried next
};

LmResult lm_fit(const LmProblem& problem, Eigen::VectorXd start);

}  // namespace molesim::diagnosis

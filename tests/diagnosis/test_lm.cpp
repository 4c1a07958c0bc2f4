// The bounded Levenberg-Marquardt fit of the diagnosis (diagnosis/lm.hpp) on problems with known
// answers: noiseless data of a nonlinear and of a polynomial model are fitted exactly, a minimum
// outside the box ends on the bound (the other parameter at its constrained optimum), the prior pulls
// a linear fit toward its centre by the analytic amount, and a point the model refuses rejects the
// step (at the start: the fit ends).
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "diagnosis/lm.hpp"

using Eigen::VectorXd;
using molesim::diagnosis::LmEvaluation;
using molesim::diagnosis::LmProblem;
using molesim::diagnosis::LmResult;

namespace {
VectorXd grid(int n) {
  VectorXd t(n);
  for (int i = 0; i < n; ++i) t(i) = static_cast<double>(i) / (n - 1);
  return t;
}

// A problem on the rows t with y(p, t) given pointwise, unit weights, wide bounds, no prior, forward
// finite differences of 1e-7 (backwards at an upper bound).
LmProblem problem(const VectorXd& t, const VectorXd& data, long n, const std::function<double(const VectorXd&, double)>& y) {
  LmProblem pb;
  pb.data = data;
  pb.weight = VectorXd::Ones(t.size());
  pb.lo = VectorXd::Constant(n, -10.0);
  pb.hi = VectorXd::Constant(n, 10.0);
  pb.max_step = VectorXd::Constant(n, 1.0);
  pb.tolerance = VectorXd::Constant(n, 1e-12);
  pb.iterations = 200;
  pb.fd_step = [&pb](const VectorXd& p) {
    VectorXd h(p.size());
    for (long j = 0; j < p.size(); ++j) h(j) = p(j) + 1e-7 > pb.hi(j) ? -1e-7 : 1e-7;
    return h;
  };
  pb.model = [t, y](int, const std::vector<VectorXd>& points) {
    LmEvaluation ev;
    for (const VectorXd& p : points) {
      VectorXd v(t.size());
      for (long i = 0; i < t.size(); ++i) v(i) = y(p, t(i));
      ev.y.push_back(v);
    }
    return ev;
  };
  return pb;
}

// y = a exp(b t) on noiseless data of a = 2, b = -1.5
LmProblem exponential_problem(const VectorXd& t) {
  VectorXd data(t.size());
  for (long i = 0; i < t.size(); ++i) data(i) = 2.0 * std::exp(-1.5 * t(i));
  return problem(t, data, 2, [](const VectorXd& p, double x) { return p(0) * std::exp(p(1) * x); });
}
}  // namespace

TEST_CASE("lm_fit: an exponential model is recovered from noiseless data", "[diagnosis][lm]") {
  const VectorXd t = grid(25);
  LmProblem pb = exponential_problem(t);
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(2, 0.5));
  REQUIRE(f.refused.empty());
  CHECK(f.p(0) == Approx(2.0).margin(1e-8));
  CHECK(f.p(1) == Approx(-1.5).margin(1e-8));
  CHECK(f.cost < 1e-14);
  CHECK(f.y(3) == Approx(pb.data(3)).margin(1e-9));
  // the Jacobian at the solution: dy/da = exp(b t), dy/db = a t exp(b t)
  CHECK(f.J(10, 0) == Approx(std::exp(-1.5 * t(10))).epsilon(1e-5));
  CHECK(f.J(10, 1) == Approx(2.0 * t(10) * std::exp(-1.5 * t(10))).epsilon(1e-5));
  // the log: every batch, 1-based, the start first, costs never below the best
  REQUIRE(f.log.size() >= 3);
  CHECK(f.log.front().iteration == 1);
  CHECK(f.log.front().p(0) == 0.5);
  for (const auto& s : f.log) CHECK(s.cost >= f.cost);
}

TEST_CASE("lm_fit: a quadratic model is recovered and the iteration cap holds", "[diagnosis][lm]") {
  const VectorXd t = grid(15);
  auto y = [](const VectorXd& p, double x) { return p(0) + p(1) * x + p(2) * x * x; };
  VectorXd data(t.size());
  for (long i = 0; i < t.size(); ++i) data(i) = 0.3 - 2.0 * t(i) + 4.5 * t(i) * t(i);
  LmProblem pb = problem(t, data, 3, y);
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(3));
  CHECK(f.p(0) == Approx(0.3).margin(1e-7));
  CHECK(f.p(1) == Approx(-2.0).margin(1e-7));
  CHECK(f.p(2) == Approx(4.5).margin(1e-7));
  // capped steps (max 1 per parameter) cannot reach p2 = 4.5 in fewer than 5 batches
  pb.iterations = 3;
  const LmResult g = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(3));
  CHECK(g.log.size() == 3);
  CHECK(g.p(2) <= 2.0 + 1e-12);
}

TEST_CASE("lm_fit: a minimum outside the box ends on the bound", "[diagnosis][lm]") {
  // y = p on data 5 within [0, 2] (a forward finite difference at the bound would leave the box: the
  // step is backwards there)
  const VectorXd t = grid(5);
  LmProblem one = problem(t, VectorXd::Constant(t.size(), 5.0), 1, [](const VectorXd& p, double) { return p(0); });
  one.lo(0) = 0.0;
  one.hi(0) = 2.0;
  const LmResult f = molesim::diagnosis::lm_fit(one, VectorXd::Constant(1, 0.5));
  CHECK(f.p(0) == 2.0);
  CHECK(f.cost == Approx(5.0 * 9.0));
  CHECK(f.J(0, 0) == Approx(1.0));
  // y = a + b t on data 3 + t with a in [-10, 2] or [3.5, 10]: a ends on the bound, every point tried
  // inside the box (the bound is met by clamping, not by a projected step: b is not refitted at
  // fixed a, so only the bound is asserted)
  auto y = [](const VectorXd& p, double x) { return p(0) + p(1) * x; };
  const VectorXd data = (3.0 + t.array()).matrix();
  LmProblem pb = problem(t, data, 2, y);
  pb.hi(0) = 2.0;
  const LmResult g = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  CHECK(g.p(0) == 2.0);
  for (const auto& s : g.log) CHECK(s.p(0) <= 2.0);
  pb.hi(0) = 10.0;
  pb.lo(0) = 3.5;
  const LmResult h = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(2, 4.0));
  CHECK(h.p(0) == 3.5);
  for (const auto& s : h.log) CHECK(s.p(0) >= 3.5);
}

TEST_CASE("lm_fit: the prior pulls a linear fit toward its centre by the analytic amount", "[diagnosis][lm]") {
  // y = p x, weights w: the minimum of |w (z - p x)|^2 + (p - c)^2 / s^2 is
  // p* = (sum w^2 x z + c / s^2) / (sum w^2 x^2 + 1 / s^2)
  const VectorXd x = grid(8);
  auto y = [](const VectorXd& p, double v) { return p(0) * v; };
  VectorXd data(x.size()), w(x.size());
  for (long i = 0; i < x.size(); ++i) {
    data(i) = 3.0 * x(i) + (i % 2 ? 0.05 : -0.05);
    w(i) = 1.0 + 0.1 * static_cast<double>(i);
  }
  LmProblem pb = problem(x, data, 1, y);
  pb.weight = w;
  pb.prior_centre = VectorXd::Constant(1, 1.0);
  pb.prior_sigma = 0.4;
  const double ip = 1.0 / (0.4 * 0.4);
  const double sxz = (w.array().square() * x.array() * data.array()).sum(), sxx = (w.array().square() * x.array().square()).sum();
  const double expected = (sxz + 1.0 * ip) / (sxx + ip);
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(1));
  CHECK(f.p(0) == Approx(expected).epsilon(1e-9));
  CHECK(std::abs(f.p(0) - 3.0) > 0.1);  // the pull is real: well away from the unregularised 3
  const double cost = (w.array() * (data - expected * x).array()).matrix().squaredNorm() + (expected - 1.0) * (expected - 1.0) * ip;
  CHECK(f.cost == Approx(cost).epsilon(1e-9));
  // without the prior: the plain weighted least squares
  pb.prior_centre.resize(0);
  const LmResult g = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(1));
  CHECK(g.p(0) == Approx(sxz / sxx).epsilon(1e-9));
}

TEST_CASE("lm_fit: a refused point rejects the step, a refused start ends the fit", "[diagnosis][lm]") {
  const VectorXd t = grid(6);
  auto y = [](const VectorXd& p, double x) { return p(0) * x; };
  const VectorXd data = 2.0 * t;
  LmProblem pb = problem(t, data, 1, y);
  const auto inner = pb.model;
  // the model refuses the first trial step (e.g. a contact too stiff for the time step)
  pb.model = [inner](int it, const std::vector<VectorXd>& points) {
    if (it == 1) return LmEvaluation{{}, "too stiff"};
    return inner(it, points);
  };
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(1, 0.9));
  REQUIRE(f.refused.empty());
  REQUIRE(f.log.size() >= 3);
  CHECK(f.log[1].iteration == 2);
  CHECK(f.log[1].rejected == "too stiff");
  CHECK(f.log[2].p(0) > 0.9);  // backed off: half a (more damped) step from the best point
  CHECK(f.log[2].p(0) < 1.9);
  CHECK(f.p(0) == Approx(2.0).margin(1e-8));
  // refused at the start: nothing fitted
  pb.model = [inner](int it, const std::vector<VectorXd>& points) {
    if (it == 0) return LmEvaluation{{}, "too stiff at the start"};
    return inner(it, points);
  };
  const LmResult g = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(1, 1.6));
  CHECK(g.refused == "too stiff at the start");
  CHECK(g.log.empty());
  CHECK(g.p.size() == 0);
}

TEST_CASE("lm_fit with Broyden updates: the same minimum from fewer model points", "[diagnosis][lm]") {
  // the exponential of the first test: finite differences at every batch (3 points each) against
  // finite differences once and secant updates (1 point per batch)
  const VectorXd t = grid(25);
  LmProblem pb = exponential_problem(t);
  pb.tolerance = VectorXd::Constant(2, 1e-9);
  const LmResult fd = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(2, 0.5));
  pb.broyden = true;
  const LmResult br = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(2, 0.5));
  REQUIRE(br.refused.empty());
  CHECK(br.p(0) == Approx(2.0).margin(1e-6));
  CHECK(br.p(1) == Approx(-1.5).margin(1e-6));
  CHECK(fd.points == 3 * static_cast<int>(fd.log.size()));
  CHECK(fd.fd_batches == static_cast<int>(fd.log.size()));
  // one batch of finite differences at the start, refreshed only after two failed steps in a row
  CHECK(br.fd_batches >= 1);
  CHECK(br.points == static_cast<int>(br.log.size()) + 2 * br.fd_batches);
  CHECK(br.points < fd.points);
  // (a secant Jacobian need not converge to the true one, Dennis & Schnabel 1996 sec. 8.2: J is not
  // asserted; what the diagnosis uses from it is the step, and the minimum above)
  WARN("finite differences: " << fd.points << " points in " << fd.log.size() << " batches; Broyden: " << br.points << " in "
                              << br.log.size() << " (" << br.fd_batches << " with finite differences)");
}

TEST_CASE("lm_fit with Broyden updates and a known Jacobian: no finite differences, the secant corrects J0", "[diagnosis][lm]") {
  // y = a + b t on data 1 - 2 t.  J0 has the right first column and half the true second one (as a
  // fingerprint taken at another point would); the known point (0, 0) with y = 0 gives the first
  // secant, which makes J exact along the step (J s = dy); the fit must end at (1, -2) without a
  // single batch of finite differences.
  const VectorXd t = grid(9);
  auto y = [](const VectorXd& p, double x) { return p(0) + p(1) * x; };
  const VectorXd data = (1.0 - 2.0 * t.array()).matrix();
  LmProblem pb = problem(t, data, 2, y);
  pb.broyden = true;
  pb.iterations = 30;
  pb.tolerance = VectorXd::Constant(2, 1e-10);
  pb.J0.resize(t.size(), 2);
  pb.J0.col(0).setOnes();
  pb.J0.col(1) = 0.5 * t;
  pb.known.push_back({VectorXd::Zero(2), VectorXd::Zero(t.size())});
  const VectorXd start = (VectorXd(2) << 0.2, 0.3).finished();
  const LmResult f = molesim::diagnosis::lm_fit(pb, start);
  REQUIRE(f.refused.empty());
  CHECK(f.fd_batches == 0);
  CHECK(f.points == static_cast<int>(f.log.size()));
  CHECK(f.p(0) == Approx(1.0).margin(1e-6));
  CHECK(f.p(1) == Approx(-2.0).margin(1e-6));
  // J0 left uncorrected would have stepped b twice as far as the truth calls for each time: more
  // batches; the secant's J reproduces the model's change along the last step
  CHECK(static_cast<int>(f.log.size()) < 30);
}

TEST_CASE("lm_fit with Broyden updates and final_fd: the Jacobian returned is the model's local one", "[diagnosis][lm]") {
  // The exponential again.  At the minimum (a, b) = (2, -1.5) the true Jacobian is dy/da = exp(b t),
  // dy/db = a t exp(b t).  The secant's J need not be it (0.80 against 0.54 in one entry, measured);
  // with final_fd one more batch of the n = 2 neighbours of the best point replaces it by forward
  // differences of step h = 1e-7, whose error is h/2 |d2y/dp2| <= 1e-7 (|d2y/db2| = a t^2 exp(b t) <= 2):
  // tolerance 1e-6 per entry, plus the distance of the best point from the minimum (< 1e-6) times the
  // mixed derivative (<= 2 t exp(bt) < 1): 3e-6 in all.
  const VectorXd t = grid(25);
  LmProblem pb = exponential_problem(t);
  pb.tolerance = VectorXd::Constant(2, 1e-9);
  pb.broyden = true;
  const LmResult sec = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(2, 0.5));
  pb.final_fd = true;
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Constant(2, 0.5));
  REQUIRE(f.refused.empty());
  CHECK(f.p(0) == Approx(2.0).margin(1e-6));
  CHECK(f.p(1) == Approx(-1.5).margin(1e-6));
  double err = 0.0, err_sec = 0.0;
  for (long i = 0; i < t.size(); ++i) {
    const double e = std::exp(f.p(1) * t(i));
    err = std::max({err, std::abs(f.J(i, 0) - e), std::abs(f.J(i, 1) - f.p(0) * t(i) * e)});
    err_sec = std::max({err_sec, std::abs(sec.J(i, 0) - e), std::abs(sec.J(i, 1) - f.p(0) * t(i) * e)});
  }
  WARN("largest Jacobian error: secant " << err_sec << ", with final_fd " << err);
  CHECK(err < 3e-6);
  CHECK(err_sec > 100.0 * err);  // the secant's is not (else the test would not tell them apart)
  // the same steps as without final_fd, plus one batch of n points
  CHECK(f.log.size() == sec.log.size());
  CHECK(f.points == sec.points + 2);
  CHECK(f.fd_batches == sec.fd_batches + 1);
}

TEST_CASE("lm_fit with cost_noise: the predicted gain of the next step against the noise floor", "[diagnosis][lm]") {
  // y = a + b t on data 1 - 2 t from (0, 0): a linear model, so the linearised gain of the step the
  // fit would take next is that step's exact gain (the cost there, computed here, minus the cost at
  // the start).  A floor above it stops the fit after the first batch, at the start, with the floor
  // sqrt(2) x the given noise; a floor of 0 lets it run to the minimum as without cost_noise.  The
  // step cap is wide: unclamped, a stronger damping only shortens the step and lowers its gain (the
  // Levenberg-Marquardt path), so no damper step the fit tries instead can pass the floor either.
  const VectorXd t = grid(9);
  auto y = [](const VectorXd& p, double x) { return p(0) + p(1) * x; };
  const VectorXd data = (1.0 - 2.0 * t.array()).matrix();
  LmProblem pb = problem(t, data, 2, y);
  pb.max_step = VectorXd::Constant(2, 10.0);
  pb.tolerance = VectorXd::Constant(2, 1e-10);
  pb.iterations = 2;  // the start and one step: the step it takes is the one the stopped fit declined
  const LmResult two = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  REQUIRE(two.log.size() == 2);
  const double c0 = data.squaredNorm(), c1 = two.log[1].cost;
  CHECK(two.stopped == "iterations");
  pb.iterations = 50;
  const double sigma = (c0 - c1) / std::sqrt(2.0) * 1.01;  // the floor just above the gain
  pb.cost_noise = [sigma](const VectorXd&) { return sigma; };
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  CHECK(f.stopped == "noise");
  CHECK(f.log.size() == 1);
  CHECK(f.points == 3);  // the start and its two finite-difference neighbours
  CHECK(f.p.norm() == 0.0);
  CHECK(f.noise_floor == Approx(std::sqrt(2.0) * sigma).epsilon(1e-12));
  CHECK(f.predicted_gain == Approx(c0 - c1).epsilon(1e-6));  // exact but for the finite differences' 1e-7
  CHECK(c0 - c1 > 0.99 * c0);  // that step went (nearly) all the way
  pb.cost_noise = [sigma](const VectorXd&) { return sigma / 1.02; };  // the floor just below: it steps
  const LmResult g = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  CHECK(g.log.size() >= 2);
  pb.cost_noise = [](const VectorXd&) { return 0.0; };
  const LmResult h = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  CHECK(h.stopped == "tolerance");
  CHECK(h.p(0) == Approx(1.0).margin(1e-6));
  CHECK(h.p(1) == Approx(-2.0).margin(1e-6));
}

TEST_CASE("lm_fit with cost_noise: on a chaotic model it stops sampling the chaos, as accurate as the full run", "[diagnosis][lm]") {
  // y = a + b t + c xi(p): xi a standard normal per row that changes with every parameter point (as an
  // ensemble mean of chaotic runs does), c = 0.01; data 1 - 2 t plus noise of s = 0.05.  Weights
  // 1 / sigma_tot, sigma_tot^2 = s^2 + c^2 (as the diagnosis weighs), so the chaos's whitened covariance
  // is k I, k = c^2 / sigma_tot^2, and the cost's noise at a whitened residual r is sqrt(4 k |r|^2 + 2 N k^2)
  // (diagnose.cpp cost_noise).  Without the stop the fit goes on proposing ever smaller steps that the
  // chaos accepts or rejects at random until the tolerance; with it, it ends within a few batches.  Both
  // must land within the statistical error of a straight-line fit: sd(a), sd(b) from sigma_tot^2 (X^T X)^-1
  // (the data noise) plus the chaos of the one point the fit ends on (c^2 per row), 4 sd.
  const int N = 60;
  const double s = 0.05, c = 0.01, st = std::sqrt(s * s + c * c), k = c * c / (st * st);
  const VectorXd t = grid(N);
  auto xi = [](const VectorXd& p, long i) {
    std::uint64_t h = 1469598103934665603ULL;
    for (long j = 0; j < p.size(); ++j) {
      std::uint64_t bits;
      const double v = p(j);
      std::memcpy(&bits, &v, sizeof bits);
      h = (h ^ bits) * 1099511628211ULL;
    }
    std::mt19937_64 g(h + static_cast<std::uint64_t>(i));
    return std::normal_distribution<double>(0.0, 1.0)(g);
  };
  VectorXd data(N);
  std::mt19937_64 gd(7);
  std::normal_distribution<double> nd(0.0, s);
  for (long i = 0; i < N; ++i) data(i) = 1.0 - 2.0 * t(i) + nd(gd);
  LmProblem pb = problem(t, data, 2, [&](const VectorXd& p, double x) { return p(0) + p(1) * x; });
  pb.weight = VectorXd::Constant(N, 1.0 / st);
  pb.model = [t, xi, c](int, const std::vector<VectorXd>& points) {
    LmEvaluation ev;
    for (const VectorXd& p : points) {
      VectorXd v(t.size());
      for (long i = 0; i < t.size(); ++i) v(i) = p(0) + p(1) * t(i) + c * xi(p, i);
      ev.y.push_back(v);
    }
    return ev;
  };
  pb.fd_step = [](const VectorXd& p) { return VectorXd::Constant(p.size(), 0.2); };  // steps well above the chaos, as the diagnosis's 10 %
  pb.tolerance = VectorXd::Constant(2, 1e-6);
  pb.iterations = 30;
  pb.broyden = true;
  const VectorXd start = (VectorXd(2) << 0.5, -1.0).finished();
  const LmResult full = molesim::diagnosis::lm_fit(pb, start);
  pb.cost_noise = [&pb, N, k](const VectorXd& y) {
    const VectorXd r = pb.weight.cwiseProduct(pb.data - y);
    return std::sqrt(4.0 * k * r.squaredNorm() + 2.0 * N * k * k);
  };
  const LmResult stop = molesim::diagnosis::lm_fit(pb, start);
  WARN("chaotic line: " << full.points << " points (" << full.stopped << ") without the noise stop, " << stop.points << " ("
                        << stop.stopped << ") with it; a, b = " << full.p.transpose() << " and " << stop.p.transpose()
                        << "; gain " << stop.predicted_gain << " below the floor " << stop.noise_floor);
  CHECK(stop.stopped == "noise");
  CHECK(stop.points < full.points);
  CHECK(stop.log.size() >= 2);  // it did step from the far start: the gain there is far above the floor
  Eigen::MatrixXd X(N, 2);
  X.col(0).setOnes();
  X.col(1) = t;
  const Eigen::MatrixXd cov = (st * st + c * c) * (X.transpose() * X).inverse();
  for (const LmResult* f : {&full, &stop}) {
    CHECK(std::abs(f->p(0) - 1.0) < 4.0 * std::sqrt(cov(0, 0)));
    CHECK(std::abs(f->p(1) + 2.0) < 4.0 * std::sqrt(cov(1, 1)));
  }
}

TEST_CASE("lm_fit with cost_noise: a step clamped uphill is replaced by a damper one before any run", "[diagnosis][lm]") {
  // y = a + b t on data 1 - 2 t from (0, 0) with the step capped at 1 per parameter: the capped first
  // step (b -> -1, a unrestricted) gains less than the damped steps nearer the gradient.  With a floor
  // between the two gains, the fit must not stop: it raises the damping, takes the step that passes,
  // and goes on; the capped step's gain (what the fit without the search would have judged) is below it.
  const VectorXd t = grid(9);
  auto y = [](const VectorXd& p, double x) { return p(0) + p(1) * x; };
  const VectorXd data = (1.0 - 2.0 * t.array()).matrix();
  LmProblem pb = problem(t, data, 2, y);
  pb.iterations = 2;
  const LmResult two = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  const double capped_gain = data.squaredNorm() - two.log[1].cost;
  pb.iterations = 50;
  pb.tolerance = VectorXd::Constant(2, 1e-10);
  pb.cost_noise = [capped_gain](const VectorXd&) { return 1.05 * capped_gain / std::sqrt(2.0); };
  const LmResult f = molesim::diagnosis::lm_fit(pb, VectorXd::Zero(2));
  INFO("capped step's gain " << capped_gain << ", the fit: " << f.log.size() << " batches, ended by " << f.stopped << " at "
                             << f.p.transpose());
  CHECK(f.log.size() >= 2);
  CHECK(f.log[1].cost < data.squaredNorm() - 1.05 * capped_gain);  // the damper step gained more than the floor
}

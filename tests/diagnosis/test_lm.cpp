// The bounded Levenberg-Marquardt fit of the diagnosis (diagnosis/lm.hpp) on problems with known
// answers: noiseless data of a nonlinear and of a polynomial model are fitted exactly, a minimum
// outside the box ends on the bound (the other parameter at its constrained optimum), the prior pulls
// a linear fit toward its centre by the analytic amount, and a point the model refuses rejects the
// step (at the start: the fit ends).
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <cmath>
#include <functional>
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

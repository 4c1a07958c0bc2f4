#include "diagnosis/lm.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace molesim::diagnosis {

using Eigen::MatrixXd;
using Eigen::VectorXd;

LmResult lm_fit(const LmProblem& pb, VectorXd p) {
  const long n = p.size();
  const long rows = pb.data.size();
  const long npl = pb.prior_centre.size();
  LmResult f;
  f.J = MatrixXd::Zero(rows, n);
  double lambda = 1e-3;
  const double ip = 1.0 / (pb.prior_sigma * pb.prior_sigma);
  auto prior = [&](const VectorXd& q) { return (q.head(npl) - pb.prior_centre).squaredNorm() * ip; };
  auto whiten_residual = [&](const VectorXd& y) {
    return pb.whiten ? VectorXd(pb.whiten(pb.data - y)) : VectorXd(pb.weight.asDiagonal() * (pb.data - y));
  };
  auto whiten_jacobian = [&]() { return pb.whiten ? pb.whiten(f.J) : MatrixXd(pb.weight.asDiagonal() * f.J); };
  auto clamp_p = [&](VectorXd q) {
    for (long j = 0; j < n; ++j) q(j) = std::clamp(q(j), pb.lo(j), pb.hi(j));
    return q;
  };
  // the damped Gauss-Newton step from the best point so far: (A + lambda diag A + prior) d = g, with
  // a tiny ridge on the parameters without a prior (an effect's strength the rows barely see stays
  // bounded); capped at max_step
  auto step_from_best = [&]() {
    const MatrixXd Jw = whiten_jacobian();
    MatrixXd A = Jw.transpose() * Jw;
    VectorXd g = Jw.transpose() * whiten_residual(f.y);
    A.diagonal() += lambda * A.diagonal();
    const double ridge = 1e-12 * (1.0 + A.trace());
    for (long j = 0; j < n; ++j) {
      if (j < npl) {
        A(j, j) += ip;
        g(j) -= ip * (f.p(j) - pb.prior_centre(j));
      } else {
        A(j, j) += ridge;
      }
    }
    VectorXd d = A.ldlt().solve(g);
    for (long j = 0; j < n; ++j) d(j) = std::clamp(d(j), -pb.max_step(j), pb.max_step(j));
    return d;
  };
  const int iters = std::max(1, pb.iterations);
  const bool have_j0 = pb.broyden && pb.J0.rows() == rows && pb.J0.cols() == n;
  // the norm of the secant update: D = diag(1 / h_j^2), h the finite-difference steps at the start
  VectorXd dscale = VectorXd::Ones(n);
  if (pb.broyden && n > 0) {
    const VectorXd h0 = pb.fd_step(p);
    for (long j = 0; j < n; ++j)
      if (h0(j) != 0.0) dscale(j) = 1.0 / (h0(j) * h0(j));
  }
  auto secant = [&](const VectorXd& s, const VectorXd& dy) {
    const VectorXd Ds = dscale.cwiseProduct(s);
    const double sDs = s.dot(Ds);
    if (sDs > 0.0) f.J += (dy - f.J * s) * Ds.transpose() / sDs;
  };
  // the finite-difference neighbours p + h_j e_j of p
  auto neighbours = [&](const VectorXd& q0, const VectorXd& hs, std::vector<VectorXd>& pts) {
    for (long j = 0; j < n; ++j) {
      VectorXd q = q0;
      q(j) += hs(j);
      pts.push_back(q);
    }
  };
  if (have_j0) f.J = pb.J0;
  bool need_fd = !have_j0;
  int fails = 0;  // trial points in a row that did not lower the cost
  for (int it = 0; it < iters; ++it) {
    const bool fd = !pb.broyden || need_fd;
    const VectorXd hs = fd ? pb.fd_step(p) : VectorXd();
    std::vector<VectorXd> pts = {p};
    if (fd) neighbours(p, hs, pts);
    f.points += static_cast<int>(pts.size());
    if (fd) ++f.fd_batches;
    const LmEvaluation ev = pb.model(it, pts);
    if (!ev.refused.empty()) {
      if (it == 0) {
        f.refused = ev.refused;
        f.stopped = "refused";
        return f;
      }
      LmStep rejected;
      rejected.iteration = it + 1;
      rejected.rejected = ev.refused;
      f.log.push_back(rejected);
      // back off: a stronger damping and half the step from the best point
      lambda *= 10.0;
      if (it + 1 == iters) {
        f.stopped = "iterations";
        break;
      }
      p = clamp_p(f.p + 0.5 * step_from_best());
      continue;
    }
    const VectorXd& y = ev.y[0];
    const double cost = whiten_residual(y).squaredNorm() + prior(p);
    f.log.push_back({it + 1, p, cost, ""});
    const bool better = cost < f.cost;
    if (fd) {
      // without broyden the derivatives are kept only at an accepted point (as the step is made from
      // the best); with it, fresh derivatives at a trial point near the best beat a secant that failed twice
      if (better || pb.broyden)
        for (long j = 0; j < n; ++j) f.J.col(j) = (ev.y[static_cast<std::size_t>(j) + 1] - y) / hs(j);
      need_fd = false;
    } else if (f.cost < 1e299) {
      secant(p - f.p, y - f.y);  // from the best point so far, whether this one is accepted or not
    } else if (!pb.known.empty()) {
      // the first batch on J0: the secant from the nearest point already run
      std::size_t best_k = 0;
      double best_d = 1e300;
      for (std::size_t k = 0; k < pb.known.size(); ++k) {
        const VectorXd s = p - pb.known[k].first;
        const double d = s.dot(dscale.cwiseProduct(s));
        if (d < best_d) {
          best_d = d;
          best_k = k;
        }
      }
      secant(p - pb.known[best_k].first, y - pb.known[best_k].second);
    }
    if (better) {
      f.cost = cost;
      f.p = p;
      f.y = y;
      lambda *= 0.3;
      fails = 0;
    } else {
      lambda *= 10.0;
      if (++fails >= 2 && pb.broyden) need_fd = true;
    }
    if (n == 0 || it + 1 == iters) {
      f.stopped = n == 0 ? "start" : "iterations";
      break;
    }
    const VectorXd d = step_from_best();
    bool small = true;
    for (long j = 0; j < n; ++j)
      if (std::abs(d(j)) >= pb.tolerance(j)) small = false;
    if (small) {
      f.stopped = "tolerance";
      break;
    }
    VectorXd next = clamp_p(f.p + d);
    if (pb.cost_noise && f.cost < 1e299) {
      // The gain the linear model promises for the step, against the noise of comparing two points.
      // A step clamped at a bound or at max_step can point uphill in the model (k and mu lie along a
      // valley, and clamping one of them leaves it); a stronger damping then gives a shorter step
      // nearer the gradient.  So the damping is raised (x10, up to 6 times, no runs needed) until a
      // step promises at least the floor; if none does, the fit ends here.
      const VectorXd r = whiten_residual(f.y);
      const MatrixXd Jw = whiten_jacobian();
      const double c_here = r.squaredNorm() + prior(f.p);
      auto gain_of = [&](const VectorXd& q) { return c_here - ((r - Jw * (q - f.p)).squaredNorm() + prior(q)); };
      f.noise_floor = std::sqrt(2.0) * pb.cost_noise(f.y);
      f.predicted_gain = gain_of(next);
      const double lambda0 = lambda;
      for (int k = 0; k < 6 && f.predicted_gain < f.noise_floor; ++k) {
        lambda *= 10.0;
        const VectorXd q = clamp_p(f.p + step_from_best());
        const double gq = gain_of(q);
        if (gq > f.predicted_gain) {
          f.predicted_gain = gq;
          next = q;
        }
      }
      if (f.predicted_gain < f.noise_floor) {
        lambda = lambda0;
        f.stopped = "noise";
        break;
      }
    }
    p = next;
  }
  if (pb.broyden && pb.final_fd && n > 0 && f.cost < 1e299) {
    // the intervals' Jacobian at the best point: its neighbours only (y there is known); a refused
    // neighbour (the model's own limit) keeps the secant
    const VectorXd hs = pb.fd_step(f.p);
    std::vector<VectorXd> pts;
    neighbours(f.p, hs, pts);
    f.points += static_cast<int>(pts.size());
    ++f.fd_batches;
    const LmEvaluation ev = pb.model(iters, pts);
    if (ev.refused.empty())
      for (long j = 0; j < n; ++j) f.J.col(j) = (ev.y[static_cast<std::size_t>(j)] - f.y) / hs(j);
  }
  return f;
}

}  // namespace molesim::diagnosis

#include "granular/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>

#include "granular/effect_hertz.hpp"
#include "granular/effect_tether_drag.hpp"

namespace molesim::granular {

namespace odeint = boost::numeric::odeint;

// The paper's fixed-step fourth-order Runge-Kutta (Sec. 3.2, 30 us), Boost.Odeint's stepper over
// the flat state vector.
struct Simulation::Rk4 {
  odeint::runge_kutta4<std::vector<double>> stepper;
};

Simulation::Simulation(BedModel model, std::vector<Body> bodies, BedState& state, Integrator integ,
                       double dt, int threads)
    : model_(std::move(model)), bodies_(std::move(bodies)), s_(state), integ_(integ), dt_(dt),
      rk4_(std::make_unique<Rk4>()) {
  if (model_.effects.rolling.enabled) model_.effects.rotation.enabled = true;  // rolling needs spins
  {  // a cohesive crust's free surface is fixed once, from the bed this model is built on
    CohesionEffect& c = model_.effects.cohesion;
    if (c.enabled && c.depth > 0.0 && std::isnan(c.surface_y)) c.surface_y = s_.surface_y;
  }
  if (s_.n_bodies != bodies_.size()) throw std::invalid_argument("state and model disagree on the number of bodies");
  for (auto& b : bodies_) {
    if (b.vertices.empty() && b.circle_radius <= 0.0) throw std::invalid_argument("body '" + b.name + "' has no shape");
    if (!b.vertices.empty() && b.edge_mu.size() != b.vertices.size()) b.edge_mu.assign(b.vertices.size(), model_.grain.mu);
  }
  check_time_step(integ_, dt_, time_step_limits(model_, species_of(s_), bodies_));
  for (const auto& b : bodies_) {  // tether drag: its near-rest slope is a damping rate F / (m v_reg)
    if (!(b.drag_force > 0.0) || b.motion == BodyMotion::Prescribed) continue;
    const double z = tether_drag_rate(dt_, b.drag_force, b.mass, b.drag_vreg);
    if (!(b.drag_vreg > 0.0) || z >= 2.0)
      throw std::invalid_argument("tether drag on body '" + b.name + "': dt F / (m v_reg) = " + std::to_string(z) +
                                  " is not below 2 (unstable near rest); allowed: v_reg > " +
                                  std::to_string(tether_drag_min_vreg(dt_, b.drag_force, b.mass)) + " m/s");
  }
  if (model_.grain.spring() && integ_ != Integrator::Verlet)
    throw std::invalid_argument("the spring tangential law needs the Verlet integrator (its springs advance once per step)");
  if (model_.grain.spring() && !(model_.grain.kt_factor > 0.0))
    throw std::invalid_argument("the spring tangential law needs kt_factor > 0");
  springs_pending_ = model_.grain.spring();
  work_.threads = std::max(1, threads);
  r_min_ = s_.r.empty() ? 0.0 : *std::min_element(s_.r.begin(), s_.r.end());
  r_max_ = s_.r.empty() ? 0.0 : *std::max_element(s_.r.begin(), s_.r.end());
  last_mean_force_.assign(bodies_.size(), Vec2{});
}

Simulation::~Simulation() {
  // hand the springs on with the state (a settle under effects -> the run; a caller's next Simulation on
  // the same state); a failure here can only be an allocation failure, and losing the springs then is
  // better than terminating
  try {
    store_springs();
  } catch (...) {
  }
}

void Simulation::store_springs() {
  if (!model_.grain.spring() || springs_pending_) return;  // pending: the state still holds them
  granular::store_springs(nl_, work_, s_);
}

std::vector<Species> species_of(const BedState& s) {
  // distinct (radius, mass) pairs in first-seen order; a set keeps this O(n log k) also for an
  // imported, fully polydisperse bed (a linear search made it O(n k))
  std::vector<Species> out;
  std::set<std::pair<double, double>> seen;
  for (std::size_t i = 0; i < s.n; ++i)
    if (seen.emplace(s.r[i], s.m[i]).second) out.push_back({s.r[i], s.m[i]});
  if (out.empty()) out.push_back({1e-3, 1e-3});
  return out;
}

void Simulation::rebuild() {
  // wrap x into [0, width) (only here, so pair image shifts stay valid between rebuilds)
  // A disc moves far less than a box width between rebuilds, so one conditional add/subtract wraps it;
  // x - width is exact for x in [width, 2 width) (Sterbenz), so this equals the fmod it replaces.
  double* x = s_.x();
  const double W = model_.width;
  const int T = work_.threads;
#pragma omp parallel for num_threads(T) schedule(static)
  for (std::size_t i = 0; i < s_.n; ++i) {
    double xi = x[i];
    if (xi >= W || xi < -W) xi = std::fmod(xi, W);
    if (xi < 0.0) xi += W;
    x[i] = xi;
  }
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    double* bq = s_.body(b);
    bq[BX] = std::fmod(bq[BX], model_.width);
    if (bq[BX] < 0.0) bq[BX] += model_.width;
  }
  const double rmax = r_max_;
  // effects acting beyond contact (cohesion) widen the list; reach = 0 otherwise
  const double reach = model_.effects.reach(rmax);
  const double cell = 2.0 * rmax + model_.skin + reach;
  const bool sp = model_.grain.spring();
  if (sp && !springs_pending_) {  // the springs of the old list, in the old disc order
    carry_.start = nl_.start;
    carry_.partner = nl_.j;
    carry_.xi.swap(work_.pair_xi);
    carry_ids_ = s_.id;
    // discs added or removed since the last build: the old list's indices no longer name the same discs
    if (carry_.start.size() != carry_ids_.size() + 1) carry_.xi.clear();
  }
  build_grid(nl_.grid, s_, model_.width, cell, work_.threads);
  sort_by_cell(nl_.grid, s_, work_.threads, &nl_.permute_scratch);  // every build: discs move little, so this is nearly a no-op copy
  build_pairs(nl_, s_, model_.width, model_.skin + reach, model_.bottom.y, work_.threads);
  if (sp) {
    if (springs_pending_) {  // the first build: the springs the state brought
      load_springs(s_, nl_, work_, work_.threads);
      springs_pending_ = false;
    } else {  // carried by id from the old list: old index of the disc now at i
      const std::size_t ids = std::max(id_count(s_), carry_ids_.size());
      carry_old_of_.assign(ids + 1, UINT32_MAX);  // kept between rebuilds: no allocation once sized
      for (std::size_t o = 0; o < carry_ids_.size(); ++o) carry_old_of_[carry_ids_[o]] = static_cast<std::uint32_t>(o);
      carry_of_.resize(s_.n);
      for (std::size_t i = 0; i < s_.n; ++i) carry_of_[i] = carry_old_of_[s_.id[i]];
      carry_pair_springs(carry_, carry_of_, nl_, work_.pair_xi, work_.threads);
    }
    size_springs(s_, nl_, bodies_.size(), work_);
  }
  refresh_surface_load();
  for (std::size_t b = 0; b < bodies_.size(); ++b) build_body_candidates(model_, bodies_[b], b, s_, nl_, work_, r_max_);
  need_rebuild_ = false;
  primed_ = false;
}

void Simulation::maybe_rebuild(double margin, double max_disp) {
  const auto t0 = std::chrono::steady_clock::now();
  struct Tally {  // adds the time of this call to the neighbour stage, whichever way it returns
    std::chrono::steady_clock::time_point t0;
    double& acc;
    ~Tally() { acc += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
  } tally{t0, work_.times.neighbour};
  if (need_rebuild_ || nl_.x_ref.size() != s_.n) {
    rebuild();
    return;
  }
  if ((max_disp >= 0.0 ? max_disp : max_displacement(nl_, s_)) + margin > 0.5 * model_.skin) {
    rebuild();
    return;
  }
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const double* bq = s_.body(b);
    const double dx = wrap_dx(bq[BX] - work_.body_ref[b].x, model_.width), dy = bq[BY] - work_.body_ref[b].y;
    const double moved = std::sqrt(dx * dx + dy * dy) + std::abs(bq[BTH] - work_.body_ref_th[b]) * bodies_[b].bounding_radius();
    const double vb = std::hypot(bq[BVX], bq[BVY]) + std::abs(bq[BW]) * bodies_[b].bounding_radius();
    if (moved + vb * dt_ > 0.5 * model_.body_skin - 0.5 * model_.skin) {
      build_body_candidates(model_, bodies_[b], b, s_, nl_, work_, r_max_);
      primed_ = false;
    }
  }
}

// Derivative assembly: dx = v, dv = F/m - g e_y, dth = w, dw = T/I (rotation effect), bodies by motion.
void Simulation::evaluate(const double* q, double* dq) {
  compute_forces(model_, bodies_, s_, q, nl_, work_);
  const std::size_t n = s_.n;
  const double g = model_.gravity;
  const bool rot = model_.effects.rotation.enabled;
  const double* im = s_.inv_m.data();
  const double* iI = s_.inv_I.data();
  const double* fx = work_.fx.data();
  const double* fy = work_.fy.data();
  const double* tq = work_.tq.data();
  const int T = work_.threads;
#pragma omp parallel for num_threads(T) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    dq[i] = q[2 * n + i];
    dq[n + i] = q[3 * n + i];
    dq[2 * n + i] = fx[i] * im[i];
    dq[3 * n + i] = fy[i] * im[i] - g;
    dq[4 * n + i] = rot ? q[5 * n + i] : 0.0;
    dq[5 * n + i] = rot ? tq[i] * iI[i] : 0.0;
  }
  for (const auto& [i, f] : surface_load_) dq[3 * n + i] -= f * im[i];  // overburden (empty when off)
  body_derivatives(q, dq);
}

void Simulation::body_derivatives(const double* q, double* dq) const {
  const std::size_t n = s_.n;
  const double g = model_.gravity;
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const Body& body = bodies_[b];
    const double* bq = q + 6 * n + kBodyBlock * b;
    double* bd = dq + 6 * n + kBodyBlock * b;
    const BodyLoad& L = work_.body[b];
    Vec2 ext = s_.body_force_ext[b];
    if (body.drag_force > 0.0 && body.motion != BodyMotion::Prescribed) {  // tether drag effect
      const Vec2 d = tether_drag(body.drag_force, body.drag_vreg, body.motion == BodyMotion::Vertical ? 0.0 : bq[BVX], bq[BVY]);
      ext.x += d.x;
      ext.y += d.y;
    }
    const double gb = body.gravity ? g : 0.0;
    std::fill(bd, bd + kBodyBlock, 0.0);
    bd[BX] = bq[BVX];
    bd[BY] = bq[BVY];
    bd[BTH] = bq[BW];
    switch (body.motion) {
      case BodyMotion::Vertical:
        bd[BX] = 0.0;
        bd[BTH] = 0.0;
        bd[BVY] = (L.fy + ext.y) / body.mass - gb;
        break;
      case BodyMotion::Free:
        bd[BVX] = (L.fx + ext.x) / body.mass;
        bd[BVY] = (L.fy + ext.y) / body.mass - gb;
        bd[BW] = L.tq / body.inertia;
        break;
      case BodyMotion::Prescribed:  // constant velocity within the step; set from outside between steps
        break;
    }
    bd[BIX] = L.fx;
    bd[BIY] = L.fy;
    bd[BWORK] = L.fx * bq[BVX] + L.fy * bq[BVY] + L.tq * bq[BW];
  }
}

void Simulation::step_rk4() {
  // margin: a disc can move about |v| dt inside the step's stages
  double vmax2 = 0.0;
  const double* vx = s_.vx();
  const double* vy = s_.vy();
  for (std::size_t i = 0; i < s_.n; ++i) vmax2 = std::max(vmax2, vx[i] * vx[i] + vy[i] * vy[i]);
  maybe_rebuild(std::sqrt(vmax2) * dt_);
  auto sys = [this](const std::vector<double>& q, std::vector<double>& dq, double) { evaluate(q.data(), dq.data()); };
  rk4_->stepper.do_step(sys, s_.q, s_.t, dt_);
  s_.t += dt_;  // odeint's do_step(sys, x, t, dt) takes t by value: it does not advance the clock
}

// Velocity Verlet (kick-drift-kick).  The damping and friction forces use the half-step velocity
// v_{n+1/2}, the usual DEM choice (and LAMMPS's), which makes the scheme first-order in the dissipative
// terms but keeps one force evaluation per step.  Hand-written rather than odeint's velocity_verlet,
// whose force callback has no velocity argument at the new position.
void Simulation::step_verlet() {
  const std::size_t n = s_.n;
  const std::size_t nq = s_.q.size();
  double* q = s_.q.data();
  if (!primed_ || acc_.size() != nq) {
    maybe_rebuild(0.0);
    acc_.assign(nq, 0.0);
    evaluate(q, acc_.data());
    primed_ = true;
  }
  const double h = dt_, hh = 0.5 * dt_;
  const int T = work_.threads;
  const bool rot = model_.effects.rotation.enabled;
  // kick + drift (discs), and on the way the largest displacement since the list was built (so the
  // list check needs no pass of its own)
  double* a = acc_.data();
  const bool have_ref = nl_.x_ref.size() == n && !need_rebuild_;
  const double* xr = have_ref ? nl_.x_ref.data() : q;
  const double* yr = have_ref ? nl_.y_ref.data() : q + n;
  double m2 = 0.0;
  // `omp for simd`: the blocks of q, a and the reference positions never overlap, and the loop
  // bodies are branch-free, so each thread's range runs in vector lanes (element-wise the same
  // arithmetic, so the same numbers; the max reduction is exact in any order)
  {
    double* qx = q;
    double* qy = q + n;
    double* qvx = q + 2 * n;
    double* qvy = q + 3 * n;
    const double* ax = a + 2 * n;
    const double* ay = a + 3 * n;
#pragma omp parallel num_threads(T)
    {
#pragma omp for simd schedule(static) reduction(max : m2) nowait
      for (std::size_t i = 0; i < n; ++i) {
        const double vx = qvx[i] + hh * ax[i];
        const double vy = qvy[i] + hh * ay[i];
        qvx[i] = vx;
        qvy[i] = vy;
        const double x = qx[i] + h * vx, y = qy[i] + h * vy;
        qx[i] = x;
        qy[i] = y;
        const double dx = x - xr[i], dy = y - yr[i];
        m2 = std::max(m2, dx * dx + dy * dy);
      }
      if (rot) {
        double* th = q + 4 * n;
        double* om = q + 5 * n;
        const double* aw = a + 5 * n;
#pragma omp for simd schedule(static) nowait
        for (std::size_t i = 0; i < n; ++i) {
          om[i] += hh * aw[i];
          th[i] += h * om[i];
        }
      }
    }
  }
  acc_old_.assign(a + 6 * n, a + nq);
  for (std::size_t k = 6 * n; k < nq; k += kBodyBlock) {
    q[k + BVX] += hh * a[k + BVX];
    q[k + BVY] += hh * a[k + BVY];
    q[k + BW] += hh * a[k + BW];
    q[k + BX] += h * q[k + BVX];
    q[k + BY] += h * q[k + BVY];
    q[k + BTH] += h * q[k + BW];
  }
  maybe_rebuild(0.0, have_ref ? std::sqrt(m2) : -1.0);
  q = s_.q.data();  // rebuild may have re-ordered discs (same storage, but be explicit)
  // forces at the new positions (the Spring law's springs advance by this step's slip), then the
  // second half kick fused with the acceleration assembly
  compute_forces(model_, bodies_, s_, q, nl_, work_, dt_);
  {
    const double g = model_.gravity;
    const double* im = s_.inv_m.data();
    const double* iI = s_.inv_I.data();
    const double* fx = work_.fx.data();
    const double* fy = work_.fy.data();
    const double* tq = work_.tq.data();
    // the health check's speed test (velocities_sane) comes for free here: any |v| above the limit, or
    // a NaN, sets `fast` (the overburden correction below is far too small to matter for it)
    const double vlim = health_.max_step_travel * r_min_ / dt_, vlim2 = vlim * vlim;
    int fast = 0;
    double* qvx = q + 2 * n;
    double* qvy = q + 3 * n;
    double* ax = a + 2 * n;
    double* ay = a + 3 * n;
    // the velocity damping of set_velocity_damping (the hammer's rest phase) folded into this pass:
    // v <- v exp(-gamma dt) after the kick, as step() does after an RK4 step; fac = 1 when it is off
    // (x * 1 = x exactly, so an undamped step is unchanged)
    // (not with the overburden effect, whose correction below comes between the kick and the damping)
    damped_in_kick_ = damping_ > 0.0 && surface_load_.empty();
    const double fac = damped_in_kick_ ? std::exp(-damping_ * dt_) : 1.0;
#pragma omp parallel num_threads(T)
    {
#pragma omp for simd schedule(static) reduction(| : fast) nowait
      for (std::size_t i = 0; i < n; ++i) {
        const double axi = fx[i] * im[i], ayi = fy[i] * im[i] - g;
        ax[i] = axi;
        ay[i] = ayi;
        const double vx = qvx[i] + hh * axi, vy = qvy[i] + hh * ayi;
        qvx[i] = vx * fac;
        qvy[i] = vy * fac;
        fast |= !(vx * vx + vy * vy <= vlim2) ? 1 : 0;
      }
      if (rot) {
        double* om = q + 5 * n;
        double* aw = a + 5 * n;
#pragma omp for simd schedule(static) nowait
        for (std::size_t i = 0; i < n; ++i) {
          const double awi = tq[i] * iI[i];
          aw[i] = awi;
          om[i] = (om[i] + hh * awi) * fac;
        }
      }
    }
    speeds_checked_ = true;
    speeds_sane_ = fast == 0;
    for (const auto& [i, f] : surface_load_) {  // overburden effect (empty when off), as in evaluate()
      a[3 * n + i] -= f * im[i];
      q[3 * n + i] -= hh * f * im[i];
    }
  }
  body_derivatives(q, a);
  for (std::size_t k = 6 * n, b = 0; k < nq; k += kBodyBlock, ++b) {
    q[k + BVX] += hh * a[k + BVX];
    q[k + BVY] += hh * a[k + BVY];
    q[k + BW] += hh * a[k + BW];
    // trapezoidal impulse/work accumulators
    const double* ao = acc_old_.data() + (k - 6 * n);
    q[k + BIX] += hh * (ao[BIX] + a[k + BIX]);
    q[k + BIY] += hh * (ao[BIY] + a[k + BIY]);
    q[k + BWORK] += hh * (ao[BWORK] + a[k + BWORK]);
  }
  primed_ = true;  // acc_ holds the derivative of the current state (disc velocity slots unused)
  s_.t += dt_;
}

void Simulation::step() {
  const auto t0 = std::chrono::steady_clock::now();
  imp0_.resize(2 * bodies_.size());
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    imp0_[2 * b] = s_.body(b)[BIX];
    imp0_[2 * b + 1] = s_.body(b)[BIY];
  }
  speeds_checked_ = false;  // set by step_verlet's last pass
  if (integ_ == Integrator::RK4) {
    step_rk4();
    primed_ = false;
  } else {
    step_verlet();
  }
  if (damping_ > 0.0 && !(integ_ == Integrator::Verlet && damped_in_kick_)) {  // else folded into Verlet's last kick
    const double fac = std::exp(-damping_ * dt_);
    const std::size_t n = s_.n;
    double* q = s_.q.data();
    for (std::size_t i = 2 * n; i < 4 * n; ++i) q[i] *= fac;
    if (model_.effects.rotation.enabled)
      for (std::size_t i = 5 * n; i < 6 * n; ++i) q[i] *= fac;
  }
  if (quench_ && integ_ == Integrator::Verlet) quench_if_climbing();
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    last_mean_force_[b] = {(s_.body(b)[BIX] - imp0_[2 * b]) / dt_, (s_.body(b)[BIY] - imp0_[2 * b + 1]) / dt_};
  ++steps_;
  // the first step too: absurd input is reported at once
  if (health_every_ > 0) {
    if (steps_ % health_every_ == 0 || steps_ == 1)
      check_health(steps_ % (5L * health_every_) == 0 || steps_ == 1);
    else if (!(speeds_checked_ ? speeds_sane_ : velocities_sane(s_, health_.max_step_travel * r_min_ / dt_)))
      check_health(false);
  }
  work_.times.total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Simulation::quench_if_climbing() {
  // acc_ holds the derivative at the step's end (step_verlet's second half kick), velocities are v_{n+1}
  const std::size_t n = s_.n;
  double* q = s_.q.data();
  const double* a = acc_.data();
  const double* m = s_.m.data();
  const bool rot = model_.effects.rotation.enabled;
  double p = 0.0;
  for (std::size_t i = 0; i < n; ++i) p += m[i] * (a[2 * n + i] * q[2 * n + i] + a[3 * n + i] * q[3 * n + i]);
  if (rot) {
    const double* iI = s_.inv_I.data();
    for (std::size_t i = 0; i < n; ++i)
      if (iI[i] > 0.0) p += a[5 * n + i] * q[5 * n + i] / iI[i];
  }
  if (!(p < 0.0)) return;
  std::fill(q + 2 * n, q + 4 * n, 0.0);
  if (rot) std::fill(q + 5 * n, q + 6 * n, 0.0);
  ++quenches_;
}

void Simulation::check_health(bool pairs) const {
  const auto bad = find_blow_up(model_, bodies_, s_, nl_, work_, dt_, health_, pairs);
  if (!bad) return;
  // the limits of the state as it is now (masses or bodies may differ from those checked at construction)
  throw BlowUp(s_.t, *bad, likely_cause(integ_, dt_, time_step_limits(model_, species_of(s_), bodies_)));
}

void Simulation::advance(double duration) {
  const long k = std::lround(duration / dt_);
  for (long i = 0; i < k; ++i) step();
}

void Simulation::freeze_wall_preload() {
  const double* y = s_.y();
  const double kw = model_.grain.k * model_.bottom.k_factor;
  const HertzEffect& hz = model_.effects.hertz;
  for (std::size_t i = 0; i < s_.n; ++i) {
    const double delta = s_.r[i] - (y[i] - model_.bottom.y);
    // the spring of the standard wall the bed was relaxed on (Hooke, or Hertz with that effect)
    s_.wall_preload[i] = delta <= 0.0 ? 0.0 : hz.enabled ? hertz_spring(kw, delta, hz.ref_overlap * s_.r[i], hz.exponent) : kw * delta;
  }
}

// Overburden effect (granular/effect_overburden.hpp): the surface discs and their loads, found again
// at every neighbour-list rebuild (after any re-ordering).
void Simulation::refresh_surface_load() {
  overburden_surface_load(model_.effects.overburden, model_.width, r_max_, s_.n, s_.x(), s_.y(), s_.r.data(), surface_load_);
}

double Simulation::kinetic_energy() const {
  const std::size_t n = s_.n;
  const double* vx = s_.vx();
  const double* vy = s_.vy();
  const double* w = s_.w();
  double e = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    e += 0.5 * s_.m[i] * (vx[i] * vx[i] + vy[i] * vy[i]);
    if (model_.effects.rotation.enabled) e += 0.5 * w[i] * w[i] / s_.inv_I[i];
  }
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const double* bq = s_.body(b);
    if (bodies_[b].motion == BodyMotion::Prescribed) continue;
    e += 0.5 * bodies_[b].mass * (bq[BVX] * bq[BVX] + bq[BVY] * bq[BVY]);
    if (bodies_[b].motion == BodyMotion::Free) e += 0.5 * bodies_[b].inertia * bq[BW] * bq[BW];
  }
  return e;
}

double Simulation::potential_energy() const {
  double e = 0.0;
  const double* y = s_.y();
  for (std::size_t i = 0; i < s_.n; ++i) e += s_.m[i] * model_.gravity * y[i];
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    if (bodies_[b].motion != BodyMotion::Prescribed && bodies_[b].gravity) e += bodies_[b].mass * model_.gravity * s_.body(b)[BY];
  return e;
}

double Simulation::elastic_energy() {
  maybe_rebuild(0.0);
  return granular::elastic_energy(model_, bodies_, s_, s_.q.data(), nl_, work_);
}

void Simulation::state_changed() {
  ForceWork w;
  w.threads = work_.threads;
  w.body_xi = std::move(work_.body_xi);
  w.id_count = work_.id_count;
  w.evaluations = work_.evaluations;
  w.times = work_.times;
  work_ = std::move(w);
  const std::size_t builds = nl_.builds;
  nl_ = NeighborList{};
  nl_.builds = builds;
  acc_.clear();
  surface_load_.clear();
  need_rebuild_ = true;
  primed_ = false;
  springs_pending_ = model_.grain.spring();
  speeds_checked_ = false;
  r_min_ = s_.r.empty() ? 0.0 : *std::min_element(s_.r.begin(), s_.r.end());
  r_max_ = s_.r.empty() ? 0.0 : *std::max_element(s_.r.begin(), s_.r.end());
  // build now, while the state is the caller's: the pair and wall springs leave the state's record for
  // the running list, so memory() (a checkpoint written before the next step) holds them
  rebuild();
}

void Simulation::frame_moved_up(double dy) {
  CohesionEffect& c = model_.effects.cohesion;
  if (!std::isnan(c.surface_y)) c.surface_y += dy;
}

std::vector<double> Simulation::body_springs(std::size_t* id_count) const {
  *id_count = work_.id_count;
  return work_.body_xi;
}

void Simulation::set_body_springs(std::vector<double> xi, std::size_t id_count) {
  if (xi.empty()) return;  // the viscous law keeps none
  if (xi.size() != bodies_.size() * id_count) throw std::invalid_argument("set_body_springs: " + std::to_string(xi.size()) + " springs for " + std::to_string(bodies_.size()) + " bodies of " + std::to_string(id_count) + " ids");
  work_.body_xi = std::move(xi);
  work_.id_count = id_count;  // size_springs re-lays them out for a larger id count at the next build
}

Simulation::Memory Simulation::memory() const {
  Memory m{nl_, work_, acc_, last_mean_force_, surface_load_, need_rebuild_, primed_, steps_};
  m.work.buf.clear();
  m.work.plan = {};
  return m;
}

void Simulation::restore(Memory m) {
  const int threads = work_.threads;
  nl_ = std::move(m.nl);
  work_ = std::move(m.work);
  work_.threads = threads;
  work_.buf.clear();  // per-chunk scratch: compute_forces lays it out again
  work_.plan = {};
  acc_ = std::move(m.acc);
  last_mean_force_ = std::move(m.last_mean_force);
  surface_load_ = std::move(m.surface_load);
  need_rebuild_ = m.need_rebuild;
  primed_ = m.primed;
  springs_pending_ = false;  // the memory holds the running springs (ForceWork::pair_xi, wall_xi, body_xi)
  steps_ = m.steps;
}

}  // namespace molesim::granular

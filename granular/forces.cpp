#include "granular/forces.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "granular/body_contact.hpp"
#include "granular/contact_history.hpp"
#include "granular/contact_law.hpp"
#include "granular/effect_cohesion.hpp"
#include "granular/effect_hertz.hpp"
#include "granular/effect_rolling_resistance.hpp"

namespace molesim::granular {

namespace {

// Stage 1: grain-grain contacts.  Eq. 2 relative velocity at the contact point (with omega x r when
// the rotation effect is on), Eq. 3 normal force, Eq. 4 tangential force; torques T = r x F_t (Eq. 8).
// Rot is a template parameter so that the common case (rotation off, as in the paper) carries no
// per-pair test and no torque traffic.
//
// Chunks (Par): the discs are split into C contiguous ranges ("chunks") with about the same number of
// list entries each, C = chunk_count(n) from the bed size alone (never from the thread count).  A chunk
// computes the entries of its discs; the force on a disc of its own range goes straight into
// w.fx/fy/tq (only this chunk writes there), the reaction on a partner j of another chunk's range goes
// into the chunk's buffer, which covers the window of indices its entries can reach (a couple of cell
// rows beyond its range: the discs are stored cell by cell), and the chunk records the window [lo, hi)
// it actually wrote.  Stage 2: each chunk adds into its own range the buffers of the other chunks, in
// chunk order, over their windows only, and zeroes what it read: the buffers are all zero between calls.
// So every force is the same sum in the same order whichever thread ran which chunk and however many
// threads there are: a run's result does not depend on the thread count.  The chunks go to the threads
// in contiguous blocks (schedule(static)), so that each thread's discs stay in its core's cache; a
// dynamic schedule would balance unequal cores but moved the discs between caches and made the Verlet
// passes 3x slower (docs/performance.md "Issue 18").  A bed too small for two chunks (C = 1) writes
// everything directly.
template <bool Rot, bool Fx, bool Par, bool Sp>
void pair_contacts(const BedModel& model, const BedState& s, const double* q, const NeighborList& nl,
                   ForceWork& w, double dts) {
  const std::size_t n = s.n;
  const double* x = q;
  const double* y = q + n;
  const double* vx = q + 2 * n;
  const double* vy = q + 3 * n;
  const double* om = q + 5 * n;
  const double* r = s.r.data();
  const double* im = s.inv_m.data();
  const double width = model.width;
  // effect hooks (granular/effect_*.hpp); loop-invariant switches, the plain law when all are off
  const Effects& fxs = model.effects;
  const bool hz = fxs.hertz.enabled, coh = fxs.cohesion.enabled, roll = Rot && fxs.rolling.enabled;
  const double fcoh = coh ? fxs.cohesion.force : 0.0;
  // crust (effect_cohesion.hpp): a pair is bonded only if both centres lie above y_coh; -inf = whole bed
  const double y_coh = coh ? fxs.cohesion.floor() : 0.0;
  const std::uint32_t* start = nl.start.data();
  const std::uint32_t* nj = nl.j.data();
  const std::uint32_t* ni = nl.i.data();
  const std::int8_t* nsh = nl.shift.data();
  const int T = w.threads;
  double* buf = w.buf.data();
  [[maybe_unused]] double* __restrict const pxi = Sp ? w.pair_xi.data() : nullptr;  // restrict: it aliases no other array here, so the pass still vectorises
  std::uint32_t* win = w.window.data();  // per chunk: lo, hi of the partners written to its buffer
  const ChunkPlan& plan = w.plan;
  const int nchunks = Par ? static_cast<int>(plan.b.size()) - 1 : 1;

#pragma omp parallel num_threads(Par ? T : 1)
  {
    // the law's parameters as thread-local values, so that they live in registers in the loop
    const ContactLaw c = model.grain;
    [[maybe_unused]] const double kt = c.kt_factor * c.k, inv_kt = Sp ? 1.0 / kt : 0.0;
    const double tcap = c.tensile_cap();
    // Projected spring frame: the line of centres turns at w = (v_j - v_i).t / d = -vt_centres / d
    [[maybe_unused]] const bool proj = c.frame == SpringFrame::Projected;
    // One flat sequence over the pair entries of a chunk's discs, with the first partner read from
    // nl.i: no inner loop whose varying trip count (0..6 partners) the branch predictor keeps
    // missing.  Plain law (Fx = false): no
    // branch on "touching" either: about three entries in four touch, at random, so the force of a
    // non-touching entry is computed and multiplied by touch = 0 (then fn = 0 and ft = 0: the entry
    // adds exactly zero).  d > 0 always: two disc centres never coincide.  With effect hooks
    // (Fx = true: Hertz, cohesion, rolling resistance) the loop branches as the effects need.
    // The chunks are cut by pair entries, not by discs: the cost is per entry, and the entry count per
    // disc varies with depth (loose surface, dense bottom).
    double* const ofx = w.fx.data();  // own range: direct
    double* const ofy = w.fy.data();
    double* const otq = w.tq.data();
    // (a plain loop, not a lambda: captured by reference, the arrays were re-read through the closure
    // and the block passes no longer vectorised: 31 -> 18 M particle-steps/s)
#pragma omp for schedule(static)
    for (int ch = 0; ch < nchunks; ++ch) {
    const std::size_t b0 = Par ? plan.b[static_cast<std::size_t>(ch)] : 0, b1 = Par ? plan.b[static_cast<std::size_t>(ch) + 1] : n;
    const std::uint32_t k0 = start[b0], k1 = start[b1];
    // other chunks' discs: the buffer, indexed j - wlo over the chunk's window
    const std::size_t wlo = Par ? plan.wlo[static_cast<std::size_t>(ch)] : 0;
    const std::size_t wlen = Par ? plan.whi[static_cast<std::size_t>(ch)] - wlo : 0;
    double* const bfx = Par ? buf + plan.off[static_cast<std::size_t>(ch)] : ofx;
    double* const bfy = Par ? bfx + wlen : ofy;
    double* const btq = Par ? bfy + wlen : otq;
    std::fill(ofx + b0, ofx + b1, 0.0);
    std::fill(ofy + b0, ofy + b1, 0.0);
    if (Rot) std::fill(otq + b0, otq + b1, 0.0);
    std::uint32_t lo = static_cast<std::uint32_t>(n), hi = 0;
    const std::size_t own_len = b1 - b0;
    // Blocks of 64 entries in passes.  Pass 1: the geometry (separation, distance, 1/distance) of
    // every entry of the block; its iterations are independent, so the sqrt and the division of many
    // entries are in flight at once (and run two lanes wide).  Plain law: pass 2 the forces (branch-
    // free, vectorised too), pass 3 the accumulation.  With effect hooks: one pass of forces and
    // accumulation, branching as the effects need.  In a single pass per entry the sqrt -> division
    // -> normal -> force -> accumulate chain was long enough that the core overlapped only ~2 entries
    // (the loop body is ~90 instructions): 27.5 -> 36 M particle-steps/s on one thread.
    constexpr std::uint32_t kBlock = 64;
    alignas(64) double gdx[kBlock], gdy[kBlock], gd[kBlock], ginv[kBlock];
    // Spring law, projected frame: the factor by which each entry's spring shrinks as the line of
    // centres turns, from a pass of its own; 1 in the (default) rotating frame.  A select between
    // projection_factor() and 1 inside pass 2 would be if-converted into a sqrt and a division on every
    // entry, or, without -fno-trapping-math, keep pass 2 from vectorising at all.
    [[maybe_unused]] alignas(64) double gturn[kBlock], gmr[kBlock], gtouch[kBlock];
    if constexpr (Sp && !Fx) std::fill(gturn, gturn + kBlock, 1.0);
    for (std::uint32_t kb = k0; kb < k1; kb += kBlock) {
      const std::uint32_t ke = std::min(kb + kBlock, k1);
      for (std::uint32_t k = kb; k < ke; ++k) {
        const std::uint32_t i = ni[k], j = nj[k];
        const double dx = x[j] + nsh[k] * width - x[i];
        const double dy = y[j] - y[i];
        const double d = std::sqrt(dx * dx + dy * dy);
        gdx[k - kb] = dx;
        gdy[k - kb] = dy;
        gd[k - kb] = d;
        ginv[k - kb] = 1.0 / d;
      }
      if constexpr (!Fx) {
        if constexpr (Sp) {
          if (proj) {
            for (std::uint32_t k = kb; k < ke; ++k) {
              const std::uint32_t i = ni[k], j = nj[k], m = k - kb;
              gturn[m] = projection_factor(gdx[m], gdy[m], gd[m], -(vx[i] - vx[j]) * dts, -(vy[i] - vy[j]) * dts);
            }
          }
        }
        // Pass 2 (plain law): the force of every entry of the block, branch-free, so it vectorises too.
        for (std::uint32_t k = kb; k < ke; ++k) {
          const std::uint32_t i = ni[k], j = nj[k], m = k - kb;
          const double ri = r[i], rj = r[j];
          const double dx = gdx[m], dy = gdy[m];
          const double rs = ri + rj;
          const double touch = dx * dx + dy * dy < rs * rs ? 1.0 : 0.0;
          const double inv_d = ginv[m];
          const double nx = dx * inv_d, ny = dy * inv_d;  // i -> j
          const double delta = rs - gd[m];
          const double dvx = vx[i] - vx[j], dvy = vy[i] - vy[j];
          const double vn = dvx * nx + dvy * ny;  // > 0 loading
          double vt = -dvx * ny + dvy * nx;       // slip of i relative to j along t = (-ny, nx)
          if (Rot) vt += om[i] * ri + om[j] * rj;
          const double mr = 1.0 / (im[i] + im[j]);
          const double fn = touch * normal_force(c, c.k, mr, delta, vn);
          if constexpr (Sp) {
            // the spring's part goes to pass 2b: keep what it needs in the block's arrays
            gdx[m] = nx;
            gdy[m] = ny;
            gd[m] = fn;
            ginv[m] = vt;
            gmr[m] = mr;
            gtouch[m] = touch;
          } else {
            const double ft = tangential_force(c.mu, c.eta_t, mr, fn, vt, c.tensile_cap());  // on i along t
            gdx[m] = -fn * nx - ft * ny;  // the block's geometry is no longer needed: its arrays take the force
            gdy[m] = -fn * ny + ft * nx;
            gd[m] = ft;
          }
        }
        if constexpr (Sp) {
          // Pass 2b (Spring law): the capped spring update on contiguous arrays only (no gathers), so that
          // it vectorises; in pass 2 it kept GCC from vectorising the whole pass (2.2x the viscous cost)
          for (std::uint32_t k = kb; k < ke; ++k) {
            const std::uint32_t m = k - kb;
            const double nx = gdx[m], ny = gdy[m], fn = gd[m], vt = ginv[m], touch = gtouch[m];
            double xo;
            // r = x_j - x_i; over the step it changed by (v_j - v_i) dt = -dv dt (gturn: the projected frame)
            const double ft = tangential_spring(c.mu, c.eta_t, kt, inv_kt, gmr[m], fn, vt, touch * (gturn[m] * pxi[k] + vt * dts), xo, tcap);
            pxi[k] = touch * xo;  // not touching: fn = 0, so ft = 0 and the spring is reset
            gdx[m] = -fn * nx - ft * ny;
            gdy[m] = -fn * ny + ft * nx;
            gd[m] = ft;
          }
        }
        // Pass 3: accumulate (the scatter, the only part that cannot run in vector lanes)
        for (std::uint32_t k = kb; k < ke; ++k) {
          const std::uint32_t i = ni[k], j = nj[k], m = k - kb;
          const bool own_j = !Par || static_cast<std::size_t>(j) - b0 < own_len;
          double* const fxj = own_j ? ofx : bfx;
          double* const fyj = own_j ? ofy : bfy;
          const std::size_t jj = own_j ? j : j - wlo;
          if (Par) {
            lo = std::min(lo, own_j ? lo : j);
            hi = std::max(hi, own_j ? hi : j + 1);
          }
          ofx[i] += gdx[m];
          ofy[i] += gdy[m];
          fxj[jj] -= gdx[m];
          fyj[jj] -= gdy[m];
          if (Rot) {
            double* const tqj = own_j ? otq : btq;
            otq[i] += r[i] * gd[m];  // (r_i n) x (ft t) = r_i ft
            tqj[jj] += r[j] * gd[m];  // (-r_j n) x (-ft t) = r_j ft
          }
        }
        continue;
      }
      for (std::uint32_t k = kb; k < ke; ++k) {
        const std::uint32_t i = ni[k], j = nj[k];
        // i is always in the own range; j is when (j - b0) < own_len (unsigned: j < b0 wraps high)
        const bool own_j = !Par || static_cast<std::size_t>(j) - b0 < own_len;
        const std::size_t jj = own_j ? j : j - wlo;
        double* const fx = ofx;
        double* const fy = ofy;
        double* const tq = otq;
        double* const fxj = own_j ? ofx : bfx;
        double* const fyj = own_j ? ofy : bfy;
        double* const tqj = own_j ? otq : btq;
        if (Par) {
          lo = std::min(lo, own_j ? lo : j);
          hi = std::max(hi, own_j ? hi : j + 1);
        }
        const double ri = r[i], rj = r[j];
        const double dx = gdx[k - kb], dy = gdy[k - kb];
        const double rs = ri + rj;
        const double d2 = dx * dx + dy * dy;
        const double d = gd[k - kb];
        if (Fx && d2 >= rs * rs) {
          if (Sp) pxi[k] = 0.0;
          if (coh) {  // cohesion across a small gap: attraction only, no friction
            if (y[i] > y_coh && y[j] > y_coh && cohesion_force(fxs.cohesion, d - rs, std::min(ri, rj)) > 0.0) {
              const double fax = fcoh * dx / d, fay = fcoh * dy / d;  // on i, towards j
              fx[i] += fax;
              fy[i] += fay;
              fxj[jj] -= fax;
              fyj[jj] -= fay;
            }
          }
          continue;
        }
        const double touch = d2 < rs * rs ? 1.0 : 0.0;  // always 1 when Fx
        const double inv_d = ginv[k - kb];
        const double nx = dx * inv_d, ny = dy * inv_d;  // i -> j
        const double delta = rs - d;
        const double dvx = vx[i] - vx[j], dvy = vy[i] - vy[j];
        const double vn = dvx * nx + dvy * ny;  // > 0 loading
        double vt = -dvx * ny + dvy * nx;       // slip of i relative to j along t = (-ny, nx)
        if (Rot) vt += om[i] * ri + om[j] * rj;
        const double mr = 1.0 / (im[i] + im[j]);
        double fn, fnet;
        if (Fx) {
          fn = hz ? normal_force_hertz(c, fxs.hertz, c.k, mr, delta, vn, std::min(ri, rj)) : normal_force(c, c.k, mr, delta, vn);
          // cohesion: constant attraction (in the crust only, if one is set); the Coulomb cap uses the repulsive part fn
          fnet = coh && y[i] > y_coh && y[j] > y_coh ? fn - fcoh : fn;
        } else {
          fn = touch * normal_force(c, c.k, mr, delta, vn);
          fnet = fn;
        }
        double ft;  // on i along t
        if constexpr (Sp) {
          const double turn = proj ? projection_factor(dx, dy, d, -dvx * dts, -dvy * dts) : 1.0;
          ft = tangential_spring(c.mu, c.eta_t, kt, inv_kt, mr, fn, vt, touch * (turn * pxi[k] + vt * dts), pxi[k], tcap);
          pxi[k] *= touch;
        } else {
          ft = tangential_force(c.mu, c.eta_t, mr, fn, vt, c.tensile_cap());
        }
        const double fix = -fnet * nx - ft * ny;
        const double fiy = -fnet * ny + ft * nx;
        fx[i] += fix;
        fy[i] += fiy;
        fxj[jj] -= fix;
        fyj[jj] -= fiy;
        if (Rot) {
          tq[i] += ri * ft;   // (r_i n) x (ft t) = r_i ft
          tqj[jj] += rj * ft;  // (-r_j n) x (-ft t) = r_j ft
          if (Fx && roll) {
            const double mroll = rolling_torque(fxs.rolling.mu_r, c.eta_t, mr, ri * rj / rs, fn, om[i] - om[j]);
            tq[i] += mroll;
            tqj[jj] -= mroll;
          }
        }
      }
    }
    if (Par) {
      win[2 * ch] = lo;
      win[2 * ch + 1] = hi;
    }
    }  // chunks (implicit barrier)
    if (Par) {
      // Stage 2: into each chunk's range, the other chunks' buffers in chunk order,
      // over their windows; the buffers are zeroed where read (they are all zero again at the end)
#pragma omp for schedule(static)
      for (int ch = 0; ch < nchunks; ++ch) {
        const std::size_t b0 = plan.b[static_cast<std::size_t>(ch)], b1 = plan.b[static_cast<std::size_t>(ch) + 1];
        for (int t = 0; t < nchunks; ++t) {
          if (t == ch) continue;
          const std::size_t a = std::max<std::size_t>(win[2 * t], b0), e = std::min<std::size_t>(win[2 * t + 1], b1);
          if (a >= e) continue;
          const std::size_t tl = plan.wlo[static_cast<std::size_t>(t)], tlen = plan.whi[static_cast<std::size_t>(t)] - tl;
          double* sbx = buf + plan.off[static_cast<std::size_t>(t)];  // indexed i - tl (the window's start)
          double* sby = sbx + tlen;
          double* sbt = sby + tlen;
          for (std::size_t i = a; i < e; ++i) {
            ofx[i] += sbx[i - tl];
            ofy[i] += sby[i - tl];
            sbx[i - tl] = 0.0;
            sby[i - tl] = 0.0;
            if (Rot) {
              otq[i] += sbt[i - tl];
              sbt[i - tl] = 0.0;
            }
          }
        }
      }
    }
  }
}

// Stage 3: bottom wall at y = wall.y.  Overlap delta = r - (y - y_wall); v_n = -v_y (into the wall).
void bottom_wall(const BedModel& model, const BedState& s, const double* q, const NeighborList& nl,
                 ForceWork& w, double dts) {
  const std::size_t n = s.n;
  const double* y = q + n;
  const double* vx = q + 2 * n;
  const double* vy = q + 3 * n;
  const double* om = q + 5 * n;
  const ContactLaw& c = model.grain;
  const BottomWall& wall = model.bottom;
  const bool rot = model.effects.rotation.enabled;
  const bool hz = model.effects.hertz.enabled, roll = rot && model.effects.rolling.enabled;
  const double kw = c.k * wall.k_factor;  // standard wall stiffness (reflecting_bottom effect)
  const bool sp = c.spring();
  const double ktw = c.kt_factor * kw;  // Spring law: the wall's tangential spring (both wall kinds)
  for (const std::uint32_t i : nl.near_bottom) {
    const double delta = s.r[i] - (y[i] - wall.y);
    if (delta <= 0.0) {
      if (sp) w.wall_xi[s.id[i]] = 0.0;
      continue;
    }
    const double m = s.m[i];
    const double vn = -vy[i];
    double fn;
    if (wall.kind == BottomKind::Standard) {
      // Eq. 3 against an immovable plane (m_r = m)
      fn = hz ? normal_force_hertz(c, model.effects.hertz, kw, m, delta, vn, s.r[i]) : normal_force(c, kw, m, delta, vn);
    } else {
      // Eq. 10: (k_w delta + m eta_n v_n) theta(v_n), plus the frozen static reaction and backstop.
      fn = s.wall_preload[i];
      if (vn > 0.0) fn += wall.k_absorb * delta + m * c.eta_n * vn;
      const double back = delta - wall.backstop_fraction * s.r[i];
      if (back > 0.0) fn += c.k * back;
    }
    // Tangential Eq. 4 against the wall: slip of the disc's contact point along +x.
    double vt = vx[i];
    if (rot) vt += om[i] * s.r[i];  // contact point at -r e_y: omega x (-r e_y) = +omega r e_x
    double ft;
    if (sp) {
      double& xi = w.wall_xi[s.id[i]];
      ft = tangential_spring(c.mu, c.eta_t, ktw, 1.0 / ktw, m, fn, vt, xi + vt * dts, xi, c.tensile_cap());
    } else {
      ft = tangential_force(c.mu, c.eta_t, m, fn, vt, c.tensile_cap());
    }
    w.fy[i] += fn;
    w.fx[i] += ft;
    if (rot) w.tq[i] += s.r[i] * ft;  // (-r e_y) x (ft e_x) = r ft
    if (roll) w.tq[i] += rolling_torque(model.effects.rolling.mu_r, c.eta_t, m, s.r[i], fn, om[i]);
  }
}

// Stage 4: bodies vs grains.  A disc is a candidate of a body at most once, so the candidates of one
// body can be split into shares run by any thread: each writes the forces on its own discs and sums its
// part of the body's load, and the parts are added in share order (the same sums at any thread count).  The casing has a few hundred candidates, each tested
// against its polygon: serial, this stage was ~8 % of a coupled step, with the other thread idle.
void body_contacts(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                   const double* q, ForceWork& w, double dts) {
  const std::size_t n = s.n;
  const double* x = q;
  const double* y = q + n;
  const double* vx = q + 2 * n;
  const double* vy = q + 3 * n;
  const double* om = q + 5 * n;
  const ContactLaw& c = model.grain;
  const bool rot = model.effects.rotation.enabled;
  const bool sp = c.spring();
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const Body& body = bodies[b];
    body_edges(body, w.edges);
    const std::vector<EdgeGeom>& edges = w.edges;
    double* const bxi = sp ? w.body_xi.data() + b * w.id_count : nullptr;  // by disc id
    const double* bq = q + 6 * n + kBodyBlock * b;
    const double X = bq[BX], Y = bq[BY], TH = bq[BTH], VX = bq[BVX], VY = bq[BVY], W = bq[BW];
    const double cs = std::cos(TH), sn = std::sin(TH);
    const double k = body.k_factor * c.k;
    const double inv_mb = body.motion == BodyMotion::Prescribed ? 0.0 : 1.0 / body.mass;
    const double ktb = c.kt_factor * k;
    const BodyKinematics bk{X, Y, W, VX, VY, cs, sn, k, ktb, inv_mb};
    double no_spring = 0.0;
    const auto contact = [&](std::uint32_t i, BodyLoad& load) {
      const DiscAtBody d{wrap_dx(x[i] - X, model.width), y[i] - Y, vx[i], vy[i], rot ? om[i] : 0.0, s.r[i], s.inv_m[i]};
      double& xi = sp ? bxi[s.id[i]] : no_spring;
      const DiscBodyForce f = disc_body_force(c, rot, body, edges, bk, d, xi, dts);
      if (!f.touching) return;
      w.fx[i] += f.fx;
      w.fy[i] += f.fy;
      if (rot) w.tq[i] += f.tq_disc;
      load.fx -= f.fx;
      load.fy -= f.fy;
      load.tq += f.tq_body;
      ++load.contacts;
    };
    const std::vector<std::uint32_t>& cand = w.body_candidates[b];
    BodyLoad load;
    // shares of ~64 candidates or more (at most 8), from the candidate count alone: the load is the
    // same sum, share by share in order, whatever the thread count
    const int S = static_cast<int>(std::clamp<std::size_t>(cand.size() / 64, 1, 8));
    if (S == 1) {
      for (const std::uint32_t i : cand) contact(i, load);
    } else {
      BodyLoad part[2 * 8];  // share t at 2 t: each on its own cache line (a BodyLoad is 32 bytes)
#pragma omp parallel for schedule(dynamic, 1) num_threads(std::min(w.threads, S))
      for (int t = 0; t < S; ++t) {
        const std::size_t lo = cand.size() * static_cast<std::size_t>(t) / static_cast<std::size_t>(S),
                          hi = cand.size() * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(S);
        BodyLoad mine;
        for (std::size_t m = lo; m < hi; ++m) contact(cand[m], mine);
        part[2 * t] = mine;
      }
      for (int t = 0; t < S; ++t) {
        load.fx += part[2 * t].fx;
        load.fy += part[2 * t].fy;
        load.tq += part[2 * t].tq;
        load.contacts += part[2 * t].contacts;
      }
    }
    w.body[b] = load;
  }
}

}  // namespace

int chunk_count(std::size_t n) {
  // a power of two (1, 2, 4, ... 64): the chunks are handed out to the threads in contiguous blocks
  // (schedule(static): each thread keeps the discs it integrates, in its own cache), and a power of
  // two splits evenly over 2, 4 or 8 threads; 11 chunks on 2 threads left one thread 20 % more work.
  // One chunk per 512 discs or more: a bed of one chunk runs its pair stage on one thread (with 1,024
  // the diagnosis's 2,000-disc beds did, and its self-check took twice as long)
  std::size_t c = 1;
  while (2 * c <= n / 512 && c < 64) c *= 2;
  return static_cast<int>(c);
}

void plan_chunks(const NeighborList& nl, std::size_t n, ForceWork& w) {
  ChunkPlan& p = w.plan;
  const int C = chunk_count(n);
  const std::uint32_t* start = nl.start.data();
  const std::uint32_t* nj = nl.j.data();
  p.b.resize(static_cast<std::size_t>(C) + 1);
  for (int c = 0; c < C; ++c) {  // first disc whose entries start at or after c/C of all entries
    const std::uint64_t want = static_cast<std::uint64_t>(start[n]) * static_cast<std::uint64_t>(c) / static_cast<std::uint64_t>(C);
    p.b[static_cast<std::size_t>(c)] = static_cast<std::uint32_t>(std::lower_bound(start, start + n + 1, want) - start);
  }
  p.b[static_cast<std::size_t>(C)] = static_cast<std::uint32_t>(n);
  p.wlo.resize(static_cast<std::size_t>(C));
  p.whi.resize(static_cast<std::size_t>(C));
  p.off.resize(static_cast<std::size_t>(C));
  std::size_t total = 0;
  for (std::size_t c = 0; c < static_cast<std::size_t>(C); ++c) {
    // the window: where the partners of this chunk's entries can lie (fixed until the next build).
    // Discs stored cell by cell (the Simulation sorts them at every build): the half stencil of a disc
    // in cell row y reaches rows y and y + 1 only, so the window is from the start of the chunk's first
    // row to the end of the row above its last one.  Otherwise: the partners themselves.
    const std::uint32_t b0 = p.b[c], b1 = p.b[c + 1];
    std::uint32_t lo = static_cast<std::uint32_t>(n), hi = 0;
    const CellGrid& g = nl.grid;
    if (b1 <= b0) {
      lo = hi = b0;
    } else if (g.sorted && g.cell_of.size() == n && g.nx > 0) {
      const std::size_t nx = static_cast<std::size_t>(g.nx), rows = static_cast<std::size_t>(g.ny);
      const std::size_t r0 = g.cell_of[b0] / nx, r1 = std::min(rows, g.cell_of[b1 - 1] / nx + 2);
      lo = g.start[r0 * nx];
      hi = g.start[r1 * nx];
      // every partner outside the chunk must lie in the window (a write beyond it would land in
      // another chunk's buffer): checked at the first layout and every 16th after (a pass over the
      // entries, ~0.1 % of a run so)
      if (p.layouts % 16 == 0)
        for (std::uint32_t k = start[b0]; k < start[b1]; ++k)
          if ((nj[k] < b0 || nj[k] >= b1) && (nj[k] < lo || nj[k] >= hi))
            throw std::logic_error("plan_chunks: a pair partner outside its chunk's window");
    } else {
      for (std::uint32_t k = start[b0]; k < start[b1]; ++k) {
        const std::uint32_t j = nj[k];
        if (j < b0 || j >= b1) {
          lo = std::min(lo, j);
          hi = std::max(hi, j + 1);
        }
      }
      if (lo >= hi) lo = hi = b0;
    }
    p.wlo[c] = lo;
    p.whi[c] = hi;
    p.off[c] = total;
    total += 3 * static_cast<std::size_t>(hi - lo);  // fx | fy | tq over the window
  }
  // The buffer is all zero between calls (every slot a chunk writes lies in the window it records,
  // which stage 2 reads and zeroes), so a new layout needs only the growth zeroed: resize, never assign
  // (assign reallocated and page-faulted half a megabyte at every list build)
  if (w.buf.size() < total) {
    w.buf.reserve(total + total / 4);
    w.buf.resize(total, 0.0);
  }
  w.window.resize(2 * static_cast<std::size_t>(C));
  p.total = total;
  ++p.layouts;
  p.builds = nl.builds;
  p.n = n;
  p.entries = start[n];
}

void compute_forces(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                    const double* q, const NeighborList& nl, ForceWork& w, double dt_spring) {
  const std::size_t n = s.n;
  if (w.fx.size() != n) {
    w.fx.assign(n, 0.0);
    w.fy.assign(n, 0.0);
    w.tq.assign(n, 0.0);  // stays zero while the rotation effect is off
  }
  // the chunks of the pair stage: from the bed size alone, laid out again after every list build
  const bool par = chunk_count(n) > 1;
  const ChunkPlan& pl = w.plan;
  if (par && (pl.builds != nl.builds || pl.n != n || pl.entries != nl.start[n] || w.buf.size() < pl.total)) {
    const auto tp = std::chrono::steady_clock::now();
    plan_chunks(nl, n, w);  // part of the list build: timed with the neighbour stage
    w.times.neighbour += std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
  }
  w.body.assign(bodies.size(), BodyLoad{});
  const bool sp = model.grain.spring();
  if (sp && (w.id_count == 0 || w.pair_xi.size() != nl.j.size() || w.wall_xi.size() < w.id_count ||
             w.body_xi.size() != bodies.size() * w.id_count))
    size_springs(s, nl, bodies.size(), w);
  using clk = std::chrono::steady_clock;
  const auto t0 = clk::now();
  const Effects& fx = model.effects;
  const bool hooks = fx.hertz.enabled || fx.cohesion.enabled || (fx.rotation.enabled && fx.rolling.enabled);
  // Par: more than one thread (one thread writes everything directly, with no ownership test)
  const bool rot = fx.rotation.enabled;
  const double dts = dt_spring;
  // every combination of the four switches, each a loop of its own (no per-pair test of them)
  const int sel = (rot ? 8 : 0) | (hooks ? 4 : 0) | (par ? 2 : 0) | (sp ? 1 : 0);
  switch (sel) {
#define MOLESIM_PAIRS(S, R, F, P, Q) \
  case S: pair_contacts<R, F, P, Q>(model, s, q, nl, w, dts); break;
    MOLESIM_PAIRS(0, false, false, false, false) MOLESIM_PAIRS(1, false, false, false, true)
    MOLESIM_PAIRS(2, false, false, true, false) MOLESIM_PAIRS(3, false, false, true, true)
    MOLESIM_PAIRS(4, false, true, false, false) MOLESIM_PAIRS(5, false, true, false, true)
    MOLESIM_PAIRS(6, false, true, true, false) MOLESIM_PAIRS(7, false, true, true, true)
    MOLESIM_PAIRS(8, true, false, false, false) MOLESIM_PAIRS(9, true, false, false, true)
    MOLESIM_PAIRS(10, true, false, true, false) MOLESIM_PAIRS(11, true, false, true, true)
    MOLESIM_PAIRS(12, true, true, false, false) MOLESIM_PAIRS(13, true, true, false, true)
    MOLESIM_PAIRS(14, true, true, true, false) MOLESIM_PAIRS(15, true, true, true, true)
#undef MOLESIM_PAIRS
  }
  const auto t1 = clk::now();
  bottom_wall(model, s, q, nl, w, dts);
  body_contacts(model, bodies, s, q, w, dts);
  w.times.pairs += std::chrono::duration<double>(t1 - t0).count();
  w.times.walls_bodies += std::chrono::duration<double>(clk::now() - t1).count();
  ++w.evaluations;
}

void build_body_candidates(const BedModel& model, const Body& body, std::size_t b,
                           const BedState& s, const NeighborList& nl, ForceWork& w, double r_max) {
  if (w.body_candidates.size() <= b) {
    w.body_candidates.resize(b + 1);
    w.body_ref.resize(b + 1);
    w.body_ref_th.resize(b + 1);
  }
  auto& cand = w.body_candidates[b];
  cand.clear();
  const double* bq = s.body(b);
  const double X = bq[BX], Y = bq[BY];
  double rmax = r_max;  // < 0: not given by the caller
  if (rmax < 0.0)
    for (double r : s.r) rmax = std::max(rmax, r);
  const double cs = std::cos(bq[BTH]), sn = std::sin(bq[BTH]);
  // The body's own extent in the world frame (its rotated polygon's box, or the circle's), grown by the
  // reach of a candidate: a disc whose centre is outside the box grown by r + body_skin cannot touch
  // the body grown by r + body_skin, so the box only narrows the search; the exact test decides.  (A
  // search within the bounding circle alone made a long casing test every disc of the bed against its
  // polygon at every rebuild: ~1 ms per rebuild, serial, at 11,000 discs.)
  double bx0, bx1, by0, by1;
  if (body.vertices.empty()) {
    bx0 = by0 = -body.circle_radius;
    bx1 = by1 = body.circle_radius;
  } else {
    bx0 = by0 = std::numeric_limits<double>::max();
    bx1 = by1 = -std::numeric_limits<double>::max();
    for (const Vec2& v : body.vertices) {
      const double wx = cs * v.x - sn * v.y, wy = sn * v.x + cs * v.y;
      bx0 = std::min(bx0, wx);
      bx1 = std::max(bx1, wx);
      by0 = std::min(by0, wy);
      by1 = std::max(by1, wy);
    }
  }
  const double grow = rmax + model.body_skin + 0.5 * model.skin;  // discs moved < skin/2 since the grid was built
  const CellGrid& g = nl.grid;
  const int cy0 = g.cell_y(Y + by0 - grow), cy1 = g.cell_y(Y + by1 + grow);
  const int ncx = std::min(g.nx, static_cast<int>(std::ceil((bx1 - bx0 + 2.0 * grow) / g.cell_w)) + 2);
  const int cx0 = g.cell_x(X + bx0 - grow);
  const double* x = s.x();
  const double* y = s.y();
  if (Y + by0 - grow > g.y0 + g.ny * g.cell_h || Y + by1 + grow < g.y0) {  // body far above/below the grains
    w.body_ref[b] = {X, Y};
    w.body_ref_th[b] = bq[BTH];
    return;
  }
  body_edges(body, w.edges);
  for (int cyy = cy0; cyy <= cy1; ++cyy) {
    for (int k = 0; k < ncx; ++k) {
      const int cxx = (cx0 + k) % g.nx;
      const std::size_t c = static_cast<std::size_t>(cyy * g.nx + cxx);
      for (std::uint32_t m = g.start[c]; m < g.start[c + 1]; ++m) {
        const std::uint32_t i = g.items[m];
        const double dx = wrap_dx(x[i] - X, model.width), dy = y[i] - Y;
        const double lim = s.r[i] + model.body_skin;
        if (dx < bx0 - lim || dx > bx1 + lim || dy < by0 - lim || dy > by1 + lim) continue;
        // exact test against the shape grown by the skin
        if (disc_vs_body(body, w.edges, cs * dx + sn * dy, -sn * dx + cs * dy, lim).touching) cand.push_back(i);
      }
    }
  }
  std::sort(cand.begin(), cand.end());
  w.body_ref[b] = {X, Y};
  w.body_ref_th[b] = bq[BTH];
}

double elastic_energy(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                      const double* q, const NeighborList& nl, const ForceWork& w) {
  const std::size_t n = s.n;
  const double* x = q;
  const double* y = q + n;
  const HertzEffect& hz = model.effects.hertz;  // cohesion's potential is not included (docs/physics.md)
  double e = 0.0;
  // Spring law: the tangential springs' energy 1/2 k_t xi^2 (pairs, wall, bodies)
  const bool sp = model.grain.spring();
  const double kt = model.grain.kt_factor * model.grain.k;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const std::uint32_t j = nl.j[k];
      const double dx = x[j] + nl.shift[k] * model.width - x[i], dy = y[j] - y[i];
      const double delta = s.r[i] + s.r[j] - std::sqrt(dx * dx + dy * dy);
      if (delta <= 0.0) continue;
      if (hz.enabled)
        e += hertz_energy(model.grain.k, delta, hz.ref_overlap * std::min(s.r[i], s.r[j]), hz.exponent);
      else
        e += 0.5 * model.grain.k * delta * delta;
      if (sp && k < w.pair_xi.size()) e += 0.5 * kt * w.pair_xi[k] * w.pair_xi[k];  // tangential spring
    }
  }
  for (const std::uint32_t i : nl.near_bottom) {
    const double delta = s.r[i] - (y[i] - model.bottom.y);
    if (delta <= 0.0) continue;
    const double kw = model.grain.k * model.bottom.k_factor;
    if (model.bottom.kind == BottomKind::Standard)
      e += hz.enabled ? hertz_energy(kw, delta, hz.ref_overlap * s.r[i], hz.exponent) : 0.5 * kw * delta * delta;
    if (sp && s.id[i] < w.wall_xi.size()) e += 0.5 * model.grain.kt_factor * kw * w.wall_xi[s.id[i]] * w.wall_xi[s.id[i]];
  }
  std::vector<EdgeGeom> edges;  // once per body, not per disc
  for (std::size_t b = 0; b < bodies.size() && b < w.body_candidates.size(); ++b) {
    const double* bq = q + 6 * n + kBodyBlock * b;
    const double cs = std::cos(bq[BTH]), sn = std::sin(bq[BTH]);
    body_edges(bodies[b], edges);
    for (const std::uint32_t i : w.body_candidates[b]) {
      const double dxw = wrap_dx(x[i] - bq[BX], model.width), dyw = y[i] - bq[BY];
      const SurfaceContact sc = disc_vs_body(bodies[b], edges, cs * dxw + sn * dyw, -sn * dxw + cs * dyw, s.r[i]);
      if (!sc.touching) continue;
      e += 0.5 * bodies[b].k_factor * model.grain.k * sc.delta * sc.delta;
      const std::size_t slot = b * w.id_count + s.id[i];
      if (sp && slot < w.body_xi.size()) e += 0.5 * model.grain.kt_factor * bodies[b].k_factor * model.grain.k * w.body_xi[slot] * w.body_xi[slot];
    }
  }
  return e;
}

}  // namespace molesim::granular

#pragma once
// Contact laws of the reference paper (../shared/reference/seed-paper.txt, Sec. 2), one place.
//
// Sign conventions (used everywhere in granular/):
//  * overlap  delta = (r_i + r_j) - |x_j - x_i| > 0 while the discs touch.  The paper defines the
//    overlap as a negative number (distance minus radii); we use its magnitude so that Eq. 3's
//    k*delta is a repulsion.
//  * unit normal n points from i to j (from body to disc for penetrator contacts).
//  * normal velocity v_n = (v_i - v_j) . n = d(delta)/dt: POSITIVE WHILE THE CONTACT IS LOADING
//    (discs approaching, overlap growing), negative while it unloads.
//  * theta(v_n) is the Heaviside step of that v_n.  With DampingPhase::Loading (paper default,
//    following Ciamarra et al. 2004 and Labous & Rosato 1997) the dashpot of Eq. 3 acts only during
//    loading; unloading is purely elastic.  Why: the dashpot can never pull two cohesionless grains
//    together at the end of a contact (no tensile force), and the loss is concentrated in the
//    compression phase, the "elastic-plastic" picture the paper cites.  Eq. 10 (absorbing wall)
//    uses the same theta: force only while the disc moves into the wall, which fixes the sign.
//    DampingPhase::Always drops theta (linear spring-dashpot, the classical Cundall-Strack law);
//    it exists for the analytic tests and for comparisons with LAMMPS gran/hooke.
//  * tangential slip v_t of disc i relative to its partner along t = (-n_y, n_x), contact-point
//    velocities (with omega x r when the rotation effect is on).  In 2D it is a scalar, and it is the
//    same number whichever disc of the pair is called i (swap i, j: n and t flip, so does the velocity
//    difference), so a pair's tangential spring below needs no orientation.
//
// Two tangential laws (TangentialLaw, scenario key material.tangential):
//  * Viscous (the paper's Eq. 4): F_t = -sign(v_t) min(mu F_n, m_r eta_t |v_t|).  No static friction:
//    at zero slip the force is zero, so anything under a steady shear creeps at v_t = F/(m_r eta_t).
//  * Spring (Cundall & Strack 1979; the law of LAMMPS pair gran/hooke/history and fix wall/gran
//    hooke/history): each contact keeps the tangential displacement xi = integral of v_t dt since it
//    closed; F_t = -(k_t xi + m_r eta_t v_t), capped at |F_t| <= mu F_n.  On the cap (sliding) xi is set
//    back to the value that gives exactly the cap, xi = -(F_t + m_r eta_t v_t)/k_t (LAMMPS's rescale), so
//    a contact that stops sliding starts from the sliding force and not from a spring stretched by the
//    whole slide.  xi is reset when the contact opens.  Static friction: a contact at rest holds any
//    tangential load up to mu F_n with a finite displacement xi = F/k_t.  k_t = kt_factor * k (bodies:
//    times their k_factor); LAMMPS's default k_t = 2/7 k_n is ours.  In 2D xi is a scalar along the
//    contact's own t, so it turns with the contact; LAMMPS's 3D vector is projected back into the
//    tangent plane every step, which differs from this by O(dtheta^2) per step.  Needs the Verlet
//    integrator: xi advances once per step with the step's half-step slip (as in LAMMPS), which RK4's
//    four stages per step cannot share.
//  * The Coulomb cap of Eq. 4 when the total normal force F_n is tensile (possible only with
//    DampingPhase::Always: the dashpot pulls at the end of unloading).  FrictionCap::Compressive
//    (default) caps at mu max(F_n, 0): a contact that pulls carries no friction.  FrictionCap::Absolute
//    caps at mu |F_n|, as LAMMPS gran/hooke and fix wall/gran hooke do (fn = xmu * fabs(ccel*r); no
//    clamp of ccel in Debian's LAMMPS 29 Sep 2021); it exists for side-by-side runs with LAMMPS
//    (docs/lammps.md), not as physics: it lets a pulling contact resist slip.
#include <algorithm>
#include <cmath>

namespace molesim::granular {

enum class DampingPhase { Loading, Always };
enum class TangentialLaw { Viscous, Spring };
// How a spring follows its contact as the contact normal turns by dtheta in a step (Spring law):
// Rotating keeps |xi| (the spring turns with the contact: objective, what LAMMPS's newer pair granular
// does by rescaling); Projected projects the old spring onto the new tangent, xi cos(dtheta), as LAMMPS
// pair gran/hooke/history and fix wall/gran hooke/history do (shear -= (shear.n) n, no rescale).
enum class SpringFrame { Rotating, Projected };
enum class FrictionCap { Compressive, Absolute };

// Parameters of Eq. 3 (normal) and Eq. 4 (tangential).  SI units.
struct ContactLaw {
  double k = 1e3;        // N/m, normal stiffness ("proportional to Young's modulus")
  double eta_n = 1e4;    // 1/s, normal damping rate (force = m_r * eta_n * v_n)
  double eta_t = 8e3;    // 1/s, tangential viscous rate (force = m_r * eta_t * |v_t|)
  double mu = 0.674;     // Coulomb friction coefficient
  DampingPhase phase = DampingPhase::Loading;
  TangentialLaw tangential = TangentialLaw::Viscous;
  double kt_factor = 2.0 / 7.0;  // Spring law: k_t = kt_factor * k (LAMMPS's default ratio)
  SpringFrame frame = SpringFrame::Rotating;
  bool spring() const { return tangential == TangentialLaw::Spring; }
  FrictionCap cap = FrictionCap::Compressive;
  // the cap's factor on a tensile F_n for tangential_force: 0 (Compressive) or -1 (Absolute)
  double tensile_cap() const { return cap == FrictionCap::Absolute ? -1.0 : 0.0; }
};

// Eq. 3: F_n = k*delta + m_r*eta_n*v_n*theta(v_n).  Returns the repulsive magnitude along n.
// Written without branches (theta as a max, the sign as copysign): the loading/unloading sign of v_n is
// random from contact to contact, and a mispredicted branch costs more than the arithmetic.
inline double normal_force(const ContactLaw& c, double k, double m_r, double delta, double v_n) {
  // v_n theta(v_n) as max(v_n, 0); Always: max(v_n, -inf) = v_n.  (One max with a loop-invariant floor:
  // a conditional between two expressions is compiled into a data-dependent branch.)
  const double floor = c.phase == DampingPhase::Always ? -HUGE_VAL : 0.0;
  const double v_damp = std::max(v_n, floor);
  return k * delta + m_r * c.eta_n * v_damp;
}

// Eq. 4: F_t = min(mu*F_n, m_r*eta_t*|v_t|), directed against the tangential slip v_t.
// Returns the signed tangential force on the body whose slip is v_t (so it has the sign of -v_t).
// tensile = ContactLaw::tensile_cap(): the cap is mu max(F_n, tensile F_n), i.e. mu max(F_n, 0) for 0
// (bit for bit the same force) and mu |F_n| for -1 (LAMMPS).
inline double tangential_force(double mu, double eta_t, double m_r, double f_n, double v_t, double tensile = 0.0) {
  const double cap = mu * std::max(f_n, tensile * f_n);
  const double visc = m_r * eta_t * std::abs(v_t);
  const double mag = std::min(cap, visc);
  return std::copysign(mag, -v_t);  // against the slip; mag = 0 when v_t = 0
}

// Spring law (Cundall-Strack, see the top of this file): the tangential force on the body whose slip is
// v_t, and its spring xi advanced: xi_in already holds xi + v_t dt for this step.  Returns F_t (signed
// along t) and writes the spring after the Coulomb cap into xi_out.  Written without branches (it runs
// in the vectorised pair pass): scale = 1 below the cap, cap/|trial| on it.
inline double tangential_spring(double mu, double eta_t, double kt, double inv_kt, double m_r, double f_n,
                                double v_t, double xi_in, double& xi_out, double tensile = 0.0) {
  const double cap = mu * std::max(f_n, tensile * f_n);  // as tangential_force: tensile = ContactLaw::tensile_cap()
  const double visc = m_r * eta_t * v_t;
  const double trial = -(kt * xi_in + visc);
  const double mag = std::abs(trial);
  const bool slide = mag > cap;
  // on the cap trial * cap/|trial| = sign(trial) cap: no division, and nothing evaluated only on one
  // side of a condition (which would stop the compiler from vectorising the pair pass)
  const double ft = std::copysign(std::min(mag, cap), trial);
  // on the cap: LAMMPS's rescale; with no cap at all (mu = 0, or no compression) the spring can never
  // pass a force on, so it holds nothing (LAMMPS would store -visc/k_t there: energy that is never released)
  const double xi_cap = cap > 0.0 ? -(ft + visc) * inv_kt : 0.0;
  xi_out = slide ? xi_cap : xi_in;
  return ft;
}

// Projected frame: cos(dtheta) = n_old . n_new of a contact whose line of centres is (rx, ry) now, of
// length d, and was r - dr dt one step ago (dr the relative velocity of the step's drift, the half-step
// velocity of the Verlet step): LAMMPS's projection of the old shear onto the new tangent, exactly.
inline double projection_factor(double rx, double ry, double d, double drx_dt, double dry_dt) {
  const double ox = rx - drx_dt, oy = ry - dry_dt;
  return (ox * rx + oy * ry) / (std::sqrt(ox * ox + oy * oy) * d);
}

inline double reduced_mass(double inv_ma, double inv_mb) { return 1.0 / (inv_ma + inv_mb); }

}  // namespace molesim::granular

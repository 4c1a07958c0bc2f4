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
enum class FrictionCap { Compressive, Absolute };

// Parameters of Eq. 3 (normal) and Eq. 4 (tangential).  SI units.
struct ContactLaw {
  double k = 1e3;        // N/m, normal stiffness ("proportional to Young's modulus")
  double eta_n = 1e4;    // 1/s, normal damping rate (force = m_r * eta_n * v_n)
  double eta_t = 8e3;    // 1/s, tangential viscous rate (force = m_r * eta_t * |v_t|)
  double mu = 0.674;     // Coulomb friction coefficient
  DampingPhase phase = DampingPhase::Loading;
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

inline double reduced_mass(double inv_ma, double inv_mb) { return 1.0 / (inv_ma + inv_mb); }

}  // namespace molesim::granular

#pragma once
// The second bed engine: LAMMPS (Debian's liblammps, driven in-process through its C library API) runs
// the grains; molesim keeps the bodies.  The coupling sees it only through the bed interface (bed.hpp),
// like the native engine (native_bed.hpp).  docs/lammps.md, "The LAMMPS engine", has the whole design;
// in short:
//   * grains: LAMMPS atoms (atom_style sphere, dimension 2, periodic in x), the same law as the native
//     engine where LAMMPS has it: Eq. 3 with damping always (gran/hooke has no theta(v_n) switch), Eq. 4
//     viscous (gran/hooke) or the spring law (gran/hooke/history, LAMMPS's projected frame), Coulomb cap
//     mu |F_n| (material.friction_cap = "absolute"), the standard bottom wall (fix wall/gran), gravity,
//     velocity Verlet (fix nve; fix nve/sphere disc with the rotation effect).  Anything else is refused
//     by lammps_unsupported() with one line naming the key, before a run starts.
//   * bodies: molesim's own.  Their contacts with the grains are molesim's grain-body law
//     (granular::disc_body_force, the one the native engine uses), evaluated in a `fix external`
//     callback on LAMMPS's positions and half-step velocities; the forces go to the grains through the
//     fix, the reaction to the body.  Free bodies (the impact's projectile) are integrated here by the
//     same velocity Verlet as the native engine's, prescribed ones (the mole's casing) move as set.
//   * control: one `run` of LAMMPS on a worker thread, paused in the callback of every step until the
//     next step() (strict alternation: one of the two threads runs at a time).  `run 1` per step would
//     recompute every force twice (LAMMPS's setup before a run evaluates the forces again).
//   * state between steps: positions at t, velocities at t - dt/2 (LAMMPS is paused before its second
//     half kick); frame() and grain_kinetic_energy() complete the kick, v + dt/2 F/m, with the step's
//     whole force, so they report the state at t as the native engine does.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "coupling/bed.hpp"
#include "granular/model.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"

namespace molesim::coupling {

// Was this molesim built with liblammps (CMake found LAMMPS)?
bool lammps_available();

// Domain decomposition (docs/parallel.md, "One bed over many ranks").  Off (the default): every engine
// opens LAMMPS on MPI_COMM_SELF, one process per bed.  On: every engine opens LAMMPS on MPI_COMM_WORLD,
// so the processes of `mpirun -np K` share ONE bed, each rank owning the grains of its domain; the
// width is cut into K domains (2D; processors K 1 1) or px x pz columns (3D; processors px 1 pz, the most
// nearly square px <= pz), never the height, so every domain holds the whole depth and the mole's axis
// (at mid-width) sits on a domain boundary.  The bodies stay replicated: each rank sums its grains'
// contacts with a body, the partial loads are gathered and added in rank order, so every rank holds
// the same bits and integrates the same mole.  Every rank must then make the same engine calls in the
// same order (the runners do: they run the same run on every rank, rank 0 writes).
void set_lammps_domains(bool on);
bool lammps_domains();
// The grid of K ranks as above: px domains along x, pz along z (pz = 1 in 2D).
void lammps_grid(int ranks, int dimension, int& px, int& pz);
// "" when the width, cut for `ranks` ranks, leaves every domain at least `cutoff` (the grains'
// neighbour cutoff, 2 r_large + skin) wide; otherwise a one-line reason with the ranks allowed.
// (Narrower domains would make LAMMPS exchange ghosts over several neighbours per step: legal, but a
// bed that small gains nothing from more ranks.)
std::string lammps_domain_check(double width, double cutoff, int dimension, int ranks);

// The grains' pair law on the LAMMPS engine (scenario keys lammps.*, docs/lammps.md "LAMMPS's own
// contact models").  Default: LAMMPS's gran styles carrying molesim's Eq. 3/4 (or the spring law), the
// native engine's law.  pair_granular: LAMMPS's `pair_style granular`, its own implementation of the same
// law (pair_granular.cpp of 29 Sep 2021):
//   normal     hooke k eta_n with damping mass_velocity:  F_n = k delta - eta_n m_eff v_n     (Eq. 3, always)
//   tangential linear_nohistory x_gt mu, x_gt = eta_t / eta_n: F_t = min(mu |F_n|, m_eff eta_t |v_t|)  (Eq. 4)
//              the spring law: linear_history kt_factor k, x_gt, mu (its spring is projected onto the
//              tangent and rescaled to its length: molesim's spring_frame = "rotating")
// plus what only LAMMPS has here:
//   rolling_mu > 0: rolling sds k_roll gamma_roll mu_roll, a rolling spring-dashpot-slider on the rolling
//     displacement xi_r (d xi_r / dt = R_eff (w_i - w_j) x n): torque R_eff n x (-k_roll xi_r - gamma_roll v_r),
//     capped at R_eff mu_roll |F_n| (elastic-plastic rolling resistance; molesim's own effect is the
//     cap alone, a torque mu_r r_eff F_n against the rolling).  k_roll = rolling_k_factor k;
//     gamma_roll = 2 zeta sqrt(k_roll I_rel) / R_eff for the mean pair of grains (zeta = rolling_damping,
//     I_rel = I/2 of the mean disc), so the rolling mode of two mean grains is damped at ratio zeta.
struct LammpsGrainLaw {
  bool pair_granular = false;
  double rolling_mu = 0.0;          // 0: no rolling resistance
  double rolling_k_factor = 1.0;    // k_roll / k
  double rolling_damping = 1.0;     // zeta of the rolling mode
};

// "" when the LAMMPS engine can run this model and these bodies at this integrator; otherwise a
// one-line reason naming the key, its value and what the engine allows.
std::string lammps_unsupported(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                               granular::Integrator integrator, int dimension = 2, const LammpsGrainLaw& law = {});

// The bed `bed` (its discs and the bodies' blocks: pose, velocity) handed to LAMMPS.  Throws
// std::runtime_error when LAMMPS is not built in or refuses the set-up (with LAMMPS's message).
// Pair springs of the Spring law are not carried over (LAMMPS's history cannot be set from outside):
// the grain contacts start unstretched, as a LAMMPS data file does.
std::unique_ptr<Bed> make_lammps_bed(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                                     const granular::BedState& bed, double dt, const LammpsGrainLaw& law = {});

// 3D (bed.dimension = 3): a bed of spheres built by LAMMPS itself and kept as a LAMMPS data file.
// Deposition: the spheres on a cubic lattice of spacing a = W / floor(W / 2.1 r_large) (so that it is
// periodic in x and z), layer above layer from the floor, each site jittered by up to
// +-0.2 (a - 2 r_large) per axis, a random large_fraction of them large; masses rho_s 4/3 pi r^3.  Then
// LAMMPS lets them fall and settle under the model's law until the kinetic energy per sphere stays below
// relax_tolerance x mean(m) g mean(r) over relax_window (molesim's own criterion), or relax_max_time.
// Radii: Bidisperse, exactly round(large_fraction n) spheres of r_large at random sites, the rest r_small;
// Uniform in [r_small, r_large]; LogNormal, ln r normal about ln sqrt(r_small r_large) with log_sigma,
// redrawn outside [r_small, r_large] (truncated).  One stream (std::mt19937_64 from seed): Bidisperse
// shuffles the large ones over the sites, then jitters the sites; the others jitter, then draw the radii.
enum class SizeDistribution { Bidisperse, Uniform, LogNormal };
struct Bed3DSpec {
  long particles = 0;
  double r_small = 0.0, r_large = 0.0, large_fraction = 0.5;  // m, m, number fraction
  SizeDistribution distribution = SizeDistribution::Bidisperse;
  double log_sigma = 0.25;                                    // LogNormal: sd of ln r
  double grain_density = 2650.0;                              // kg/m^3
  std::uint64_t seed = 1;
  double relax_tolerance = 1e-4, relax_window = 0.05, relax_max_time = 3.0;  // -, s, s
  double dt = 2e-5;                                           // s, the settling step
};
struct Bed3DReport {
  long n = 0;
  double time = 0.0;        // s simulated
  bool converged = false;
  double kinetic_per_sphere = 0.0, threshold = 0.0;  // J
  long steps = 0;
};
// Builds the bed and writes it (atomically) to data_file.  Throws std::runtime_error without LAMMPS.
Bed3DReport build_lammps_bed_3d(const granular::BedModel& model, const Bed3DSpec& spec, const std::string& data_file);
// The 3D engine on that bed: the bodies are vertical bodies of revolution (their outline is the meridian
// profile) about the vertical axis through (pose.x, bed width / 2); the runner places them with
// set_pose before the first step.
// carve (optional): given a frame of the file's spheres, a predicate drop(x, y, z, r); the spheres it
// drops are deleted before the run (the hammer's insertion hole; LAMMPS renumbers the rest 1..n).
using GrainDrop = std::function<bool(double x, double y, double z, double r)>;
using Carve = std::function<GrainDrop(const BedFrame&)>;
std::unique_ptr<Bed> make_lammps_bed_3d(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                                        const std::string& data_file, double dt, const Carve& carve = {},
                                        const LammpsGrainLaw& law = {});

// Checkpoints (docs/checkpoints.md, "The LAMMPS engine").  The engine's restart points (Bed::restart_point,
// at the hammer's stroke boundaries) end LAMMPS's run and start a new one, writing a LAMMPS restart file
// (grains, their contact histories, the wall's and the body springs); engine_state() holds the rest (time,
// the bodies' blocks and loads, the rest damping, LAMMPS's history instance).  This makes the bed again at
// that restart point, from the file and the state: a run resumed from it goes on as the original did.
// ids: the grains' original ids by tag (2D, the BedState the original run handed over); empty: tag - 1.
std::unique_ptr<Bed> make_lammps_bed_from_restart(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                                                  const std::string& restart_file, const std::vector<double>& engine_state,
                                                  double dt, int dimension, const std::vector<std::uint32_t>& ids = {},
                                                  const LammpsGrainLaw& law = {});

}  // namespace molesim::coupling

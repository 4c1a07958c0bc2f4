#include "coupling/lammps_bed.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "granular/body_contact.hpp"
#include "granular/effect_tether_drag.hpp"
#include "granular/forces.hpp"

#ifdef MOLESIM_HAVE_LAMMPS
#include <mpi.h>
#define LAMMPS_LIB_MPI 1
#include <library.h>

#include <unistd.h>

#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <random>
#include <mutex>
#include <thread>
#endif

namespace molesim::coupling {

namespace {
std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
// a value as a user typed it, for messages (num() keeps every bit, for LAMMPS's commands)
std::string shown(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace

std::string lammps_unsupported(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                               granular::Integrator integrator, int dimension, const LammpsGrainLaw& law) {
  const std::string pre = "bed.engine = 'lammps': ";
#ifdef MOLESIM_HAVE_LAMMPS
  // the styles the engine uses (pair gran/*, fix wall/gran) come with LAMMPS's GRANULAR package
  if (!lammps_config_has_package("GRANULAR"))
    return pre + "this liblammps was built without its GRANULAR package (pair gran/hooke, fix wall/gran); allowed: 'native'";
#endif
  if (dimension == 3) {  // what the 3D body contacts (body_forces_3d) do not cover yet
    if (model.effects.rotation.enabled) return "bed.dimension = 3: effects.rotation is not built in 3D yet; allowed: off";
    for (const auto& b : bodies)
      if (b.motion == granular::BodyMotion::Free)
        return "bed.dimension = 3: penetrator.motion = 'free' (a body that turns) is not built in 3D; allowed: 'vertical'";
  }
  const granular::ContactLaw& c = model.grain;
  if (integrator != granular::Integrator::Verlet)
    return pre + "run.integrator = 'rk4' is not LAMMPS's integrator; allowed: 'verlet'";
  if (c.phase != granular::DampingPhase::Always)
    return pre + "material.damping = 'loading' has no LAMMPS gran style (their dashpot acts always, no theta(v_n)); allowed: 'always'";
  if (c.cap != granular::FrictionCap::Absolute)
    return pre + "material.friction_cap = 'compressive' is not LAMMPS's cap (mu |F_n|); allowed: 'absolute'";
  if (c.spring() && !law.pair_granular && c.frame != granular::SpringFrame::Projected)
    return pre + "material.spring_frame = 'rotating' is not gran/hooke/history's rule (it projects the spring); allowed: 'projected'";
  if (c.spring() && law.pair_granular && c.frame != granular::SpringFrame::Rotating)
    return pre + "lammps.pair = 'granular' with material.spring_frame = 'projected': pair granular's linear_history rescales its spring to its length; allowed: 'rotating'";
  if (law.pair_granular && !(c.eta_n > 0.0))
    return pre + "lammps.pair = 'granular' with material.eta_n = 0: its tangential dashpot is x_gamma_t eta_n; allowed: eta_n > 0";
  if (law.rolling_mu > 0.0 && !law.pair_granular)
    return pre + "lammps.rolling_mu = " + shown(law.rolling_mu) + " needs pair granular's rolling sds; allowed: lammps.pair = 'granular' (or rolling_mu = 0)";
  if (law.rolling_mu > 0.0 && !model.effects.rotation.enabled)
    return pre + "lammps.rolling_mu = " + shown(law.rolling_mu) + " turns the grains, which do not rotate here; allowed: effects.rotation.enabled = true";
  if (law.pair_granular && dimension == 3)
    return "bed.dimension = 3: lammps.pair = 'granular' is built in 2D only so far; allowed: 'gran'";
  if (model.bottom.kind != granular::BottomKind::Standard)
    return pre + "bed.bottom = 'absorbing' (Eq. 10) is not a LAMMPS wall; allowed: 'standard' (fix wall/gran)";
  const granular::Effects& e = model.effects;
  if (e.hertz.enabled) return pre + "effects.hertz is on; the LAMMPS engine maps the Hookean law only; allowed: off";
  if (e.cohesion.enabled) return pre + "effects.cohesion is on; not mapped to LAMMPS yet; allowed: off";
  if (e.rolling.enabled) return pre + "effects.rolling_resistance is on; not mapped to LAMMPS yet; allowed: off";
  if (e.overburden.enabled) return pre + "effects.overburden is on; not mapped to LAMMPS yet; allowed: off";
  if (e.rotation.enabled && e.rotation.inertia_factor != 0.5)
    return pre + "effects.rotation.inertia_factor = " + num(e.rotation.inertia_factor) +
           " is not fix nve/sphere's disc (I = m r^2 / 2); allowed: 0.5";
  if (dimension == 3)
    for (const auto& b : bodies)
      if (b.drag_force > 0.0 && b.motion != granular::BodyMotion::Prescribed)
        return "bed.dimension = 3: effects.tether_drag on a free penetrator is not built in 3D; allowed: off";
  return "";
}

namespace {
std::atomic<bool> g_domains{false};
}  // namespace
void set_lammps_domains(bool on) { g_domains = on; }
bool lammps_domains() { return g_domains; }

void lammps_grid(int ranks, int dimension, int& px, int& pz) {
  px = std::max(ranks, 1);
  pz = 1;
  if (dimension != 3) return;
  for (int a = 1; a * a <= ranks; ++a)  // the most nearly square px x pz = ranks, px <= pz
    if (ranks % a == 0) px = a;
  pz = ranks / px;
}

std::string lammps_domain_check(double width, double cutoff, int dimension, int ranks) {
  if (ranks <= 1) return "";
  int px = 1, pz = 1;
  lammps_grid(ranks, dimension, px, pz);
  const int most = std::max(px, pz);
  const double side = width / most;
  if (side >= cutoff) return "";
  int allowed = 1;  // the most ranks whose domains are still at least the cutoff wide
  for (int k = 2; k <= ranks; ++k) {
    int a = 1, b = 1;
    lammps_grid(k, dimension, a, b);
    if (width / std::max(a, b) >= cutoff) allowed = k;
  }
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "bed.width = %.4g m over %d MPI ranks: the LAMMPS engine cuts it into %d domain%s %.3g mm wide, "
                "narrower than the grains' neighbour cutoff 2 bed.large_radius + bed.skin = %.3g mm; allowed: at most %d rank%s for this bed",
                width, ranks, most, dimension == 3 ? "s per side" : "s", 1e3 * side, 1e3 * cutoff, allowed,
                allowed == 1 ? "" : "s");
  return buf;
}

#ifndef MOLESIM_HAVE_LAMMPS

bool lammps_available() { return false; }

namespace {
[[noreturn]] void no_lammps() {
  throw std::runtime_error("bed.engine = 'lammps': this molesim was built without LAMMPS (CMake did not find liblammps-dev)");
}
}  // namespace

std::unique_ptr<Bed> make_lammps_bed(const granular::BedModel&, const std::vector<granular::Body>&,
                                     const granular::BedState&, double, const LammpsGrainLaw&) {
  no_lammps();
}
Bed3DReport build_lammps_bed_3d(const granular::BedModel&, const Bed3DSpec&, const std::string&) { no_lammps(); }
std::unique_ptr<Bed> make_lammps_bed_3d(const granular::BedModel&, const std::vector<granular::Body>&,
                                        const std::string&, double, const Carve&, const LammpsGrainLaw&) {
  no_lammps();
}
std::unique_ptr<Bed> make_lammps_bed_from_restart(const granular::BedModel&, const std::vector<granular::Body>&,
                                                  const std::string&, const std::vector<double>&, double, int,
                                                  const std::vector<std::uint32_t>&, const LammpsGrainLaw&) {
  no_lammps();
}

#else

bool lammps_available() { return true; }

namespace {

using granular::BX;
using granular::BY;
using granular::BTH;
using granular::BVX;
using granular::BVY;
using granular::BW;

// MPI for LAMMPS when molesim itself was not started under mpirun (app/main.cpp): initialised once,
// MULTIPLE (each engine's worker thread calls MPI, and `hammer.compare_tips` may run several engines
// at once on threads of one process), finalised at exit.
struct MpiForLammps {
  bool ours = false;
  MpiForLammps() {
    int init = 0;
    MPI_Initialized(&init);
    if (!init) {
      int provided = 0;
      MPI_Init_thread(nullptr, nullptr, MPI_THREAD_MULTIPLE, &provided);
      ours = true;
    }
    // OpenMPI opens its topology framework lazily, at the first MPI_Cart_create, and not thread-safely:
    // two engines creating their boxes at once on two threads (the diagnosis's concurrent runs) crashed
    // in mca_topo_base_lazy_init (1 run in 3).  Once here, before any engine exists (a function-local
    // static: initialised once, thread-safely).
    int dims[3] = {1, 1, 1}, periods[3] = {0, 0, 0};
    MPI_Comm cart = MPI_COMM_NULL;
    MPI_Cart_create(MPI_COMM_SELF, 3, dims, periods, 0, &cart);
    if (cart != MPI_COMM_NULL) MPI_Comm_free(&cart);
  }
  ~MpiForLammps() {
    int fin = 0;
    MPI_Finalized(&fin);
    if (ours && !fin) MPI_Finalize();
  }
};
void ensure_mpi() { static MpiForLammps m; }

struct BodyDyn {  // the native engine's body block (granular/state.hpp) and its last force
  double q[granular::kBodyBlock] = {};
  double fx = 0.0, fy = 0.0, tq = 0.0;  // grain load of the last force evaluation
  double power = 0.0;                  // its power on the body, F . v + tq W (at the evaluation's v)
  double mean_fx = 0.0, mean_fy = 0.0; // step average of the last step
  double drag_x = 0.0, drag_y = 0.0;   // tether drag at the last force evaluation (free bodies)
  // body-frame box of the body's outline (m), for the contact test's quick rejection
  double bx0 = 0.0, bx1 = 0.0, by0 = 0.0, by1 = 0.0;
};

class LammpsBed final : public Bed {
 public:
  LammpsBed(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
            const granular::BedState& bed, double dt, const LammpsGrainLaw& law);
  // 3D: the spheres of a LAMMPS data file (build_lammps_bed_3d); bodies are vertical bodies of
  // revolution about the vertical axis through (pose.x, bed.width / 2)
  LammpsBed(const granular::BedModel& model, const std::vector<granular::Body>& bodies, const std::string& data_file,
            double dt, const Carve& carve, const LammpsGrainLaw& law);
  ~LammpsBed() override;
  LammpsBed(const LammpsBed&) = delete;
  LammpsBed& operator=(const LammpsBed&) = delete;

  double dt() const override { return dt_; }
  double time() const override { return t_; }
  BodyPose pose(std::size_t b) const override {
    const double* q = dyn_[b].q;
    return {q[BX], q[BY], q[BTH], q[BVX], q[BVY], q[BW]};
  }
  void set_pose(std::size_t b, const BodyPose& p) override {
    double* q = dyn_[b].q;
    q[BX] = p.x;
    q[BY] = p.y;
    q[BTH] = p.theta;
    q[BVX] = p.vx;
    q[BVY] = p.vy;
    q[BW] = p.omega;
  }
  void step() override;
  BodyLoad load(std::size_t b) const override {
    const BodyDyn& d = dyn_[b];
    return {d.mean_fx, d.mean_fy, d.q[granular::BIX], d.q[granular::BIY], d.q[granular::BWORK]};
  }
  double grain_kinetic_energy() const override;
  void set_velocity_damping(double gamma) override { damping_ = gamma; }
  BedFrame frame(std::size_t body) const override;
  granular::StageTimes stage_times() const override { return times_; }
  void restart_point(const std::string& restart_file) override;
  void set_ids(const std::vector<std::uint32_t>& ids) {  // the grains' original ids, by tag (2D)
    if (ids.size() + 1 == id_of_tag_.size()) std::copy(ids.begin(), ids.end(), id_of_tag_.begin() + 1);
  }
  std::vector<double> engine_state() const override;
  void set_engine_state(const std::vector<double>& s) override;
  // A bed resumed from a restart file written at a restart point (make_lammps_bed_from_restart).
  struct FromRestart {};
  LammpsBed(const granular::BedModel& model, const std::vector<granular::Body>& bodies, const std::string& restart_file,
            double dt, int dim, const LammpsGrainLaw& law, FromRestart);

 private:
  void finish_setup();  // fixes, the callback, the bodies' geometry
  void start();         // the worker's run, up to the forces at t0
  void run_worker();
  static void callback(void* self, int64_t step, int nlocal, int* tags, double** x, double** fext);
  void body_forces(int nlocal, const int* tags, double** x, double** fext, double dts);
  void body_forces_3d(int nlocal, const int* tags, double** x, double** fext, double dts);
  void hand_over_and_wait();  // worker side: give the turn to molesim, wait for it back
  void resume_lammps();       // main side: give the turn to LAMMPS, wait for the next pause
  // LAMMPS's per-atom arrays now (valid while it is paused), and the full-step velocity of local atom
  // i from them (LAMMPS is paused before its second half kick)
  struct Atoms {
    int nlocal;
    double **x, **v, **f, **fe, **omega, **torque;
    double *radius, *rmass;
    int* tag;
  };
  Atoms atoms() const;
  void full_velocity(const Atoms& a, int i, double* v, double& om) const;  // v: 3 components
  // the native engine's v <- fac (v_half + dt/2 a) after the kick, done before LAMMPS's kick:
  // v_half <- fac v_half + (fac - 1) dt/2 a, so that LAMMPS's kick then lands on fac (v_half + dt/2 a)
  void damp_grains(double fac);

  // the tether drag of the free bodies at their velocity of the last force evaluation (as the native
  // engine's Simulation::body_derivatives; granular/effect_tether_drag.hpp)
  void update_drag();

  granular::BedModel model_;
  LammpsGrainLaw law_;
  std::vector<granular::Body> bodies_;
  std::vector<std::vector<granular::EdgeGeom>> edges_;
  std::vector<BodyDyn> dyn_;
  std::vector<std::uint32_t> id_of_tag_;  // LAMMPS tag -> the disc's original id (tags 1..n)
  // The spring law's body springs: per-atom properties of LAMMPS (fix property/atom), one per body and
  // component, so that a grain carries its spring when it moves to another rank's domain (and through
  // LAMMPS's spatial sorts); xi_name(b, a) is its name.
  std::string xi_name(std::size_t b, int a) const { return "d_molesim_xi_" + std::to_string(b) + "_" + std::to_string(a); }
  double* xi_array(std::size_t b, int a) const { return static_cast<double*>(lammps_extract_atom(h_, xi_name(b, a).c_str())); }
  // the bodies' loads summed over the ranks (domain decomposition): partial sums gathered and added
  // in rank order, so that every rank holds the same bits
  void sum_over_ranks(double* v, int n) const;
  BedFrame gathered_frame(bool full_state) const;  // every rank's grains, on every rank, by tag
  double dt_ = 0.0, t_ = 0.0, r_max_ = 0.0;
  double damping_ = 0.0;  // 1/s, set_velocity_damping
  int dim_ = 2;
  bool started_ = false;
  void* h_ = nullptr;
  std::string log_;  // LAMMPS's log file (open_lammps)
  MPI_Comm comm_ = MPI_COMM_SELF;  // LAMMPS's ranks: MPI_COMM_WORLD with lammps_domains()
  int nranks_ = 1;
  mutable std::vector<double> gather_;  // sum_over_ranks's scratch
  // stage_times(): written by the worker in the callback and by step(), read by the main thread while
  // LAMMPS is paused (the hand-over's mutex orders them)
  granular::StageTimes times_{};
  std::chrono::steady_clock::time_point lammps_from_{};  // when LAMMPS last got the turn back

  // strict alternation between this (main) thread and LAMMPS's worker thread
  std::thread worker_;
  std::mutex m_;
  std::condition_variable cv_;
  bool lammps_turn_ = false, paused_ = false, finished_ = false, stop_ = false;
  long calls_ = 0;
  // restart points: the worker ends its run at this step's end, writes restart_file_ (if any) and
  // starts a new run; in_setup_: the next callback is a run's set-up (no spring advance, and LAMMPS's
  // velocities are then full-step ones)
  bool restart_ = false, in_setup_ = true, at_setup_ = false;
  std::string restart_file_;
};


// LAMMPS's log of each open instance, in the temporary directory.  LAMMPS as Debian builds it has no
// exceptions: an error in a command ends the process (exit 1) with the message on its screen and log
// only.  The screen is off (LAMMPS's chatter is not molesim's output), so an exit handler prints the
// log's ERROR lines to stderr; a closed instance's log is removed.
std::mutex log_m;
std::vector<std::string>& open_logs() {
  static std::vector<std::string> logs;
  return logs;
}
void print_lammps_errors() {
  std::lock_guard<std::mutex> lk(log_m);
  for (const auto& f : open_logs()) {
    std::FILE* in = std::fopen(f.c_str(), "r");
    if (!in) continue;
    char line[1024];
    while (std::fgets(line, sizeof line, in))
      if (std::strncmp(line, "ERROR", 5) == 0) std::fprintf(stderr, "molesim: error: LAMMPS engine: %s", line);
    std::fclose(in);
    std::remove(f.c_str());
  }
}

// The processors command of the domain grid (lammps_grid): before the box is created.
std::string processors_command(MPI_Comm comm, int dim) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  int px = 1, pz = 1;
  lammps_grid(size, dim, px, pz);
  return "processors " + std::to_string(px) + " 1 " + std::to_string(pz) + "\n";
}

void* open_lammps(std::string& log, MPI_Comm& comm) {
  ensure_mpi();
  comm = lammps_domains() ? MPI_COMM_WORLD : MPI_COMM_SELF;
  static std::atomic<long> count{0};
  static const bool registered = std::atexit(print_lammps_errors) == 0;
  (void)registered;
  log = (std::filesystem::temp_directory_path() / ("molesim-lammps-" + std::to_string(::getpid()) + "-" +
                                                  std::to_string(count++) + ".log")).string();
  {
    std::lock_guard<std::mutex> lk(log_m);
    open_logs().push_back(log);
  }
  char a0[] = "molesim", a1[] = "-screen", a2[] = "none", a3[] = "-log", a5[] = "-nocite";
  std::vector<char> a4(log.begin(), log.end());
  a4.push_back('\0');
  char* argv[] = {a0, a1, a2, a3, a4.data(), a5, nullptr};
  // one rank per molesim process (its own bed), or all the ranks of the job on one bed (lammps_domains)
  void* h = lammps_open(6, argv, comm, nullptr);
  if (!h) throw std::runtime_error("bed.engine = 'lammps': liblammps did not start");
  return h;
}

void close_lammps(void* h, const std::string& log) {
  lammps_close(h);
  std::lock_guard<std::mutex> lk(log_m);
  auto& logs = open_logs();
  logs.erase(std::remove(logs.begin(), logs.end(), log), logs.end());
  std::remove(log.c_str());
}

// Eq. 3/4 as LAMMPS's Hookean gran styles (bench/compare_lammps.py has the term-by-term conversion):
// kn = k, kt = kt_factor k (spring law), gamma_n = eta_n, gamma_t = eta_t, xmu = mu, dampflag 1
std::string gran_style(const granular::ContactLaw& c) { return c.spring() ? "hooke/history" : "hooke"; }
std::string gran_law(const granular::ContactLaw& c, double k) {
  return num(k) + " " + num(c.spring() ? c.kt_factor * k : 0.0) + " " + num(c.eta_n) + " " + num(c.eta_t) + " " +
         num(c.mu) + " 1";
}

// The same law as LAMMPS's own pair granular model (LammpsGrainLaw), with its rolling resistance;
// mean_r, mean_m: the grains' mean radius and mass (the rolling dashpot of the mean pair).
std::string granular_pair(const granular::ContactLaw& c, const LammpsGrainLaw& law, double mean_r, double mean_m) {
  std::ostringstream s;
  const double xgt = c.eta_t / c.eta_n;
  s << "pair_style granular\npair_coeff * * hooke " << num(c.k) << " " << num(c.eta_n) << " damping mass_velocity tangential ";
  if (c.spring()) s << "linear_history " << num(c.kt_factor * c.k) << " " << num(xgt) << " " << num(c.mu);
  else s << "linear_nohistory " << num(xgt) << " " << num(c.mu);
  if (law.rolling_mu > 0.0) {
    // the rolling mode of two mean grains: xi_r = R_eff theta, torque R_eff^2 k_roll theta on the relative
    // inertia I_rel = (m r^2 / 2) / 2; critically damped at zeta = 1
    const double k_roll = law.rolling_k_factor * c.k, r_eff = 0.5 * mean_r, i_rel = 0.25 * mean_m * mean_r * mean_r;
    const double gamma_roll = 2.0 * law.rolling_damping * std::sqrt(k_roll * i_rel) / r_eff;
    s << " rolling sds " << num(k_roll) << " " << num(gamma_roll) << " " << num(law.rolling_mu);
  }
  s << "\n";
  return s.str();
}

// The interaction of the grains: the pair style, the wall, gravity, the integrator (dimension 2 or 3).
std::string grain_commands(const granular::BedModel& model, double dt, int dim, const LammpsGrainLaw& law = {},
                           double mean_r = 0.0, double mean_m = 0.0) {
  const granular::ContactLaw& c = model.grain;
  const std::string style = gran_style(c);
  const bool rot = model.effects.rotation.enabled;
  std::ostringstream s;
  s << "neighbor " << num(model.skin) << " bin\nneigh_modify delay 0 every 1 check yes\n";
  if (law.pair_granular) s << granular_pair(c, law, mean_r, mean_m);
  else s << "pair_style gran/" << style << " " << gran_law(c, c.k) << "\npair_coeff * *\n";
  s
    << "timestep " << num(dt) << "\n"
    << "fix molesim_floor all wall/gran " << style << " " << gran_law(c, c.k * model.bottom.k_factor) << " yplane "
    << num(model.bottom.y) << " NULL\n";
  // (the caller adds molesim's bodies here: post_force runs in definition order, so the callback sees
  // the grain forces without gravity, the contact forces a frame reports)
  s << "@BODIES@"
    << "fix molesim_gravity all gravity " << num(model.gravity) << " vector 0 -1 0\n"
    << (rot ? (dim == 2 ? "fix molesim_nve all nve/sphere disc\n" : "fix molesim_nve all nve/sphere\n") : "fix molesim_nve all nve\n")
    << (dim == 2 ? "fix molesim_2d all enforce2d\n" : "")
    << "thermo 0\n";
  return s.str();
}

std::string with_bodies(std::string cmds, const std::string& bodies) {
  const auto k = cmds.find("@BODIES@");
  return cmds.replace(k, 8, bodies);
}

LammpsBed::LammpsBed(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                     const granular::BedState& bed, double dt, const LammpsGrainLaw& law)
    : model_(model), law_(law), bodies_(bodies), dt_(dt), t_(bed.t) {
  const std::size_t n = bed.n;
  if (n == 0) throw std::runtime_error("bed.engine = 'lammps': the bed has no grains");
  h_ = open_lammps(log_, comm_);
  MPI_Comm_size(comm_, &nranks_);
  double ymin = 1e300, ymax = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    ymin = std::min(ymin, bed.y()[i] - bed.r[i]);
    ymax = std::max(ymax, bed.y()[i] + bed.r[i]);
    r_max_ = std::max(r_max_, bed.r[i]);
  }
  std::ostringstream in;
  in << "units si\ndimension 2\natom_style sphere\natom_modify map array\n"
     << "boundary p m p\n"  // periodic sides; the height follows the grains (nothing is lost upwards)
     << "newton off\ncomm_modify vel yes\n" << processors_command(comm_, 2)
     << "region box block 0 " << num(model.width) << " " << num(std::min(model.bottom.y, ymin) - 2.0 * r_max_) << " "
     << num(ymax + 0.05) << " -0.5 0.5\n"
     << "create_box 1 box\n";
  lammps_commands_string(h_, in.str().c_str());

  std::vector<int> tag(n), type(n, 1);
  std::vector<double> x(3 * n, 0.0), v(3 * n, 0.0);
  id_of_tag_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    tag[i] = static_cast<int>(i + 1);
    id_of_tag_[i + 1] = bed.id[i];
    x[3 * i] = bed.x()[i] - model.width * std::floor(bed.x()[i] / model.width);  // into [0, W)
    x[3 * i + 1] = bed.y()[i];
    v[3 * i] = bed.vx()[i];
    v[3 * i + 1] = bed.vy()[i];
  }
  const int made = lammps_create_atoms(h_, static_cast<int>(n), tag.data(), type.data(), x.data(), v.data(), nullptr, 0);
  if (made != static_cast<int>(n)) {
    close_lammps(h_, log_);
    throw std::runtime_error("bed.engine = 'lammps': LAMMPS took " + std::to_string(made) + " of " + std::to_string(n) + " grains");
  }
  std::vector<double> r(bed.r.begin(), bed.r.end()), m(bed.m.begin(), bed.m.end());
  char radius[] = "radius", rmass[] = "rmass", omega[] = "omega";
  lammps_scatter_atoms(h_, radius, 1, 1, r.data());
  lammps_scatter_atoms(h_, rmass, 1, 1, m.data());
  if (model.effects.rotation.enabled) {
    std::vector<double> w(3 * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) w[3 * i + 2] = bed.w()[i];
    lammps_scatter_atoms(h_, omega, 1, 3, w.data());
  }
  finish_setup();
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const double* bq = bed.body(b);
    std::copy(bq, bq + granular::kBodyBlock, dyn_[b].q);  // pose, velocity and the accumulators
  }
  start();
}

LammpsBed::LammpsBed(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                     const std::string& data_file, double dt, const Carve& carve, const LammpsGrainLaw& law)
    : model_(model), law_(law), bodies_(bodies), dt_(dt), dim_(3) {
  h_ = open_lammps(log_, comm_);
  MPI_Comm_size(comm_, &nranks_);
  const std::string in = "units si\ndimension 3\natom_style sphere\natom_modify map array\nboundary p m p\n"
                         "newton off\ncomm_modify vel yes\n" + processors_command(comm_, 3) + "read_data " + data_file + "\n";
  lammps_commands_string(h_, in.c_str());
  if (carve) {  // the spheres the runner's predicate drops, deleted (the rest renumbered 1..n)
    const std::size_t n0 = static_cast<std::size_t>(lammps_get_natoms(h_));
    id_of_tag_.assign(n0 + 1, 0);
    for (std::size_t t = 1; t <= n0; ++t) id_of_tag_[t] = static_cast<std::uint32_t>(t - 1);
    const BedFrame fr = gathered_frame(false);
    const GrainDrop drop = carve(fr);
    std::ostringstream ids;
    bool any = false;
    for (std::size_t i = 0; i < fr.x.size(); ++i)
      if (drop(fr.x[i], fr.y[i], fr.z[i], fr.r[i])) {
        ids << ' ' << fr.id[i] + 1;
        any = true;
      }
    if (any)
      lammps_commands_string(h_, ("group molesim_cut id" + ids.str() + "\ndelete_atoms group molesim_cut compress yes\n"
                                  "group molesim_cut delete\n").c_str());
  }
  const std::size_t n = static_cast<std::size_t>(lammps_get_natoms(h_));
  if (n == 0) {
    close_lammps(h_, log_);
    throw std::runtime_error("bed.engine = 'lammps': " + data_file + " holds no grains");
  }
  id_of_tag_.assign(n + 1, 0);
  for (std::size_t t = 1; t <= n; ++t) id_of_tag_[t] = static_cast<std::uint32_t>(t - 1);
  {
    const int nlocal = *static_cast<int*>(lammps_extract_global(h_, "nlocal"));
    const auto* radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
    for (int i = 0; i < nlocal; ++i) r_max_ = std::max(r_max_, radius[i]);
    MPI_Allreduce(MPI_IN_PLACE, &r_max_, 1, MPI_DOUBLE, MPI_MAX, comm_);  // exact: a max
  }
  finish_setup();
  // the bodies start at rest at the origin: the runner places them (set_pose) before the first step,
  // and LAMMPS's run (whose set-up evaluates the forces at t0) starts with that first step
}

// LAMMPS names the contact-history fix of a gran/*/history pair style after a process-wide count of
// those pair styles (NEIGH_HISTORY_HH<k>), and a restart file's histories go back only to a fix of the
// same name.  history_instance: the k of this instance's fix (-1: none yet).  align_history_instance:
// makes throwaway pair styles until the next one this process creates gets number `want`.
int history_instance(void* h) {
  const int n = lammps_id_count(h, "fix");
  for (int i = 0; i < n; ++i) {
    char name[256];
    if (!lammps_id_name(h, "fix", i, name, sizeof name)) continue;
    if (std::strncmp(name, "NEIGH_HISTORY_HH", 16) == 0) return std::atoi(name + 16);
  }
  return -1;
}
void align_history_instance(int want) {
  for (int guard = 0; want > 0 && guard <= want; ++guard) {
    std::string log;
    MPI_Comm self = MPI_COMM_SELF;
    const bool domains = lammps_domains();
    set_lammps_domains(false);  // a throwaway of this process only (every rank makes the same ones)
    void* h = open_lammps(log, self);
    set_lammps_domains(domains);
    lammps_commands_string(h, "units si\natom_style sphere\nnewton off\ncomm_modify vel yes\nregion b block 0 1 0 1 0 1\ncreate_box 1 b\n"
                              "pair_style gran/hooke/history 1 1 1 1 1 1\npair_coeff * *\nthermo 0\nrun 0 post no\n");
    const int k = history_instance(h);
    close_lammps(h, log);
    if (k + 1 == want) return;
    if (k + 1 > want || k < 0)
      throw std::runtime_error("bed.engine = 'lammps': cannot resume this checkpoint in this process (its contact histories belong to LAMMPS's pair instance " +
                               std::to_string(want) + ", this process is past it)");
  }
}

LammpsBed::LammpsBed(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                     const std::string& restart_file, double dt, int dim, const LammpsGrainLaw& law, FromRestart)
    : model_(model), law_(law), bodies_(bodies), dt_(dt), dim_(dim) {
  h_ = open_lammps(log_, comm_);
  MPI_Comm_size(comm_, &nranks_);
  // read_restart restores the box, the atoms with their per-atom data, the pair style with its
  // coefficients and the time step; the fixes (with the same IDs: the wall's and the body springs'
  // per-atom histories go back to them), neighbour and communication settings are given again
  const std::string in = "atom_modify map array\n" + processors_command(comm_, dim) + "read_restart " + restart_file +
                         // newton is not taken from the restart: without it the pair sums run in another order
                         "\nnewton off\ncomm_modify vel yes\n";
  lammps_commands_string(h_, in.c_str());
  const std::size_t n = static_cast<std::size_t>(lammps_get_natoms(h_));
  if (n == 0) {
    close_lammps(h_, log_);
    throw std::runtime_error("bed.engine = 'lammps': the restart file " + restart_file + " holds no grains");
  }
  id_of_tag_.assign(n + 1, 0);
  for (std::size_t t = 1; t <= n; ++t) id_of_tag_[t] = static_cast<std::uint32_t>(t - 1);
  {
    const int nlocal = *static_cast<int*>(lammps_extract_global(h_, "nlocal"));
    const auto* radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
    for (int i = 0; i < nlocal; ++i) r_max_ = std::max(r_max_, radius[i]);
    MPI_Allreduce(MPI_IN_PLACE, &r_max_, 1, MPI_DOUBLE, MPI_MAX, comm_);
  }
  finish_setup();
}

void LammpsBed::finish_setup() {
  const std::string bodies = "fix molesim_bodies all external pf/callback 1 1\n";
  double mean_r = 0.0, mean_m = 0.0;  // the grains' mean radius and mass (pair granular's rolling dashpot)
  if (law_.pair_granular) {
    const int nlocal = *static_cast<int*>(lammps_extract_global(h_, "nlocal"));
    const auto* radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
    const auto* rmass = static_cast<double*>(lammps_extract_atom(h_, "rmass"));
    double sum[3] = {0.0, 0.0, static_cast<double>(nlocal)};
    for (int i = 0; i < nlocal; ++i) {
      sum[0] += radius[i];
      sum[1] += rmass[i];
    }
    MPI_Allreduce(MPI_IN_PLACE, sum, 3, MPI_DOUBLE, MPI_SUM, comm_);
    mean_r = sum[0] / std::max(1.0, sum[2]);
    mean_m = sum[1] / std::max(1.0, sum[2]);
  }
  std::string cmds = with_bodies(grain_commands(model_, dt_, dim_, law_, mean_r, mean_m), bodies);
  // the worker's run ends when molesim sets the fix's scalar to 1 (the destructor)
  cmds += "variable molesim_stop equal f_molesim_bodies\nfix molesim_halt all halt 1 v_molesim_stop > 0.5 error continue\n";
  if (model_.grain.spring() && !bodies_.empty()) {  // the body springs travel with their grains
    std::string names;
    for (std::size_t b = 0; b < bodies_.size(); ++b)
      for (int a = 0; a < (dim_ == 3 ? 3 : 1); ++a) {
        names += ' ';
        names += xi_name(b, a);
      }
    cmds += "fix molesim_xi all property/atom" + names + " ghost no\n";
  }
  lammps_commands_string(h_, cmds.c_str());
  lammps_set_fix_external_callback(h_, "molesim_bodies", &LammpsBed::callback, this);
  lammps_fix_external_set_energy_global(h_, "molesim_bodies", 0.0);
  // the bodies: edges and outline boxes once
  dyn_.assign(bodies_.size(), BodyDyn{});
  edges_.resize(bodies_.size());
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    granular::body_edges(bodies_[b], edges_[b]);
    BodyDyn& d = dyn_[b];
    if (bodies_[b].vertices.empty()) {
      d.bx0 = d.by0 = -bodies_[b].circle_radius;
      d.bx1 = d.by1 = bodies_[b].circle_radius;
    } else {
      d.bx0 = d.by0 = 1e300;
      d.bx1 = d.by1 = -1e300;
      for (const auto& p : bodies_[b].vertices) {
        d.bx0 = std::min(d.bx0, p.x);
        d.bx1 = std::max(d.bx1, p.x);
        d.by0 = std::min(d.by0, p.y);
        d.by1 = std::max(d.by1, p.y);
      }
    }
  }
}

void LammpsBed::start() {
  // start LAMMPS's one run; its set-up evaluates the forces at t0 (the first callback) and pauses
  worker_ = std::thread([this] { run_worker(); });
  bool ended;
  {
    std::unique_lock<std::mutex> lk(m_);
    cv_.wait(lk, [this] { return paused_ || finished_; });
    ended = finished_;
  }
  if (ended) {
    worker_.join();
    close_lammps(h_, log_);
    h_ = nullptr;
    throw std::runtime_error("bed.engine = 'lammps': LAMMPS ended its run at the start");
  }
  started_ = true;
  update_drag();  // at the bodies' velocities at t0
}

void LammpsBed::update_drag() {
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const granular::Body& body = bodies_[b];
    BodyDyn& d = dyn_[b];
    d.drag_x = d.drag_y = 0.0;
    if (!(body.drag_force > 0.0) || body.motion == granular::BodyMotion::Prescribed) continue;
    const double* q = d.q;
    const granular::Vec2 f = granular::tether_drag(body.drag_force, body.drag_vreg,
                                                   body.motion == granular::BodyMotion::Vertical ? 0.0 : q[BVX], q[BVY]);
    d.drag_x = f.x;
    d.drag_y = f.y;
  }
}

void LammpsBed::run_worker() {
  {
    std::unique_lock<std::mutex> lk(m_);
    lammps_turn_ = true;
  }
  for (;;) {
    in_setup_ = true;
    lammps_command(h_, "run 2000000000 post no");
    std::string file;
    {
      std::lock_guard<std::mutex> lk(m_);
      if (stop_ || !restart_) break;
      file = restart_file_;
    }
    // a restart point: the run ended at the end of a whole step (fix halt); the next run starts here.
    // The file is written at every restart point, to /dev/null when no checkpoint is due, because
    // write_restart itself re-sorts and re-wraps the atoms (an exchange): every restart point must
    // leave the same state whether a checkpoint is written or not
    lammps_fix_external_set_energy_global(h_, "molesim_bodies", 0.0);
    lammps_command(h_, ("write_restart " + (file.empty() ? std::string("/dev/null") : file)).c_str());
    std::lock_guard<std::mutex> lk(m_);
    restart_ = false;
  }
  std::lock_guard<std::mutex> lk(m_);
  finished_ = true;
  cv_.notify_all();
}

// Between two steps (LAMMPS paused in a step's callback): that step ends (its second half kick), the
// run ends, the restart file is written, and a new run's set-up evaluates every force again (with the
// full-step velocities, fresh neighbour lists, the springs not advanced) and pauses in its callback.
// A run resumed from the file starts with the same set-up.  Collective under lammps_domains().
void LammpsBed::restart_point(const std::string& file) {
  if (!started_) {  // nothing runs yet: the first step's set-up is this restart point
    lammps_command(h_, ("write_restart " + (file.empty() ? std::string("/dev/null") : file)).c_str());
    return;
  }
  {
    std::unique_lock<std::mutex> lk(m_);
    restart_ = true;
    restart_file_ = file;
  }
  resume_lammps();
  at_setup_ = true;
}

// t, damping, LAMMPS's history instance (align_history_instance), the rank count, and per body its block (pose, velocity, impulse and work accumulators) and its last loads
std::vector<double> LammpsBed::engine_state() const {
  std::vector<double> s = {t_, damping_, static_cast<double>(history_instance(h_)), static_cast<double>(nranks_)};
  for (const BodyDyn& d : dyn_) {
    s.insert(s.end(), d.q, d.q + granular::kBodyBlock);
    s.insert(s.end(), {d.fx, d.fy, d.tq, d.power, d.mean_fx, d.mean_fy});
  }
  return s;
}

void LammpsBed::set_engine_state(const std::vector<double>& s) {
  const std::size_t per = granular::kBodyBlock + 6;
  if (s.size() != 4 + per * dyn_.size())
    throw std::runtime_error("bed.engine = 'lammps': a checkpoint's engine state has " + std::to_string(s.size()) +
                             " values, this run needs " + std::to_string(4 + per * dyn_.size()));
  t_ = s[0];
  damping_ = s[1];
  for (std::size_t b = 0; b < dyn_.size(); ++b) {
    const double* e = &s[4 + b * per];
    BodyDyn& d = dyn_[b];
    std::copy(e, e + granular::kBodyBlock, d.q);
    e += granular::kBodyBlock;
    d.fx = e[0];
    d.fy = e[1];
    d.tq = e[2];
    d.power = e[3];
    d.mean_fx = e[4];
    d.mean_fy = e[5];
  }
}

LammpsBed::~LammpsBed() {
  if (worker_.joinable()) {
    {
      std::lock_guard<std::mutex> lk(m_);
      stop_ = true;
      lammps_turn_ = true;
      paused_ = false;
    }
    cv_.notify_all();
    worker_.join();
  }
  if (h_) close_lammps(h_, log_);
}

void LammpsBed::hand_over_and_wait() {
  std::unique_lock<std::mutex> lk(m_);
  paused_ = true;
  lammps_turn_ = false;
  cv_.notify_all();
  cv_.wait(lk, [this] { return lammps_turn_; });
}

void LammpsBed::resume_lammps() {
  std::unique_lock<std::mutex> lk(m_);
  paused_ = false;
  lammps_turn_ = true;
  cv_.notify_all();
  cv_.wait(lk, [this] { return paused_ || finished_; });
  if (finished_) throw std::runtime_error("bed.engine = 'lammps': LAMMPS ended its run unexpectedly at t = " + num(t_));
}

void LammpsBed::callback(void* self, int64_t, int nlocal, int* tags, double** x, double** fext) {
  auto* me = static_cast<LammpsBed*>(self);
  if (me->stop_) {  // the destructor: no more forces, end the run at this step's end
    for (int i = 0; i < nlocal; ++i) fext[i][0] = fext[i][1] = fext[i][2] = 0.0;
    lammps_fix_external_set_energy_global(me->h_, "molesim_bodies", 1.0);
    return;
  }
  using clk = std::chrono::steady_clock;
  const auto t_in = clk::now();
  if (me->calls_ > 0) me->times_.pairs += std::chrono::duration<double>(t_in - me->lammps_from_).count();
  // a run's first call is its set-up (the forces at t0): the springs do not advance, as LAMMPS's own
  // pair history does not in a set-up
  const double dts = me->in_setup_ ? 0.0 : me->dt_;
  me->in_setup_ = false;
  if (me->dim_ == 3)
    me->body_forces_3d(nlocal, tags, x, fext, dts);
  else
    me->body_forces(nlocal, tags, x, fext, dts);
  ++me->calls_;
  me->times_.walls_bodies += std::chrono::duration<double>(clk::now() - t_in).count();
  me->hand_over_and_wait();
  me->lammps_from_ = clk::now();
  if (me->stop_ || me->restart_) lammps_fix_external_set_energy_global(me->h_, "molesim_bodies", 1.0);
}

void LammpsBed::body_forces(int nlocal, const int* tags, double** x, double** fext, double dts) {
  auto** v = static_cast<double**>(lammps_extract_atom(h_, "v"));
  auto* radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
  auto* rmass = static_cast<double*>(lammps_extract_atom(h_, "rmass"));
  const granular::ContactLaw& c = model_.grain;
  const bool rot = model_.effects.rotation.enabled, sp = c.spring();
  double** omega = rot ? static_cast<double**>(lammps_extract_atom(h_, "omega")) : nullptr;
  double** torque = rot ? static_cast<double**>(lammps_extract_atom(h_, "torque")) : nullptr;
  for (int i = 0; i < nlocal; ++i) fext[i][0] = fext[i][1] = fext[i][2] = 0.0;
  (void)tags;
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const granular::Body& body = bodies_[b];
    BodyDyn& d = dyn_[b];
    const double* q = d.q;
    double* xis = sp ? xi_array(b, 0) : nullptr;
    const double cs = std::cos(q[BTH]), sn = std::sin(q[BTH]);
    const double k = body.k_factor * c.k;
    const granular::BodyKinematics bk{q[BX], q[BY], q[BW], q[BVX], q[BVY], cs, sn, k, c.kt_factor * k,
                                      body.motion == granular::BodyMotion::Prescribed ? 0.0 : 1.0 / body.mass};
    double fx = 0.0, fy = 0.0, tq = 0.0;
    double no_spring = 0.0;
    for (int i = 0; i < nlocal; ++i) {
      const double dxw = granular::wrap_dx(x[i][0] - q[BX], model_.width), dyw = x[i][1] - q[BY];
      const double px = cs * dxw + sn * dyw, py = -sn * dxw + cs * dyw, ri = radius[i];
      double& xi = sp ? xis[i] : no_spring;
      if (px < d.bx0 - ri || px > d.bx1 + ri || py < d.by0 - ri || py > d.by1 + ri) {  // cannot touch
        if (sp) xi = 0.0;
        continue;
      }
      const granular::DiscAtBody disc{dxw, dyw, v[i][0], v[i][1], rot ? omega[i][2] : 0.0, ri, 1.0 / rmass[i]};
      const granular::DiscBodyForce f = granular::disc_body_force(c, rot, body, edges_[b], bk, disc, xi, dts);
      if (!f.touching) continue;
      fext[i][0] += f.fx;
      fext[i][1] += f.fy;
      if (rot) torque[i][2] += f.tq_disc;
      fx -= f.fx;
      fy -= f.fy;
      tq += f.tq_body;
    }
    d.fx = fx;
    d.fy = fy;
    d.tq = tq;
  }
  for (std::size_t b = 0; b < bodies_.size(); ++b) {  // the whole bed's load (every rank's grains)
    BodyDyn& d = dyn_[b];
    double l[3] = {d.fx, d.fy, d.tq};
    sum_over_ranks(l, 3);
    d.fx = l[0];
    d.fy = l[1];
    d.tq = l[2];
    d.power = d.fx * d.q[BVX] + d.fy * d.q[BVY] + d.tq * d.q[BW];
  }
}

// 3D: a vertical body of revolution (its 2D outline is the meridian profile, symmetric about x = 0)
// about the axis through (X, W/2), and spheres.  A sphere at horizontal distance rho from the axis
// touches the body where the disc at (rho, y) touches the profile (granular::disc_vs_body), with the
// normal (n_rho e_rho + n_y e_y); the law is the grains' Eq. 3 with k_factor k and Eq. 4 as a vector,
// v_t the slip of the sphere relative to the body in the tangent plane, rotation off, the body does not
// turn:
//   viscous: F_t = -min(mu |F_n|, m_r eta_t |v_t|) v_t / |v_t|;
//   spring (gran/hooke/history's rule, LAMMPS's pair law for a sphere pair): xi += v_t dt, then
//     projected onto the tangent plane, xi -= (xi . n) n; F_t = -(k_t xi + m_r eta_t v_t); above the
//     cap mu |F_n|: xi = (cap/|F_t|)(xi + m_r eta_t v_t/k_t) - m_r eta_t v_t/k_t and F_t scaled to the
//     cap (zero if xi was zero); xi = 0 when the contact opens.
void LammpsBed::body_forces_3d(int nlocal, const int* tags, double** x, double** fext, double dts) {
  auto** v = static_cast<double**>(lammps_extract_atom(h_, "v"));
  auto* radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
  auto* rmass = static_cast<double*>(lammps_extract_atom(h_, "rmass"));
  const granular::ContactLaw& c = model_.grain;
  const bool sp = c.spring();
  const double W = model_.width, Z = 0.5 * W;
  (void)tags;
  for (int i = 0; i < nlocal; ++i) fext[i][0] = fext[i][1] = fext[i][2] = 0.0;
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const granular::Body& body = bodies_[b];
    BodyDyn& d = dyn_[b];
    const double* q = d.q;
    double* xis[3] = {nullptr, nullptr, nullptr};
    if (sp)
      for (int a = 0; a < 3; ++a) xis[a] = xi_array(b, a);
    const double k = body.k_factor * c.k, kt = c.kt_factor * k;
    const double inv_mb = body.motion == granular::BodyMotion::Prescribed ? 0.0 : 1.0 / body.mass;
    double fy = 0.0;
    for (int i = 0; i < nlocal; ++i) {
      const double dy = x[i][1] - q[BY], ri = radius[i];
      // the quick rejection first (most spheres are far from the body): its height band, then the
      // squared radial reach (with a margin, so that no sphere the exact test keeps is dropped); the
      // exact rho = hypot only for the few candidates left
      double dx = 0.0, dz = 0.0, rho = 0.0;
      bool near = !(dy < d.by0 - ri || dy > d.by1 + ri);
      if (near) {
        dx = granular::wrap_dx(x[i][0] - q[BX], W);
        dz = granular::wrap_dx(x[i][2] - Z, W);
        const double reach = d.bx1 + ri;
        near = dx * dx + dz * dz <= reach * reach * (1.0 + 1e-9);
        if (near) {
          rho = std::hypot(dx, dz);
          near = !(rho > reach);
        }
      }
      double xi[3] = {0.0, 0.0, 0.0};  // this grain's spring with the body (spring law)
      granular::SurfaceContact sc;
      if (near) sc = granular::disc_vs_body(body, edges_[b], rho, dy, ri);
      if (!sc.touching) {
        if (sp) xis[0][i] = xis[1][i] = xis[2][i] = 0.0;
        continue;
      }
      const double ex = rho > 0.0 ? dx / rho : 1.0, ez = rho > 0.0 ? dz / rho : 0.0;  // e_rho
      const double n[3] = {sc.nx * ex, sc.ny, sc.nx * ez};                             // body -> sphere
      const double rv[3] = {-v[i][0], q[BVY] - v[i][1], -v[i][2]};                     // body minus sphere
      const double vn = rv[0] * n[0] + rv[1] * n[1] + rv[2] * n[2];                    // approaching: loading
      const double mr = 1.0 / (1.0 / rmass[i] + inv_mb);
      const double mu = sc.edge >= 0 ? body.edge_mu[static_cast<std::size_t>(sc.edge)] : body.circle_mu;
      const double fn = granular::normal_force(c, k, mr, sc.delta, vn);
      // slip of the sphere relative to the body in the tangent plane
      const double vt[3] = {-(rv[0] - vn * n[0]), -(rv[1] - vn * n[1]), -(rv[2] - vn * n[2])};
      const double cap = mu * (c.cap == granular::FrictionCap::Absolute ? std::abs(fn) : std::max(fn, 0.0));
      double ft[3];
      if (sp) {
        for (int a = 0; a < 3; ++a) xi[a] = xis[a][i] + vt[a] * dts;
        const double shr = std::sqrt(xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
        const double xn = xi[0] * n[0] + xi[1] * n[1] + xi[2] * n[2];
        for (int a = 0; a < 3; ++a) xi[a] -= xn * n[a];
        const double damp = mr * c.eta_t;
        for (int a = 0; a < 3; ++a) ft[a] = -(kt * xi[a] + damp * vt[a]);
        const double fs = std::sqrt(ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]);
        if (fs > cap) {
          if (shr != 0.0) {
            const double s_ = cap / fs;
            for (int a = 0; a < 3; ++a) {
              xi[a] = s_ * (xi[a] + damp * vt[a] / kt) - damp * vt[a] / kt;
              ft[a] *= s_;
            }
          } else {
            ft[0] = ft[1] = ft[2] = 0.0;
          }
        }
        for (int a = 0; a < 3; ++a) xis[a][i] = xi[a];
      } else {
        const double vtm = std::sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]);
        const double ftm = std::min(cap, mr * c.eta_t * vtm);
        for (int a = 0; a < 3; ++a) ft[a] = vtm > 0.0 ? -ftm * vt[a] / vtm : 0.0;
      }
      double f[3];
      for (int a = 0; a < 3; ++a) f[a] = fn * n[a] + ft[a];
      fext[i][0] += f[0];
      fext[i][1] += f[1];
      fext[i][2] += f[2];
      fy -= f[1];
    }
    sum_over_ranks(&fy, 1);  // the whole bed's load (every rank's grains)
    d.fx = 0.0;  // the horizontal loads of a body on its axis cancel by symmetry; only the axial one acts
    d.fy = fy;
    d.tq = 0.0;
    d.power = fy * q[BVY];
  }
}

void LammpsBed::sum_over_ranks(double* v, int n) const {
  if (nranks_ == 1) return;
  gather_.resize(static_cast<std::size_t>(n) * static_cast<std::size_t>(nranks_));
  MPI_Allgather(v, n, MPI_DOUBLE, gather_.data(), n, MPI_DOUBLE, comm_);
  for (int k = 0; k < n; ++k) {
    double sum = gather_[static_cast<std::size_t>(k)];
    for (int r = 1; r < nranks_; ++r) sum += gather_[static_cast<std::size_t>(r * n + k)];
    v[k] = sum;
  }
}

// One step, in the native engine's order (granular/simulation.cpp, step_verlet): bodies kick and drift,
// the grains kick and drift and every force is evaluated at the new positions (LAMMPS, with the bodies'
// contacts in the callback), then the bodies' second half kick and the trapezoidal impulse and work.
void LammpsBed::step() {
  if (!started_) start();  // the forces at t0, with the bodies where the runner put them
  at_setup_ = false;       // (after the first resume below LAMMPS is paused inside a step again)
  const auto t_step = std::chrono::steady_clock::now();
  const double h = dt_, hh = 0.5 * dt_, g = model_.gravity;
  struct Old {
    double fx, fy, power;
  };
  std::vector<Old> old(bodies_.size());
  auto accel = [&](std::size_t b, double& ax, double& ay, double& aw) {
    const granular::Body& body = bodies_[b];
    const BodyDyn& d = dyn_[b];
    const double gb = body.gravity ? g : 0.0;
    ax = ay = aw = 0.0;
    if (body.motion == granular::BodyMotion::Vertical) {
      ay = (d.fy + d.drag_y) / body.mass - gb;
    } else if (body.motion == granular::BodyMotion::Free) {
      ax = (d.fx + d.drag_x) / body.mass;
      ay = (d.fy + d.drag_y) / body.mass - gb;
      aw = d.tq / body.inertia;
    }
  };
  auto half_kick = [&](std::size_t b) {
    double ax, ay, aw;
    accel(b, ax, ay, aw);
    double* q = dyn_[b].q;
    q[BVX] += hh * ax;
    q[BVY] += hh * ay;
    q[BW] += hh * aw;
  };
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    BodyDyn& d = dyn_[b];
    old[b] = {d.fx, d.fy, d.power};
    half_kick(b);
    double* q = d.q;
    if (bodies_[b].motion != granular::BodyMotion::Vertical) {
      q[BX] += h * q[BVX];
      q[BTH] += h * q[BW];
    }
    q[BY] += h * q[BVY];
  }
  resume_lammps();  // LAMMPS: the grains' step up to the force evaluation; the callback's body loads
  update_drag();
  if (damping_ > 0.0) damp_grains(std::exp(-damping_ * dt_));
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    BodyDyn& d = dyn_[b];
    half_kick(b);
    double* q = d.q;
    const double ix = hh * (old[b].fx + d.fx), iy = hh * (old[b].fy + d.fy);
    q[granular::BIX] += ix;
    q[granular::BIY] += iy;
    q[granular::BWORK] += hh * (old[b].power + d.power);
    d.mean_fx = ix / dt_;
    d.mean_fy = iy / dt_;
  }
  t_ += dt_;
  times_.total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_step).count();
}

LammpsBed::Atoms LammpsBed::atoms() const {
  Atoms a{};
  a.nlocal = *static_cast<int*>(lammps_extract_global(h_, "nlocal"));
  a.x = static_cast<double**>(lammps_extract_atom(h_, "x"));
  a.v = static_cast<double**>(lammps_extract_atom(h_, "v"));
  a.f = static_cast<double**>(lammps_extract_atom(h_, "f"));
  a.fe = lammps_fix_external_get_force(h_, "molesim_bodies");
  a.radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
  a.rmass = static_cast<double*>(lammps_extract_atom(h_, "rmass"));
  a.tag = static_cast<int*>(lammps_extract_atom(h_, "id"));
  if (model_.effects.rotation.enabled) {
    a.omega = static_cast<double**>(lammps_extract_atom(h_, "omega"));
    a.torque = static_cast<double**>(lammps_extract_atom(h_, "torque"));
  }
  return a;
}

void LammpsBed::full_velocity(const Atoms& a, int i, double* v, double& om) const {
  if (!started_ || at_setup_) {  // before the first step, or paused in a run's set-up: v is the state at t
    v[0] = a.v[i][0];
    v[1] = a.v[i][1];
    v[2] = a.v[i][2];
    om = a.omega ? a.omega[i][2] : 0.0;
    return;
  }
  const double hh = 0.5 * dt_;
  // paused inside the callback: f holds the pair and wall forces; the bodies' (fe) and gravity come next
  v[0] = a.v[i][0] + hh * (a.f[i][0] + a.fe[i][0]) / a.rmass[i];
  v[1] = a.v[i][1] + hh * ((a.f[i][1] + a.fe[i][1]) / a.rmass[i] - model_.gravity);
  v[2] = dim_ == 3 ? a.v[i][2] + hh * (a.f[i][2] + a.fe[i][2]) / a.rmass[i] : 0.0;
  om = a.omega ? a.omega[i][2] + hh * a.torque[i][2] / (0.5 * a.rmass[i] * a.radius[i] * a.radius[i]) : 0.0;
}

void LammpsBed::damp_grains(double fac) {
  const Atoms a = atoms();
  const double hh = 0.5 * dt_, g = model_.gravity;
  for (int i = 0; i < a.nlocal; ++i) {
    const double ax = (a.f[i][0] + a.fe[i][0]) / a.rmass[i], ay = (a.f[i][1] + a.fe[i][1]) / a.rmass[i] - g;
    a.v[i][0] = fac * a.v[i][0] + (fac - 1.0) * hh * ax;
    a.v[i][1] = fac * a.v[i][1] + (fac - 1.0) * hh * ay;
    if (dim_ == 3) a.v[i][2] = fac * a.v[i][2] + (fac - 1.0) * hh * (a.f[i][2] + a.fe[i][2]) / a.rmass[i];
    if (a.omega) {
      const double aw = a.torque[i][2] / (0.5 * a.rmass[i] * a.radius[i] * a.radius[i]);
      a.omega[i][2] = fac * a.omega[i][2] + (fac - 1.0) * hh * aw;
    }
  }
}

double LammpsBed::grain_kinetic_energy() const {
  const Atoms a = atoms();
  double e = 0.0;
  for (int i = 0; i < a.nlocal; ++i) {
    double v[3], om;
    full_velocity(a, i, v, om);
    e += 0.5 * a.rmass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 0.25 * a.rmass[i] * a.radius[i] * a.radius[i] * om * om;
  }
  for (std::size_t b = 0; b < bodies_.size(); ++b) {  // as the native engine: the free bodies too
    const granular::Body& body = bodies_[b];
    const double* q = dyn_[b].q;
    if (body.motion == granular::BodyMotion::Prescribed) continue;
    e += 0.5 * body.mass * (q[BVX] * q[BVX] + q[BVY] * q[BVY]);
    if (body.motion == granular::BodyMotion::Free) e += 0.5 * body.inertia * q[BW] * q[BW];
  }
  return e;
}

// Every rank's grains on every rank, ordered by tag (the order the bed was handed over in).  full:
// the state at t (full_velocity: LAMMPS is paused before its second half kick) and |F| of the last
// evaluation; otherwise (before the fixes exist) LAMMPS's positions and velocities as they are.
BedFrame LammpsBed::gathered_frame(bool full) const {
  constexpr int kRec = 9;  // tag, x, y, z, r, vx, vy, vz, |F|
  const int nlocal = *static_cast<int*>(lammps_extract_global(h_, "nlocal"));
  auto** x = static_cast<double**>(lammps_extract_atom(h_, "x"));
  auto** vel = static_cast<double**>(lammps_extract_atom(h_, "v"));
  auto* radius = static_cast<double*>(lammps_extract_atom(h_, "radius"));
  auto* tag = static_cast<int*>(lammps_extract_atom(h_, "id"));
  Atoms a{};
  if (full) a = atoms();
  std::vector<double> rec(static_cast<std::size_t>(nlocal) * kRec);
  for (int i = 0; i < nlocal; ++i) {
    double v[3] = {vel[i][0], vel[i][1], vel[i][2]}, om = 0.0, f = 0.0;
    if (full) {
      full_velocity(a, i, v, om);
      if (started_) f = std::hypot(a.f[i][0] + a.fe[i][0], a.f[i][1] + a.fe[i][1], dim_ == 3 ? a.f[i][2] + a.fe[i][2] : 0.0);
    }
    double* r = &rec[static_cast<std::size_t>(i) * kRec];
    r[0] = tag[i];
    r[1] = x[i][0];
    r[2] = x[i][1];
    r[3] = x[i][2];
    r[4] = radius[i];
    r[5] = v[0];
    r[6] = v[1];
    r[7] = dim_ == 3 ? v[2] : 0.0;
    r[8] = f;
  }
  if (nranks_ > 1) {  // everyone's records to everyone (frames are rare: snapshots, placement, carving)
    const int mine = nlocal * kRec;
    const auto nr = static_cast<std::size_t>(nranks_);
    std::vector<int> counts(nr), displs(nr, 0);
    MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
    for (std::size_t k = 1; k < nr; ++k) displs[k] = displs[k - 1] + counts[k - 1];
    std::vector<double> all(static_cast<std::size_t>(displs[nr - 1] + counts[nr - 1]));
    MPI_Allgatherv(rec.data(), mine, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, comm_);
    rec.swap(all);
  }
  const std::size_t nrec = rec.size() / kRec;
  std::vector<long> at(id_of_tag_.size(), -1);
  for (std::size_t k = 0; k < nrec; ++k) at[static_cast<std::size_t>(rec[k * kRec])] = static_cast<long>(k);
  BedFrame fr;
  fr.t = t_;
  for (std::size_t tg = 1; tg < at.size(); ++tg) {
    if (at[tg] < 0) continue;
    const double* r = &rec[static_cast<std::size_t>(at[tg]) * kRec];
    fr.x.push_back(r[1]);
    fr.y.push_back(r[2]);
    if (dim_ == 3) {
      fr.z.push_back(r[3]);
      fr.vz.push_back(r[7]);
    }
    fr.r.push_back(r[4]);
    fr.vx.push_back(r[5]);
    fr.vy.push_back(r[6]);
    fr.force.push_back(r[8]);
    fr.id.push_back(static_cast<int>(id_of_tag_[tg]));
  }
  return fr;
}

BedFrame LammpsBed::frame(std::size_t body) const {
  BedFrame fr = gathered_frame(true);
  const double* bq = dyn_[body].q;
  append_outline(bodies_[body], bq[BX], bq[BY], bq[BTH], fr);
  if (dim_ == 3) fr.outline_z.assign(fr.outline_x.size(), 0.5 * model_.width);
  return fr;
}

}  // namespace

std::unique_ptr<Bed> make_lammps_bed(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                                     const granular::BedState& bed, double dt, const LammpsGrainLaw& law) {
  return std::make_unique<LammpsBed>(model, bodies, bed, dt, law);
}

std::unique_ptr<Bed> make_lammps_bed_3d(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                                        const std::string& data_file, double dt, const Carve& carve, const LammpsGrainLaw& law) {
  return std::make_unique<LammpsBed>(model, bodies, data_file, dt, carve, law);
}

std::unique_ptr<Bed> make_lammps_bed_from_restart(const granular::BedModel& model, const std::vector<granular::Body>& bodies,
                                                  const std::string& restart_file, const std::vector<double>& engine_state,
                                                  double dt, int dimension, const std::vector<std::uint32_t>& ids,
                                                  const LammpsGrainLaw& law) {
  if (engine_state.size() < 4) throw std::runtime_error("bed.engine = 'lammps': a checkpoint without the engine's state");
  if (engine_state[2] >= 0.0) align_history_instance(static_cast<int>(engine_state[2]));
  auto bed = std::make_unique<LammpsBed>(model, bodies, restart_file, dt, dimension, law, LammpsBed::FromRestart{});
  bed->set_ids(ids);
  bed->set_engine_state(engine_state);
  return bed;
}

Bed3DReport build_lammps_bed_3d(const granular::BedModel& model, const Bed3DSpec& sp, const std::string& data_file) {
  const double W = model.width, rl = sp.r_large;
  const long nx = static_cast<long>(std::floor(W / (2.1 * rl)));
  if (nx < 2 || sp.particles < 1)
    throw std::runtime_error("bed.dimension = 3: bed.width = " + num(W) + " m holds fewer than 2 lattice sites of 2.1 x bed.large_radius");
  const double a = W / static_cast<double>(nx), jit = 0.2 * (a - 2.0 * rl);
  const std::size_t n = static_cast<std::size_t>(sp.particles);
  std::mt19937_64 rng(sp.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<int> tag(n), type(n, 1);
  std::vector<double> x(3 * n), v(3 * n, 0.0), r(n), m(n);
  // exactly round(large_fraction n) large spheres, at random sites
  std::vector<char> large(n, 0);
  if (sp.distribution == SizeDistribution::Bidisperse) {
    const std::size_t nl = static_cast<std::size_t>(std::llround(sp.large_fraction * static_cast<double>(n)));
    std::fill(large.begin(), large.begin() + static_cast<std::ptrdiff_t>(nl), 1);
    std::shuffle(large.begin(), large.end(), rng);
  }
  double ytop = 0.0;
  const std::size_t per_layer = static_cast<std::size_t>(nx * nx);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t layer = i / per_layer, k = i % per_layer;
    const double cx = (static_cast<double>(k % static_cast<std::size_t>(nx)) + 0.5) * a;
    const double cz = (static_cast<double>(k / static_cast<std::size_t>(nx)) + 0.5) * a;
    const double cy = model.bottom.y + 0.5 * a + static_cast<double>(layer) * a;
    x[3 * i] = cx + jit * u(rng);
    x[3 * i + 1] = cy + jit * u(rng);
    x[3 * i + 2] = cz + jit * u(rng);
    x[3 * i] -= W * std::floor(x[3 * i] / W);
    x[3 * i + 2] -= W * std::floor(x[3 * i + 2] / W);
    tag[i] = static_cast<int>(i + 1);
    r[i] = large[i] ? rl : sp.r_small;
  }
  if (sp.distribution == SizeDistribution::Uniform) {
    std::uniform_real_distribution<double> ur(sp.r_small, rl);
    for (auto& ri : r) ri = std::min(ur(rng), rl);
  } else if (sp.distribution == SizeDistribution::LogNormal) {
    std::normal_distribution<double> ln(0.5 * (std::log(sp.r_small) + std::log(rl)), sp.log_sigma);
    for (auto& ri : r) {
      do ri = std::exp(ln(rng));
      while (ri < sp.r_small || ri > rl);  // truncated; the range holds the median, so this ends
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = sp.grain_density * 4.0 / 3.0 * M_PI * r[i] * r[i] * r[i];
    ytop = std::max(ytop, x[3 * i + 1] + r[i]);
  }
  std::string log;
  MPI_Comm comm = MPI_COMM_SELF;
  void* h = open_lammps(log, comm);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::ostringstream in;
  in << "units si\ndimension 3\natom_style sphere\natom_modify map array\nboundary p m p\nnewton off\n"
     << "comm_modify vel yes\n" << processors_command(comm, 3) << "region box block 0 " << num(W) << " " << num(model.bottom.y - 2.0 * rl) << " "
     << num(ytop + 0.05) << " 0 " << num(W) << "\ncreate_box 1 box\n";
  lammps_commands_string(h, in.str().c_str());
  lammps_create_atoms(h, static_cast<int>(n), tag.data(), type.data(), x.data(), v.data(), nullptr, 0);
  char radius[] = "radius", rmass[] = "rmass";
  lammps_scatter_atoms(h, radius, 1, 1, r.data());
  lammps_scatter_atoms(h, rmass, 1, 1, m.data());
  lammps_commands_string(h, (with_bodies(grain_commands(model, sp.dt, 3), "") + "compute molesim_ke all ke\n").c_str());
  double mm = 0.0, mr = 0.0;
  for (std::size_t i = 0; i < n; ++i) { mm += m[i]; mr += r[i]; }
  mm /= static_cast<double>(n);
  mr /= static_cast<double>(n);
  Bed3DReport rep;
  rep.n = static_cast<long>(n);
  rep.threshold = sp.relax_tolerance * mm * model.gravity * mr;
  // the fall from the top layer, then chunks of 10 ms until the energy stays low over the window
  const double fall = std::sqrt(2.0 * (ytop - model.bottom.y) / std::max(model.gravity, 1e-9)) + 0.1;
  const long chunk = std::max(1L, std::lround(0.01 / sp.dt));
  long steps = std::lround(fall / sp.dt);
  lammps_command(h, ("run " + std::to_string(steps)).c_str());
  double quiet = 0.0;
  while (true) {
    const double ke = *static_cast<double*>(lammps_extract_compute(h, "molesim_ke", 0, 0)) / static_cast<double>(n);
    rep.kinetic_per_sphere = ke;
    quiet = ke < rep.threshold ? quiet + static_cast<double>(chunk) * sp.dt : 0.0;
    if (quiet >= sp.relax_window) { rep.converged = true; break; }
    if (static_cast<double>(steps) * sp.dt >= sp.relax_max_time) break;
    lammps_command(h, ("run " + std::to_string(chunk) + " pre no post no").c_str());
    steps += chunk;
  }
  rep.steps = steps;
  rep.time = static_cast<double>(steps) * sp.dt;
  const std::string tmp = data_file + ".tmp" + std::to_string(::getpid());
  lammps_command(h, ("write_data " + tmp + " nocoeff").c_str());  // rank 0 writes the whole file
  close_lammps(h, log);
  int ok = rank != 0 || std::rename(tmp.c_str(), data_file.c_str()) == 0;
  MPI_Bcast(&ok, 1, MPI_INT, 0, comm);  // also: no rank reads the file before it is there
  if (!ok) throw std::runtime_error("bed.dimension = 3: could not write " + data_file);
  return rep;
}

#endif

}  // namespace molesim::coupling

// The molesim command: parse the command line and dispatch to a command (app/app.hpp, cmd_*.cpp).
// Bad input: one line on stderr and exit code 2.
//
// Under mpirun/srun the independent runs of a command (tips, per-tip hammer runs) are spread over the
// ranks (parallel/spread.hpp, docs/parallel.md); rank 0 alone prints and writes the output.
#include <CLI/CLI.hpp>
#include <H5Cpp.h>
#include <mpi.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "app/app.hpp"
#include "io/h5.hpp"
#include "parallel/spread.hpp"
#include "runs/threads.hpp"
#include "scenarios/effects_catalog.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

namespace fs = std::filesystem;
using namespace molesim::app;
using namespace molesim::scenarios;
using namespace molesim::parallel;

namespace {

void add_common(CLI::App* c, Common& o) {
  c->add_option("scenario", o.scenario, "scenario file (TOML)")->required();
  c->add_option("--set", o.sets, "override a scenario key: --set key=value (repeatable)");
  c->add_option("--out", o.out, "output directory")->required();
  c->add_flag("--quiet,-q", o.quiet, "no progress on stderr");
  c->add_flag("--no-plot", o.no_plot, "do not write PNG plots");
}

// Launched by mpirun (OpenMPI), or srun/another PMI launcher: only then is MPI initialised, so a
// plain `molesim` starts fast and needs no launcher.  Finalised when main returns, on every path.
// MOLESIM_MPI=0 opts out (e.g. molesim started as a subprocess of a program that itself runs under
// mpirun and so inherits the launcher's variables).
bool launched_under_mpi() {
  if (const char* v = std::getenv("MOLESIM_MPI"); v && std::string(v) == "0") return false;
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

struct MpiSession {
  bool on = false;
  MpiSession(int& argc, char**& argv) {
    if (!launched_under_mpi()) return;
    int provided = 0;
    // MULTIPLE: OpenMP threads run physics and only the main thread calls MPI for the spread
    // (parallel/spread.cpp), but the LAMMPS engine's worker threads (coupling/lammps_bed.cpp) call MPI
    // too, one per engine, and `hammer.compare_tips` may run several engines at once
    MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
    on = true;
  }
  ~MpiSession() {
    if (!on) return;
    spread_barrier();  // the other ranks sleep while rank 0 writes and plots (MPI_Finalize polls)
    MPI_Finalize();
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};
}  // namespace

int main(int argc, char** argv) {
  // How long an idle OpenMP thread spins before it sleeps decides both-core throughput.  Measured on
  // this 2-core machine (bench, 15,000 discs, 2 threads, docs/performance.md): quiet, PASSIVE (no spin)
  // 19.6 M particle-steps/s, GOMP_SPINCOUNT 3e3 39.9 M, 1e4 42.0 M, 3e5 (libgomp's default) 41.4 M;
  // with six CPU hogs beside it, PASSIVE 5.2 M, 1e4 5.2 M, 3e4 2.1 M, ACTIVE 1.5 M.  A spin of 1e4
  // (a few microseconds, longer than the gaps between the regions of one step, far shorter than a
  // time slice) keeps the quiet-machine speed without the collapse of long spins on a shared machine.
  // libgomp reads the settings when it loads, so set them and re-execute once unless the user chose.
  if (!std::getenv("OMP_WAIT_POLICY") && !std::getenv("GOMP_SPINCOUNT")) {
    ::setenv("GOMP_SPINCOUNT", "10000", 1);
    // by its real path, so that ps/top (and mpirun's reports) show "molesim", not "exe"
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    ::execv(ec ? "/proc/self/exe" : self.c_str(), argv);  // on failure, just continue with the default policy
  }
  // After the re-exec (the launcher's environment survives execv), before anything else.
  MpiSession mpi(argc, argv);
  const bool root = spread_is_root();
  H5::Exception::dontPrint();  // HDF5 errors are reported once, as one line, by the handlers below
  CLI::App app{"molesim: a planetary mole penetrator in a 2D DEM granular bed"};
  app.require_subcommand(1);
  Common impact_o, tips_o, hammer_o;
  add_common(app.add_subcommand("impact", "one impact of the scenario's penetrator"), impact_o);
  add_common(app.add_subcommand("tips", "the tip study: cones and the ogive from one shared bed"), tips_o);
  add_common(app.add_subcommand("hammer", "the three-mass mole hammering itself into the bed, N strokes"), hammer_o);
  BenchOpts bench_o;
  auto* bench = app.add_subcommand("bench", "throughput of the DEM core on the paper's bed with a disc impact");
  bench->add_option("--particles", bench_o.run.particles, "discs")->check(CLI::Range(100L, 2000000L));
  bench->add_option("--steps", bench_o.run.steps, "steps to time")->check(CLI::Range(1L, 100000000L));
  bench->add_option("--threads", bench_o.run.threads, "OpenMP threads (0 = all)")->check(CLI::Range(0, 256));
  bench->add_option("--integrator", bench_o.run.integrator, "verlet or rk4")->check(CLI::IsMember({"verlet", "rk4"}));
  bench->add_option("--tile", bench_o.run.tile, "copies of the relaxed bed side by side (periodic in x): big beds without a long deposition")
      ->check(CLI::Range(1, 1000));
  bench->add_option("--out", bench_o.out, "output directory")->required();
  bench->add_option("--set", bench_o.run.sets, "override a scenario key of the bench (applied after its own settings; repeatable)");
  bench->add_flag("--quiet,-q", bench_o.quiet);
  DataOpts data_o;
  auto* exportd = app.add_subcommand("export-data", "simulation results in the measured-data layout (synthetic 'real' data)");
  exportd->add_option("--model", data_o.model, "model scenario (default: the built-in self-check model)");
  exportd->add_option("--condition", data_o.conditions, "one condition: \"key=value key=value\" (repeatable; default: three impact speeds)");
  exportd->add_option("--set", data_o.sets, "override applied to every run (e.g. a hidden effect)");
  exportd->add_option("--command", data_o.command, "impact or hammer runs")->check(CLI::IsMember({"impact", "hammer"}));
  exportd->add_option("--noise", data_o.noise, "Gaussian noise on depth (m)")->check(CLI::Range(0.0, 1.0));
  exportd->add_option("--sample-every", data_o.sample_every, "sampling interval (s)")->check(CLI::Range(1e-6, 1.0));
  exportd->add_option("--accel-noise", data_o.accel_noise,
                      "also write the casing's acceleration, each sample the mean over one sampling interval, with Gaussian noise of this size (m/s^2)")->check(CLI::Range(0.0, 1e6));
  exportd->add_option("--depth-offset", data_o.depth_offset, "a gauge zero error added to every depth (m)")->check(CLI::Range(-1.0, 1.0));
  exportd->add_option("--time-origin", data_o.time_origin, "the data's clock starts this late: sample t holds the model at t + origin (s)")->check(CLI::Range(-1.0, 1.0));
  exportd->add_option("--seed", data_o.seed, "noise seed");
  exportd->add_flag("--no-sigma", data_o.no_sigma, "do not store noise_sigma (the diagnosis then estimates it)");
  exportd->add_option("--workers", data_o.workers, "concurrent runs (0 = all cores)")->check(CLI::Range(0, 256));
  exportd->add_option("--out", data_o.out, "output .h5 file")->required();
  DiagOpts diag_o;
  auto* diag = app.add_subcommand("diagnose", "the sim-to-real gap: where, which unmodelled effect, how far it shrinks on held-out data");
  diag->add_option("--model", diag_o.model, "model scenario (default: the built-in self-check model)");
  diag->add_option("--data", diag_o.data, "measured data: .h5 (layout in docs/diagnosis.md) or a CSV manifest .toml");
  diag->add_option("--set", diag_o.sets, "override a model scenario key");
  diag->add_option("--effects", diag_o.effects, "candidate effects, comma separated (default: the whole library)");
  diag->add_option("--calibrate", diag_o.calibrate, "calibration parameters, comma separated");
  diag->add_option("--iterations", diag_o.iterations, "calibration iterations (Levenberg-Marquardt)")->check(CLI::Range(1, 100));
  diag->add_option("--ensemble", diag_o.ensemble, "beds every model prediction is averaged over (the same beds at every parameter point; docs/diagnosis.md)")->check(CLI::Range(1, 64));
  diag->add_option("--workers", diag_o.workers, "concurrent model runs (0 = all cores)")->check(CLI::Range(0, 256));
  diag->add_option("--ambiguity", diag_o.ambiguity, "ambiguous when the runner-up's held-out chi^2 (effective rows) is within this of the best's (docs/diagnosis.md, step 6)")
      ->check(CLI::Range(0.0, 1e9));
  diag->add_flag("--no-extra-conditions", diag_o.no_extra_conditions,
                 "a 'none' verdict: do not run the extra conditions that say which one would break a degeneracy (docs/diagnosis.md, step 7)");
  diag->add_flag("--bed-covariance", diag_o.bed_covariance,
                 "weigh residuals with the bed-to-bed covariance across rows (a pooled correlation by lag), not its variance alone (docs/diagnosis.md, step 1)");
  diag->add_option("--jacobian", diag_o.jacobian,
                   "Jacobians of the calibration and the refits: finite-difference (every iteration) or broyden (finite differences "
                   "once, the refits from the runs already made, secant updates: fewer runs; docs/diagnosis.md \"Cost\")")
      ->check(CLI::IsMember({"finite-difference", "broyden"}));
  diag->add_flag("--stop-at-noise", diag_o.stop_at_noise,
                 "end the calibration and each refit when the next step's predicted gain is below the noise of comparing two "
                 "ensemble means (fewer runs where a step could only sample the chaos; for hammering data: on impact data its "
                 "floor is too high; docs/diagnosis.md \"Cost\")");
  diag->add_option("--depth-offset-sigma", diag_o.depth_offset_sigma,
                   "fit a depth offset per condition with a Gaussian prior of this width (m; 0: none; docs/diagnosis.md, step 2b)")->check(CLI::Range(0.0, 1.0));
  diag->add_option("--time-origin-sigma", diag_o.time_origin_sigma,
                   "fit a time origin per condition with a Gaussian prior of this width (s; 0: none)")->check(CLI::Range(0.0, 10.0));
  diag->add_option("--out", diag_o.out, "output directory")->required();
  diag->add_flag("--selfcheck", diag_o.selfcheck, "prove the diagnosis on synthetic data with withheld effects");
  diag->add_option("--truths", diag_o.truths, "self-check: effects the hidden truths are drawn from, comma separated (default: the library)");
  diag->add_option("--cases", diag_o.cases, "self-check cases")->check(CLI::Range(1, 10000));
  diag->add_option("--case-kinds", diag_o.case_kinds,
                   "self-check: run only cases of these kinds, comma separated: null, effect, out_of_library (default: the mix; "
                   "case k keeps the truth it has in the mix)");
  diag->add_option("--seed", diag_o.seed, "self-check seed");
  diag->add_option("--twin", diag_o.twin, "self-check: reality differs from the model by another bed seed, another dt, or alternately")
      ->check(CLI::IsMember({"seed", "dt", "alternate"}));
  diag->add_option("--reality", diag_o.reality,
                   "self-check: where reality comes from: native (the model's engine: the twin) or lammps (LAMMPS's own pair granular, "
                   "another packing and size mix, k and mu off; docs/diagnosis.md)")->check(CLI::IsMember({"native", "lammps"}));
  diag->add_option("--noise", diag_o.noise, "self-check noise on depth (m)")->check(CLI::Range(0.0, 1.0));
  diag->add_flag("--quiet,-q", diag_o.quiet, "no progress on stderr");
  diag->add_flag("--no-plot", diag_o.no_plot, "do not write PNG plots");
  ExportOpts export_o;
  auto* exp = app.add_subcommand("export-bed", "write the scenario's initial bed as a LAMMPS data file or CSV");
  exp->add_option("scenario", export_o.scenario, "scenario file (TOML); or --bench");
  exp->add_flag("--bench", export_o.bench, "the bed of molesim bench (with --particles)");
  exp->add_option("--particles", export_o.particles, "discs of the bench bed")->check(CLI::Range(100L, 2000000L));
  exp->add_option("--set", export_o.sets, "override a scenario key: --set key=value (repeatable)");
  exp->add_option("--format", export_o.format, "lammps (data file, atom_style sphere, 2D) or csv")->check(CLI::IsMember({"lammps", "csv"}));
  exp->add_option("--out", export_o.out, "output file")->required();
  exp->add_option("--scenario-out", export_o.scenario_out, "also write the resolved scenario (TOML) here");
  exp->add_flag("--with-penetrator", export_o.with_penetrator, "append the scenario's disc projectile, placed as for an impact, as one more atom type (LAMMPS only)");
  exp->add_flag("--quiet,-q", export_o.quiet);
  auto* resume = app.add_subcommand("resume", "continue a killed impact/tips/hammer run from DIR's last checkpoint");
  std::string resume_dir;
  Common resume_o;
  resume->add_option("dir", resume_dir, "the --out directory of the run")->required();
  resume->add_flag("--quiet,-q", resume_o.quiet, "no progress on stderr");
  resume->add_flag("--no-plot", resume_o.no_plot, "do not write PNG plots");
  int resume_threads = 0;
  resume->add_option("--threads", resume_threads, "go on with this many threads (default: the original run's; the results are the same at any count)")
      ->check(CLI::Range(1, 256));
  auto* keys = app.add_subcommand("keys", "print every scenario key (markdown table)");
  auto* effects = app.add_subcommand("effects", "list the candidate physics effects and their parameters");
  bool effects_json_flag = false;
  effects->add_flag("--json", effects_json_flag, "[{name, description, parameters: [{name, unit, min, max, default}]}]");
  auto* check = app.add_subcommand("check", "validate a scenario file and print the resolved scenario");
  std::string check_file;
  std::vector<std::string> check_sets;
  check->add_option("scenario", check_file)->required();
  check->add_option("--set", check_sets);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (!root) return e.get_exit_code() == 0 ? 0 : 2;  // the same on every rank: rank 0 says it
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!root) {  // other ranks stay quiet and write nothing
    for (Common* c : {&impact_o, &tips_o, &hammer_o}) c->quiet = c->no_plot = true;
    bench_o.quiet = export_o.quiet = true;
  }
  try {
    if (app.got_subcommand("impact")) return cmd_impact(impact_o, prepare(impact_o, "impact"));
    if (app.got_subcommand("tips")) return cmd_tips(tips_o, prepare(tips_o, "tips"));
    if (app.got_subcommand("hammer")) return cmd_hammer(hammer_o, prepare(hammer_o, "hammer"));
    if (resume->parsed()) {
      std::string command;
      Prepared p = prepare_resume(resume_dir, command, resume_threads);
      resume_o.out = resume_dir;
      resume_o.scenario = p.sc.origin;
      if (!resume_o.quiet) std::cerr << "molesim: resuming the " << command << " run in " << resume_dir << "\n";
      if (command == "impact") return cmd_impact(resume_o, std::move(p));
      if (command == "tips") return cmd_tips(resume_o, std::move(p));
      if (command == "hammer") return cmd_hammer(resume_o, std::move(p));
      throw InputError("resume '" + resume_dir + "': checkpoint of command '" + command + "'; allowed: impact, tips, hammer");
    }
    if (bench->parsed()) return cmd_bench(bench_o);
    if (exportd->parsed()) return cmd_export_data(data_o);
    if (diag->parsed()) return cmd_diagnose(diag_o);
    if (exp->parsed()) {
      export_o.particles_given = exp->count("--particles") > 0;
      return cmd_export_bed(export_o);
    }
    if (keys->parsed()) { if (root) std::cout << schema_markdown(); return 0; }
    if (effects->parsed()) return root ? cmd_effects(effects_json_flag) : 0;
    if (check->parsed()) {
      const Scenario csc = Scenario::load_file(check_file, check_sets);
      preflight(csc);
      engine_preflight(csc, "");  // the engine's checks that do not depend on the command
      const std::string t = csc.to_toml();
      if (root) std::cout << t;
      return 0;
    }
  } catch (const InputError& e) {
    // spread() re-throws a rank's error on every rank: rank 0 reports it once
    if (root) std::cerr << "molesim: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    if (root) std::cerr << "molesim: error: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const molesim::granular::BlowUp& e) {  // outside a runner (bed relaxation, bench): nothing to keep
    if (root) std::cerr << "molesim: " << e.what() << " (before any result: nothing written)\n";
    return kExitBlowUp;
  } catch (const H5::Exception& e) {
    if (root) std::cerr << "molesim: HDF5 error: " << e.getDetailMsg() << "\n";
    return 1;
  } catch (const std::exception& e) {
    if (root) std::cerr << "molesim: failed: " << one_line(e.what()) << "\n";
    return 1;
  }
  return 0;
}


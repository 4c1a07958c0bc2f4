#include "runs/bench.hpp"

#include <time.h>

#include <chrono>

#include "granular/deposition.hpp"
#include "granular/simulation.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"

namespace molesim::runs {
using namespace molesim::scenarios;
using namespace molesim::io;

namespace {
double process_cpu_s() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

Scenario bench_scenario(long particles, const std::string& integ, int nthreads, const std::vector<std::string>& sets) {
  Scenario sc = Scenario::defaults();
  sc.set("bed.particles=" + std::to_string(particles));
  sc.set("run.integrator=" + integ);
  sc.set(integ == "rk4" ? "run.dt=3e-5" : "run.dt=2e-5");
  sc.set("run.threads=" + std::to_string(nthreads));
  sc.set("penetrator.shape=disc");
  sc.set("penetrator.radius=0.0223");
  sc.set("penetrator.mass=0.0322");
  sc.set("penetrator.mass_mode=slice");  // the peer benchmark's 2D disc: its own mass, no 3D mapping
  sc.set("penetrator.k_factor=1");
  for (const auto& a : sets) sc.set(a);
  return sc;
}

BenchResult run_bench(const BenchOptions& o, const Progress& progress) {
  Scenario sc = bench_scenario(o.particles, o.integrator, o.threads, o.sets);
  engine_preflight(sc, "bench");  // the benchmark is the native engine's (bench/compare_lammps runs LAMMPS)
  BedInfo bi;
  granular::BedState bed = make_bed(sc, &bi, o.verbose);
  if (o.tile > 1) {
    const double w = bed_model(sc, false).width;
    bed = granular::tile_periodic(bed, w, o.tile);
    sc.set_value("bed.width", Value(w * o.tile), "bench --tile");
  }
  const granular::BedModel model = bed_model(sc);
  const granular::Body body = penetrator_body(sc);
  const ImpactSpec is = impact_spec(sc);  // the bench is an impact: the same typed settings
  double surf = 0.0;
  place_body(bed, model, body, is.x_frac, is.gap, is.speed, &surf, is.gap_from_surface);
  granular::Simulation sim(model, {body}, bed, is.integrator, is.dt, threads(sc));
  sim.freeze_wall_preload();
  const long evals0 = sim.forces().evaluations;
  const long builds0 = sim.rebuilds();
  const double c0 = process_cpu_s();
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < o.steps; ++k) {
    sim.step();
    if (progress && (k + 1) % 500 == 0) progress(static_cast<double>(k + 1), static_cast<double>(o.steps), k + 1);
  }
  BenchResult r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_s = process_cpu_s() - c0;
  r.particles = bed.n;
  r.steps = o.steps;
  r.threads = threads(sc);
  r.dt = is.dt;
  r.width = model.width;
  r.particle_steps_per_s = static_cast<double>(bed.n) * static_cast<double>(o.steps) / r.wall_s;
  r.force_evaluations_per_s = static_cast<double>(sim.forces().evaluations - evals0) * static_cast<double>(bed.n) / r.wall_s;
  r.rebuilds = sim.rebuilds() - builds0;
  r.pairs_per_disc = static_cast<double>(sim.neighbors().j.size()) / static_cast<double>(bed.n);
  r.bed_from_cache = bi.from_cache;
  const auto& ts = sim.forces().times;
  r.t_neighbour = ts.neighbour;
  r.t_pairs = ts.pairs;
  r.t_walls_bodies = ts.walls_bodies;
  r.t_integration = ts.total - ts.neighbour - ts.pairs - ts.walls_bodies;
  return r;
}

}  // namespace molesim::runs

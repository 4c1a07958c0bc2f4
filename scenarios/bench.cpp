#include "scenarios/bench.hpp"

#include <chrono>

#include "granular/simulation.hpp"
#include "scenarios/setup.hpp"

namespace molesim::scenarios {

Scenario bench_scenario(long particles, const std::string& integ, int nthreads, const std::vector<std::string>& sets) {
  Scenario sc = Scenario::defaults();
  sc.set("bed.particles=" + std::to_string(particles));
  sc.set("run.integrator=" + integ);
  sc.set(integ == "rk4" ? "run.dt=3e-5" : "run.dt=2e-5");
  sc.set("run.threads=" + std::to_string(nthreads));
  sc.set("penetrator.shape=disc");
  sc.set("penetrator.radius=0.0223");
  sc.set("penetrator.mass=0.0322");
  sc.set("penetrator.k_factor=1");
  for (const auto& a : sets) sc.set(a);
  return sc;
}

BenchResult run_bench(long particles, long steps, int nthreads, const std::string& integ, bool verbose,
                      const std::vector<std::string>& sets, const Progress& progress) {
  const Scenario sc = bench_scenario(particles, integ, nthreads, sets);
  BedInfo bi;
  granular::BedState bed = make_bed(sc, &bi, verbose);
  const granular::BedModel model = bed_model(sc);
  const granular::Body body = penetrator_body(sc);
  double surf = 0.0;
  place_body(bed, model, body, sc.f("penetrator.x"), sc.f("penetrator.gap"), sc.f("penetrator.speed"), &surf);
  granular::Simulation sim(model, {body}, bed, integrator(sc), sc.f("run.dt"), threads(sc));
  sim.freeze_wall_preload();
  const long evals0 = sim.forces().evaluations;
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < steps; ++k) {
    sim.step();
    if (progress && (k + 1) % 500 == 0) progress(static_cast<double>(k + 1), static_cast<double>(steps), k + 1);
  }
  BenchResult r;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.particles = bed.n;
  r.steps = steps;
  r.threads = threads(sc);
  r.dt = sc.f("run.dt");
  r.particle_steps_per_s = static_cast<double>(bed.n) * static_cast<double>(steps) / r.wall_s;
  r.force_evaluations_per_s = static_cast<double>(sim.forces().evaluations - evals0) * static_cast<double>(bed.n) / r.wall_s;
  r.rebuilds = sim.rebuilds();
  r.bed_from_cache = bi.from_cache;
  return r;
}

}  // namespace molesim::scenarios

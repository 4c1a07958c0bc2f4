#pragma once
// Proof of the diagnosis on data whose effect is withheld: synthetic "real" data from the model with
// a hidden effect (or none, or one outside the library), a different bed seed or time step and
// different calibration values than the model, plus measurement noise; the diagnosis runs blind and
// is scored.
#include <array>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "diagnosis/data.hpp"
#include "diagnosis/diagnose.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::diagnosis {

// The built-in model of the self-check and of `molesim diagnose` examples: a small bed (2,000 discs,
// 6 cm wide) and a disc projectile, three impact speeds as the conditions.
std::string selfcheck_model_toml();
std::vector<std::vector<std::string>> selfcheck_conditions();

// What the synthetic instrument adds to the model's trajectory: an accelerometer (accel_noise >= 0: an
// acceleration column, each sample the mean over one sampling interval, (v(t + dt/2) - v(t - dt/2)) / dt,
// with Gaussian noise of that size, m/s^2), a gauge zero error added to every depth (m), and a clock
// that starts late: data sample t holds the model at t + time_origin (s).
struct Gauge {
  double accel_noise = -1.0, depth_offset = 0.0, time_origin = 0.0;
};

// Make measured data from the model: every condition run with `truth` overrides, sampled every
// `sample_every` seconds, Gaussian noise of `noise` m added to depth (seeded), noise_sigma (and
// acceleration_noise_sigma) stored when store_sigma.
Dataset synthesize(const scenarios::Scenario& model, const std::vector<std::vector<std::string>>& conditions,
                   const std::vector<std::string>& truth, double noise, unsigned seed, bool store_sigma,
                   int workers, double sample_every = 5e-4, const std::string& command = "impact", const Gauge& gauge = {});

struct SelfcheckOptions {
  int cases = 10;
  unsigned seed = 1;
  int workers = 0;
  double noise = 1e-4;                 // m
  std::vector<std::string> effects;    // library given to the diagnosis (empty: all)
  std::vector<std::string> truths;     // effects the cases draw from (empty: the library)
  std::string twin = "alternate";      // how reality differs from the model: seed | dt | alternate
  // where reality comes from: native (the model's own engine, another packing or dt: the twin) or
  // lammps (LAMMPS's own pair granular on the LAMMPS engine, another packing with 0.7 x the large grains'
  // fraction, k and mu both off, hidden effects carried by LAMMPS where it has them: selfcheck.cpp)
  std::string reality = "native";
  // the kinds of case run (null, effect, out_of_library; empty: the mix).  The mix decides each case's
  // kind and truth by its index, and the cases of other kinds still draw their random numbers, so case
  // k here is case k of the mix; `cases` counts the cases run.
  std::vector<std::string> kinds;
  DiagnoseOptions diagnose;
  std::function<void(int k, int n, const std::string& what)> progress;
};

// The Wilson score interval of a binomial proportion k / n at 95 % (z = 1.96), {lo, hi}: unlike the
// normal approximation it stays inside [0, 1] and keeps near its coverage at small n and near 0 and 1,
// where a self-check's rates are (Brown, Cai & DasGupta 2001, Stat. Sci. 16).  n = 0: {0, 1}.
std::array<double, 2> wilson95(int k, int n);

nlohmann::json selfcheck(const scenarios::Scenario& model, const std::vector<std::vector<std::string>>& conditions,
                         const SelfcheckOptions& opt);

}  // namespace molesim::diagnosis

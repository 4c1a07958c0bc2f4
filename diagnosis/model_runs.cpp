#include "diagnosis/model_runs.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <mutex>

#include "scenarios/hammer.hpp"
#include "scenarios/impact.hpp"
#include "scenarios/setup.hpp"
#include "scenarios/spread.hpp"

#include <nlohmann/json.hpp>

namespace molesim::diagnosis {

using scenarios::Scenario;

ModelRunner::ModelRunner(Scenario model, int workers) : model_(std::move(model)), workers_(std::max(1, workers)) {}

Scenario ModelRunner::resolve(const RunSpec& s) const {
  Scenario sc = model_;
  for (const auto& a : s.sets) sc.set(a);
  sc.set("run.threads=1");
  sc.set("run.plot=false");
  sc.set("run.snapshots=0");
  return sc;
}

const granular::BedState& ModelRunner::bed_for(const Scenario& sc) {
  // the bed depends on the bed.* keys only; material keys are taken from the model
  Scenario bed_sc = model_;
  for (const auto& k : scenarios::schema())
    if (k.key.rfind("bed.", 0) == 0) {
      switch (k.type) {
        case scenarios::KType::Float: bed_sc.set_value(k.key, sc.f(k.key), "bed"); break;
        case scenarios::KType::Int: bed_sc.set_value(k.key, sc.i(k.key), "bed"); break;
        case scenarios::KType::Bool: bed_sc.set_value(k.key, sc.b(k.key), "bed"); break;
        case scenarios::KType::String: bed_sc.set_value(k.key, sc.s(k.key), "bed"); break;
        case scenarios::KType::FloatList: bed_sc.set_value(k.key, sc.fl(k.key), "bed"); break;
      }
    }
  bed_sc.set("run.threads=0");  // the bed is built once, with every core
  const std::string key = scenarios::bed_cache_key(bed_sc);
  auto it = beds_.find(key);
  if (it != beds_.end()) return it->second;
  return beds_.emplace(key, scenarios::make_bed(bed_sc)).first->second;
}

std::vector<Trace> ModelRunner::run(const std::vector<RunSpec>& specs, bool tolerate) {
  std::vector<Scenario> scs;
  std::vector<const granular::BedState*> beds;
  for (const auto& s : specs) {
    scs.push_back(resolve(s));
    beds.push_back(&bed_for(scs.back()));
  }
  std::mutex mu;
  long done = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  // One task per run, spread over MPI ranks (mpirun -np K molesim diagnose ...) and, in a rank, over
  // `workers` threads; each simulation on one thread, so the result does not depend on either
  // (scenarios/spread.hpp).  A trace travels as CBOR.
  auto task = [&](std::size_t k) -> std::string {
    nlohmann::json j;
    try {
      Trace tr;
      const Scenario& sc = scs[k];
      if (specs[k].command == "hammer") {
        const auto r = scenarios::run_hammer(sc, *beds[k], scenarios::mole_tip(sc));
        if (!r.incomplete.empty()) throw scenarios::InputError("the model blew up: " + r.incomplete);
        for (std::size_t i = 0; i < r.t.size(); ++i) {
          tr.t.push_back(r.t[i] - r.t.front());
          tr.depth.push_back(r.initial_depth + r.z_c[i]);
          tr.velocity.push_back(r.v_c[i]);
        }
        for (const auto& s : r.strokes) tr.stroke_depth.push_back(s.depth);
        tr.wall_s = r.wall_s;
      } else {
        const auto r = scenarios::run_impact(sc, *beds[k], scenarios::penetrator_body(sc), false);
        if (!r.incomplete.empty()) throw scenarios::InputError("the model blew up: " + r.incomplete);
        for (std::size_t i = 0; i < r.t.size(); ++i) tr.t.push_back(r.t[i] - r.t.front());
        tr.depth = r.depth;
        tr.velocity = r.velocity;
        tr.wall_s = r.wall_s;
      }
      j = {{"t", tr.t}, {"depth", tr.depth}, {"velocity", tr.velocity}, {"stroke_depth", tr.stroke_depth}, {"wall_s", tr.wall_s}};
    } catch (const std::invalid_argument& e) {  // a model check that refuses the run
      if (!tolerate) throw scenarios::InputError(e.what());
      j = {{"error", e.what()}};
    } catch (const scenarios::InputError& e) {
      if (!tolerate) throw;
      j = {{"error", e.what()}};
    }
    {
      std::lock_guard<std::mutex> lk(mu);
      ++done;
      if (on_progress) on_progress(runs_ + done, runs_ + static_cast<long>(specs.size()));
    }
    const auto bytes = nlohmann::json::to_cbor(j);
    return std::string(bytes.begin(), bytes.end());
  };
  const std::vector<std::string> res = scenarios::spread(specs.size(), task, workers_);
  std::vector<Trace> out(specs.size());
  for (std::size_t k = 0; k < specs.size(); ++k) {
    const auto j = nlohmann::json::from_cbor(res[k]);
    if (j.contains("error")) {
      out[k].error = j["error"].get<std::string>();
      continue;
    }
    out[k].t = j["t"].get<std::vector<double>>();
    out[k].depth = j["depth"].get<std::vector<double>>();
    out[k].velocity = j["velocity"].get<std::vector<double>>();
    out[k].stroke_depth = j["stroke_depth"].get<std::vector<double>>();
    out[k].wall_s = j["wall_s"].get<double>();
  }
  runs_ += static_cast<long>(specs.size());
  wall_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

double sample_at(const std::vector<double>& t, const std::vector<double>& v, double tq) {
  if (t.empty()) return 0.0;
  if (tq <= t.front()) return v.front();
  if (tq >= t.back()) return v.back();
  const auto it = std::upper_bound(t.begin(), t.end(), tq);
  const std::size_t k = static_cast<std::size_t>(it - t.begin());
  const double a = (tq - t[k - 1]) / (t[k] - t[k - 1]);
  return v[k - 1] + a * (v[k] - v[k - 1]);
}

}  // namespace molesim::diagnosis

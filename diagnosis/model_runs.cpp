#include "diagnosis/model_runs.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <mutex>
#include <set>

#include "runs/hammer.hpp"
#include "runs/impact.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"
#include "parallel/spread.hpp"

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

namespace {
// dst with the keys of src that start with one of the prefixes
void copy_keys(Scenario& dst, const Scenario& src, std::initializer_list<const char*> prefixes) {
  for (const auto& k : scenarios::schema()) {
    bool take = false;
    for (const char* p : prefixes) take = take || k.key.rfind(p, 0) == 0;
    if (!take) continue;
    switch (k.type) {
      case scenarios::KType::Float: dst.set_value(k.key, src.f(k.key), "run"); break;
      case scenarios::KType::Int: dst.set_value(k.key, src.i(k.key), "run"); break;
      case scenarios::KType::Bool: dst.set_value(k.key, src.b(k.key), "run"); break;
      case scenarios::KType::String: dst.set_value(k.key, src.s(k.key), "run"); break;
      case scenarios::KType::FloatList: dst.set_value(k.key, src.fl(k.key), "run"); break;
    }
  }
}
}  // namespace

std::string ModelRunner::settle_key(const Scenario& sc) const {
  if (!scenarios::settle_needed(sc)) return "";
  Scenario s = model_;
  copy_keys(s, sc, {"bed.", "effects."});
  return s.to_toml();  // every key: the bed's, the effects' and the model's material
}

const granular::BedState& ModelRunner::bed_for(const Scenario& sc) {
  // the bed depends on the bed.* keys only; material keys are taken from the model
  Scenario bed_sc = model_;
  copy_keys(bed_sc, sc, {"bed."});
  bed_sc.set("run.threads=0");  // the bed is built once, with every core
  const std::string key = runs::bed_cache_key(bed_sc);
  auto it = beds_.find(key);
  if (it != beds_.end()) return it->second;
  return beds_.emplace(key, runs::make_bed(bed_sc)).first->second;
}

namespace {
std::string spec_key(const RunSpec& s) {
  std::string k = s.command;
  for (const auto& a : s.sets) k += '\x1f' + a;
  return k;
}
}  // namespace

std::vector<Trace> ModelRunner::run(const std::vector<RunSpec>& all_specs, bool tolerate) {
  // the runs not done before (each distinct one once)
  std::vector<RunSpec> specs;
  {
    std::set<std::string> seen;
    for (const auto& s : all_specs) {
      const std::string k = spec_key(s);
      if (done_.count(k) || !seen.insert(k).second) continue;
      specs.push_back(s);
    }
  }
  std::vector<Scenario> scs;
  std::vector<const granular::BedState*> beds;
  for (const auto& s : specs) {
    scs.push_back(resolve(s));
    beds.push_back(&bed_for(scs.back()));
  }
  // beds to settle under effects, each once (one thread each, concurrently; with the model's
  // material, so every condition and calibration value shares it)
  std::vector<std::string> skeys(specs.size());
  {
    std::vector<std::pair<std::string, std::size_t>> todo;  // key, first spec that needs it
    std::set<std::string> seen;
    for (std::size_t k = 0; k < specs.size(); ++k) {
      skeys[k] = settle_key(scs[k]);
      if (skeys[k].empty() || settled_.count(skeys[k]) || !seen.insert(skeys[k]).second) continue;
      todo.emplace_back(skeys[k], k);
    }
    std::vector<granular::BedState> out(todo.size());
    std::vector<std::string> err(todo.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(workers_)
    for (std::size_t q = 0; q < todo.size(); ++q) {
      try {
        Scenario s = model_;
        copy_keys(s, scs[todo[q].second], {"bed.", "effects."});
        s.set("run.threads=1");
        out[q] = *beds[todo[q].second];
        runs::settle_under_effects(s, out[q]);
      } catch (const std::exception& e) {
        err[q] = e.what();
      }
    }
    for (std::size_t q = 0; q < todo.size(); ++q) {
      if (!err[q].empty()) {
        // a settle the model refuses fails each run that needs it (tolerant batches: Trace::error)
        for (std::size_t k = 0; k < specs.size(); ++k)
          if (skeys[k] == todo[q].first) skeys[k] = "!" + err[q];
        continue;
      }
      settled_.emplace(todo[q].first, std::move(out[q]));
    }
    for (std::size_t k = 0; k < specs.size(); ++k)
      if (!skeys[k].empty() && skeys[k][0] != '!') beds[k] = &settled_.at(skeys[k]);
  }
  std::mutex mu;
  long done = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  // One task per run, spread over MPI ranks (mpirun -np K molesim diagnose ...) and, in a rank, over
  // `workers` threads; each simulation on one thread, so the result does not depend on either
  // (parallel/spread.hpp).  A trace travels as CBOR.
  auto task = [&](std::size_t k) -> std::string {
    nlohmann::json j;
    try {
      Trace tr;
      const Scenario& sc = scs[k];
      if (!skeys[k].empty() && skeys[k][0] == '!') throw scenarios::InputError(skeys[k].substr(1));
      const bool settled = !skeys[k].empty();
      if (specs[k].command == "hammer") {
        const auto r = runs::run_hammer(sc, *beds[k], scenarios::mole_tip(sc), {}, nullptr, settled);
        if (!r.incomplete.empty()) throw scenarios::InputError("the model blew up: " + r.incomplete);
        for (std::size_t i = 0; i < r.t.size(); ++i) {
          tr.t.push_back(r.t[i] - r.t.front());
          tr.depth.push_back(r.initial_depth + r.z_c[i]);
          tr.velocity.push_back(r.v_c[i]);
        }
        for (const auto& s : r.strokes) tr.stroke_depth.push_back(s.depth);
        tr.wall_s = r.wall_s;
      } else {
        const auto r = runs::run_impact(sc, *beds[k], scenarios::penetrator_body(sc), false, {}, nullptr, settled);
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
  const std::vector<std::string> res = specs.empty() ? std::vector<std::string>() : parallel::spread(specs.size(), task, workers_);
  for (std::size_t k = 0; k < specs.size(); ++k) {
    const auto j = nlohmann::json::from_cbor(res[k]);
    Trace& tr = done_[spec_key(specs[k])];
    if (j.contains("error")) {
      tr.error = j["error"].get<std::string>();
      continue;
    }
    tr.t = j["t"].get<std::vector<double>>();
    tr.depth = j["depth"].get<std::vector<double>>();
    tr.velocity = j["velocity"].get<std::vector<double>>();
    tr.stroke_depth = j["stroke_depth"].get<std::vector<double>>();
    tr.wall_s = j["wall_s"].get<double>();
  }
  runs_ += static_cast<long>(specs.size());
  wall_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::vector<Trace> out;
  out.reserve(all_specs.size());
  for (const auto& s : all_specs) {
    const Trace& tr = done_.at(spec_key(s));
    // refused before in a batch that tolerated it: a batch that does not tolerate it fails as a new run would
    if (!tr.error.empty() && !tolerate) throw scenarios::InputError(tr.error);
    out.push_back(tr);
  }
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

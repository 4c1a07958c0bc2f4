#pragma once
// Checkpoints and resume (`molesim resume DIR`, docs/checkpoints.md).
//
// A run directory holds, while the run is in progress and run.checkpoint_every > 0,
//   DIR/checkpoint/manifest.h5   what the run is: command, resolved scenario, thread count, the
//                                initial bed (written when the run starts);
//   DIR/checkpoint/<k>.h5        one file per independent sub-run k (the impact; each tip of a tip
//                                study; each tip of a hammer comparison): its complete state at the
//                                last safe point, or, for a finished sub-run of a study, its result.
// Every file is written under a temporary name and renamed, so a kill (even SIGKILL) during a write
// leaves the previous checkpoint intact.  A checkpoint stores EVERYTHING the continuation depends on
// (the BedState, the simulation's neighbour list and Verlet derivative, the runner's loop variables
// and the results so far), so checkpoints do not change a run: a resumed run ends with the same
// numbers, bit for bit, as an uninterrupted one at the same thread count, whatever the interval.
// When the run has written its results the checkpoint directory is removed.
#include <H5Cpp.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "granular/simulation.hpp"
#include "granular/state.hpp"
#include "mole/three_mass.hpp"
#include "io/results.hpp"

namespace molesim::io {

// One HDF5 group, read or written by the same field list: archive(Archive&, T&) describes T once.
class Archive {
 public:
  Archive(H5::Group g, bool saving) : g_(std::move(g)), saving_(saving) {}
  bool saving() const { return saving_; }
  Archive sub(const std::string& name);
  void operator()(const std::string& name, double& v);
  void operator()(const std::string& name, long& v);
  void operator()(const std::string& name, int& v);
  void operator()(const std::string& name, std::size_t& v);
  void operator()(const std::string& name, bool& v);
  void operator()(const std::string& name, std::string& v);
  void operator()(const std::string& name, std::vector<double>& v);
  void operator()(const std::string& name, std::vector<int>& v);
  void operator()(const std::string& name, std::vector<std::uint32_t>& v);
  void operator()(const std::string& name, std::vector<std::uint8_t>& v);
  void operator()(const std::string& name, std::vector<std::int8_t>& v);
  void operator()(const std::string& name, std::vector<granular::Vec2>& v);
  void operator()(const std::string& name, std::vector<std::vector<std::uint32_t>>& v);
  // A list of structs, one subgroup per element.
  template <class T, class F>
  void list(const std::string& name, std::vector<T>& v, F&& each) {
    Archive a = sub(name);
    std::size_t n = v.size();
    a("count", n);
    if (!saving_) v.assign(n, T{});
    for (std::size_t k = 0; k < n; ++k) {
      Archive e = a.sub(std::to_string(k));
      each(e, v[k]);
    }
  }
  // A list of structs of scalars (the strokes), one dataset per member over all elements: a long run's
  // checkpoint holds 1,000 strokes, and one group of ~40 attributes per stroke cost HDF5 ~50 KB of
  // metadata cache each while the file was written (heaptrack, 561 strokes: 29 MB), a table 8 B per
  // member.  Reads the per-element layout of `list` as well (checkpoints of format 4).
  template <class T, class F>
  void table(const std::string& name, std::vector<T>& v, F&& each) {
    Archive a = sub(name);
    std::size_t n = v.size();
    a("count", n);
    if (!saving_ && a.g_.nameExists("0")) {  // format 4: one subgroup per element
      v.assign(n, T{});
      for (std::size_t k = 0; k < n; ++k) {
        Archive e = a.sub(std::to_string(k));
        each(e, v[k]);
      }
      return;
    }
    if (!saving_) v.assign(n, T{});
    auto cols = std::make_shared<Columns>();
    for (std::size_t k = 0; k < n; ++k) {
      Archive e(a.g_, saving_);
      e.cols_ = cols;
      e.row_ = k;
      each(e, v[k]);
    }
    if (saving_) a.write_columns(*cols);
  }

 private:
  struct Columns {  // a table's members, in the order first met (so a file's layout is fixed)
    std::vector<std::string> order;
    std::map<std::string, std::vector<double>> real;
    std::map<std::string, std::vector<std::int64_t>> integer;
  };
  template <class V>
  V& cell(std::map<std::string, std::vector<V>>& cols, const std::string& name, const H5::PredType& t);
  double& real_cell(const std::string& name);
  std::int64_t& int_cell(const std::string& name);
  void write_columns(const Columns& c);
  H5::Group g_;
  bool saving_;
  std::shared_ptr<Columns> cols_;  // set inside table(): scalars are cells of row_
  std::size_t row_ = 0;
};

void archive(Archive& a, granular::BedState& s);
void archive(Archive& a, granular::Simulation::Memory& m);
void archive(Archive& a, mole::MoleState& s);
void archive(Archive& a, Snapshot& s);
void archive(Archive& a, ImpactResult& r);
void archive(Archive& a, HammerResult& r);
void archive(Archive& a, BedInfo& b);
// A running bed: its state (subgroup bed_state) and the simulation's memory (subgroup memory), saved
// from `sim` or restored into it -- what a resumed impact or hammering run continues from bit for bit.
void archive_running_bed(Archive& a, granular::BedState& s, granular::Simulation& sim);

// What a resumed run needs before its sub-runs: the manifest.
struct Manifest {
  std::string command;       // impact, tips, hammer
  std::string scenario;      // the resolved scenario (TOML)
  std::string origin;        // the scenario file of the original command
  int threads = 1;           // OpenMP threads of the original run (results are bit for bit at one count)
  BedInfo bed_info;
  granular::BedState bed;    // the initial bed handed to the runner
};

// The checkpoint of one sub-run.  due() is wall-clock based: a checkpoint costs a file write, and the
// interval is about how much work a kill may lose, not about the physics (checkpoints never change it).
class Slot {
 public:
  Slot(std::string path, double every_s, bool keep_result);
  bool due() const;
  // Write the state (kind "state"); `fill` writes the runner's fields.
  void save(const std::function<void(Archive&)>& fill);
  // Read the file if it holds `kind` ("state" or "result"); false (and nothing read) otherwise.
  bool load(const std::string& kind, const std::function<void(Archive&)>& read);
  // A finished sub-run of a study: keep its result so that a resume does not recompute it.
  void save_result(const std::function<void(Archive&)>& fill);
  bool keeps_result() const { return keep_; }
  // A file beside this slot's (an engine's restart file): <dir>/<k><suffix>.
  std::string sibling(const std::string& suffix) const { return path_.substr(0, path_.size() - 3) + suffix; }
  // A rank that only reads (one LAMMPS bed over all ranks: rank 0 writes): save() and due() do nothing.
  void set_read_only() { read_only_ = true; }

 private:
  void write(const std::string& kind, const std::function<void(Archive&)>& fill);
  std::string path_;
  double every_;
  bool keep_;
  bool read_only_ = false;
  std::chrono::steady_clock::time_point last_;
};

class Checkpoints {
 public:
  // A new run in `dir` (every_s > 0): removes an earlier run's checkpoints and writes the manifest.
  static std::unique_ptr<Checkpoints> start(const std::string& dir, double every_s, const Manifest& m);
  // Resume the run in `dir`: reads the manifest.  scenarios::InputError (one line) if there is nothing to resume.
  static std::unique_ptr<Checkpoints> open(const std::string& dir);
  const Manifest& manifest() const { return manifest_; }
  // Sub-run k (thread safe); keep_result: a study that needs the result of a finished sub-run.
  Slot* slot(std::size_t k, bool keep_result = false);
  // The results are written: remove the checkpoints.
  void finish();
  // Every slot of this process only reads (see Slot::set_read_only).
  void set_read_only() { read_only_ = true; }
  static std::string dir_of(const std::string& run_dir) { return run_dir + "/checkpoint"; }

 private:
  std::string dir_;
  double every_ = 0.0;
  Manifest manifest_;
  std::mutex mu_;
  bool read_only_ = false;
  std::map<std::size_t, std::unique_ptr<Slot>> slots_;
};

// Slot k of `ck`, or null without checkpoints.
inline Slot* slot_of(Checkpoints* ck, std::size_t k, bool keep_result = false) {
  return ck ? ck->slot(k, keep_result) : nullptr;
}

}  // namespace molesim::io

// The run directory: prepare it (scenario, DIR, bed, checkpoints) and write the outputs atomically.
#include "app/app.hpp"

#include <H5Cpp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "analysis/summary.hpp"
#include "io/checkpoint.hpp"
#include "io/codec.hpp"
#include "io/h5.hpp"
#include "io/results_h5.hpp"
#include "coupling/lammps_bed.hpp"
#include "io/xdmf.hpp"
#include "parallel/spread.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

#ifndef MOLESIM_SOURCE_DIR
#define MOLESIM_SOURCE_DIR "."
#endif

namespace molesim::app {

namespace fs = std::filesystem;
using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::runs;
using namespace molesim::parallel;

void prepare_out(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw InputError("--out '" + dir + "': cannot create the directory");
}

void plot(const std::string& dir, const std::string& kind, bool quiet) {
  const std::string py = "/usr/bin/python3";
  const std::string script = std::string(MOLESIM_SOURCE_DIR) + (kind == "diagnosis" ? "/tools/plot_diagnosis.py" : "/tools/plot.py");
  if (!fs::exists(py) || !fs::exists(script)) {
    if (!quiet) std::cerr << "molesim: plots skipped (" << py << " or " << script << " missing)\n";
    return;
  }
  const std::string cmd = py + " '" + script + "' " + (kind == "diagnosis" ? "" : kind) + " '" + dir + "'" + (quiet ? " >/dev/null 2>&1" : "");
  if (std::system(cmd.c_str()) != 0) std::cerr << "molesim: plotting failed (results are complete)\n";
}

json base_summary(const Scenario& sc, const std::string& command, const BedInfo& bi) {
  json s = molesim::analysis::bed_json(bi);
  s.update({{"command", command}, {"scenario_file", sc.origin}, {"mpi_ranks", spread_size()}});
  return s;
}

// What every run command does first: load and validate the scenario, create DIR, build or load the
// bed, and (run.checkpoint_every > 0) start the checkpoints; or, for `molesim resume DIR`, all of it
// from DIR's checkpoint manifest.

// Under MPI: every rank loads and validates the scenario (a bad one fails on all ranks alike, before
// any run); rank 0 alone creates DIR and builds or loads the bed, which it then sends to the others,
// so that all ranks run on the identical bed whatever their view of the bed cache.
// With bed.engine = 'lammps' the ranks do not share out runs: they share ONE bed (LAMMPS's domains,
// coupling::set_lammps_domains), every rank runs every run (parallel::spread_set_replicated) and
// rank 0 writes; a 3D bed is then built by LAMMPS on all ranks together.
Prepared prepare(const Common& o, const std::string& command) {
  Prepared p{{}, {}, {}, std::chrono::steady_clock::now(), nullptr};
  const int ranks = spread_size();
  spread_on_every_rank([&] {
    p.sc = Scenario::load_file(o.scenario, o.sets);
    preflight(p.sc);
    engine_preflight(p.sc, command, ranks);
  });
  const bool domains = ranks > 1 && bed_engine(p.sc) == BedEngine::Lammps;
  coupling::set_lammps_domains(domains);
  const bool bed_on_all = domains && p.sc.i("bed.dimension") == 3;
  const auto bed_bytes = spread(1, [&](std::size_t) {
    prepare_out(o.out);
    h5::remove_stale_temporaries(o.out);
    // summary.json marks a finished run (see `molesim resume`): an earlier run's must not outlive this start
    std::error_code ec;
    fs::remove(o.out + "/summary.json", ec);
    h5::write_text_atomic(o.out + "/scenario.toml", p.sc.to_toml());
    if (bed_on_all) return std::string();
    p.bed = make_bed(p.sc, &p.bed_info, !o.quiet);
    return spread_size() > 1 ? codec::encode(p.bed, p.bed_info) : std::string();
  });
  if (bed_on_all)
    spread_on_every_rank([&] { p.bed = make_bed(p.sc, &p.bed_info, !o.quiet && spread_is_root()); });
  else if (!spread_is_root())
    codec::decode(bed_bytes[0], p.bed, p.bed_info);
  spread_set_replicated(domains);
  // checkpoints are written by rank 0 only (under MPI the other ranks' sub-runs are not checkpointed);
  // on the LAMMPS engine for the hammer only (at its restart points; docs/checkpoints.md)
  if (spread_is_root() && p.sc.f("run.checkpoint_every") > 0.0 && (bed_engine(p.sc) == BedEngine::Native || command == "hammer"))
    p.ck = Checkpoints::start(o.out, p.sc.f("run.checkpoint_every"),
                              Manifest{command, p.sc.to_toml(), p.sc.origin, threads(p.sc), p.bed_info, p.bed});
  return p;
}

Prepared prepare_resume(const std::string& dir, std::string& command, int threads_now) {
  Prepared p{Scenario::defaults(), {}, {}, std::chrono::steady_clock::now(), Checkpoints::open(dir)};
  h5::remove_stale_temporaries(dir);
  h5::remove_stale_temporaries(Checkpoints::dir_of(dir));
  const Manifest& m = p.ck->manifest();
  p.sc = Scenario::from_string(m.scenario, {}, m.origin);
  p.bed = m.bed;
  p.bed_info = m.bed_info;
  command = m.command;
  // one LAMMPS bed over all ranks, as in prepare(): every rank resumes the run, rank 0 alone writes
  const bool domains = spread_size() > 1 && bed_engine(p.sc) == BedEngine::Lammps;
  coupling::set_lammps_domains(domains);
  spread_set_replicated(domains);
  if (domains && !spread_is_root()) p.ck->set_read_only();
  // The results do not depend on the thread count (the force sums are cut into chunks by the bed's size,
  // granular/forces.cpp), so a run may go on with another one (`resume --threads`); the resumed scenario
  // then says so.  Without it, the original count, and a scenario that disagrees with the manifest is refused.
  if (threads_now > 0) {
    p.sc.set("run.threads=" + std::to_string(threads_now));
    set_default_threads(threads_now);
    return p;
  }
  set_default_threads(m.threads);
  if (threads(p.sc) != m.threads)
    throw InputError("resume '" + dir + "': run.threads = " + std::to_string(p.sc.i("run.threads")) + " gives " +
                     std::to_string(threads(p.sc)) + " threads; allowed: the original run's " + std::to_string(m.threads));
  return p;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// results.h5 (scenario and command attributes + the command's groups), summary.json, scenario.toml;
// each written under a temporary name and renamed.
// A run stopped by a blow-up (`incomplete` non-empty) writes the same files, marked: root attribute
// and summary key `incomplete` = the blow-up message.
void write_outputs(const Common& o, const Scenario& sc, const std::string& command,
                   const std::function<void(H5::Group&)>& groups, json summary, const std::string& incomplete) {
  if (!incomplete.empty()) summary["incomplete"] = incomplete;
  {
    h5::AtomicH5 f(o.out + "/results.h5");
    H5::Group root = f.root();
    h5::attr(root, "scenario", sc.to_toml());
    h5::attr(root, "command", command);
    groups(root);
    if (!incomplete.empty() && !root.attrExists("incomplete")) h5::attr(root, "incomplete", incomplete);
    f.commit();
  }
  // ParaView descriptor of the bed snapshots (none: remove a stale one from an earlier run in DIR)
  if (write_xdmf(o.out + "/results.h5", o.out + "/results.xmf") == 0) {
    std::error_code ec;
    fs::remove(o.out + "/results.xmf", ec);
  }
  h5::write_text_atomic(o.out + "/scenario.toml", sc.to_toml());
  h5::write_text_atomic(o.out + "/summary.json", summary.dump(2) + "\n");  // last: it marks the run finished
}

// Exit code of a run stopped by a blow-up (docs/hdf5.md, README): its results are written, marked.

int blow_up_exit(const Common& o, const std::string& incomplete) {
  std::cerr << "molesim: " << incomplete << " (results up to it kept in " << o.out << ", marked incomplete)\n";
  return kExitBlowUp;
}

}  // namespace molesim::app

// libFuzzer target for the diagnosis's measured-data importer: a TOML manifest and the CSV run it
// names (diagnosis/data.cpp: read_csv_manifest, read_csv, validate).  docs/fuzzing.md has the commands.
//
// Input: the manifest's text, a line "%%", then the text of "run.csv" (the file the manifest names;
// it may name others, which then do not exist).  Without the "%%" line the whole input is the CSV and
// the manifest is one run of each command in turn ("impact", "hammer") naming it.
// The contract checked (anything else aborts, which libFuzzer reports as a crash):
//   * bad data throws InputError (the app prints it as ONE line and exits 2), never anything else;
//   * the message is one line and names the manifest or the CSV file;
//   * accepted data is what the diagnosis may rely on: per run a time series (t strictly increasing,
//     at least 3 samples, depth and any velocity/acceleration of t's length, all finite) or a stroke
//     log (stroke_depth alone, at least 2 strokes, finite, command hammer); noise_sigma either not
//     given (< 0, exactly the reader's -1) or a finite standard deviation in [0, 1] m; likewise
//     acceleration_noise_sigma in [0, 1e6] m/s^2, and only for a run with an acceleration column.
// The files live in one temporary directory per process, rewritten for every input, removed at exit.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "diagnosis/data.hpp"
#include "scenarios/scenario.hpp"

using molesim::diagnosis::Dataset;
using molesim::diagnosis::MeasuredRun;
using molesim::scenarios::InputError;

namespace {
[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_data: %s: %s\n", what, detail.c_str());
  std::abort();
}

std::string g_dir;
void remove_workdir() {
  std::error_code ec;
  std::filesystem::remove_all(g_dir, ec);
}

const std::string& workdir() {
  if (g_dir.empty()) {
    char tmpl[] = "/tmp/molesim-fuzz-data-XXXXXX";
    if (!mkdtemp(tmpl)) fail("mkdtemp", tmpl);
    g_dir = tmpl;
    std::atexit(remove_workdir);  // the replay's and the fuzzer's normal exits leave nothing behind
  }
  return g_dir;
}

void write(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) fail("cannot write", path);
}

void check_run(const MeasuredRun& r) {
  if (r.command != "impact" && r.command != "hammer") fail("accepted command", r.command);
  const bool log = r.t.empty() && r.depth.empty();
  if (log) {
    if (r.command != "hammer" || r.stroke_depth.size() < 2) fail("accepted stroke log", r.name);
    if (!r.velocity.empty() || !r.acceleration.empty()) fail("stroke log with a time-series column", r.name);
  } else {
    if (r.t.size() < 3 || r.depth.size() != r.t.size()) fail("accepted time series of bad length", r.name);
    for (const auto* v : {&r.velocity, &r.acceleration})
      if (!v->empty() && v->size() != r.t.size()) fail("accepted column of another length than t", r.name);
    for (std::size_t k = 0; k < r.t.size(); ++k) {
      if (!std::isfinite(r.t[k]) || !std::isfinite(r.depth[k])) fail("accepted a non-finite sample", r.name);
      if (k > 0 && !(r.t[k] > r.t[k - 1])) fail("accepted a time that does not increase", r.name);
    }
    for (const auto* v : {&r.velocity, &r.acceleration})
      for (double x : *v)
        if (!std::isfinite(x)) fail("accepted a non-finite velocity or acceleration", r.name);
  }
  for (double x : r.stroke_depth)
    if (!std::isfinite(x)) fail("accepted a non-finite stroke depth", r.name);
  if (!(r.noise_sigma == -1.0 || (std::isfinite(r.noise_sigma) && r.noise_sigma >= 0.0 && r.noise_sigma <= 1.0)))
    fail("accepted noise_sigma", std::to_string(r.noise_sigma));
  const double a = r.acceleration_noise_sigma;
  if (!(a == -1.0 || (std::isfinite(a) && a >= 0.0 && a <= 1e6 && !r.acceleration.empty())))
    fail("accepted acceleration_noise_sigma", std::to_string(a));
}

void one(const std::string& manifest, const std::string& csv) {
  const std::string mpath = workdir() + "/manifest.toml";
  write(mpath, manifest);
  write(workdir() + "/run.csv", csv);
  try {
    const Dataset d = molesim::diagnosis::read_csv_manifest(mpath);
    if (d.runs.empty()) fail("accepted a manifest without runs", manifest);
    for (const auto& r : d.runs) check_run(r);
  } catch (const InputError& e) {
    const std::string m = e.what();
    if (m.empty()) fail("empty error message", m);
    if (m.find('\n') != std::string::npos || m.find('\r') != std::string::npos) fail("error message is not one line", m);
    // it names the manifest or a CSV file (one the manifest names by an absolute path lies elsewhere)
    if (m.find(workdir()) == std::string::npos && manifest.find('/') == std::string::npos) fail("error message names no file", m);
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return 0;  // measured runs of this kind are small; keep the runs fast
  const std::string in(reinterpret_cast<const char*>(data), size);
  const auto sep = in.find("\n%%\n");
  if (sep != std::string::npos) {
    one(in.substr(0, sep), in.substr(sep + 4));
  } else {
    for (const char* cmd : {"impact", "hammer"})
      one(std::string("[[run]]\nname = \"r\"\nfile = \"run.csv\"\ncommand = \"") + cmd + "\"\n", in);
  }
  return 0;
}

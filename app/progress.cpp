// The progress line of a run on stderr.
#include "app/app.hpp"

#include <H5Cpp.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "io/h5.hpp"
#include "io/results_h5.hpp"

namespace molesim::app {


// Progress on stderr, only when stderr is a terminal and not --quiet: one line rewritten in place
// (at most 4 times a second) with how far the run is, steps per second and the ETA.  Runs come in
// phases (the tips of a study, the tips of a compare_tips hammering run): a phase starts when `done`
// drops.  The ETA is the rate of progress of the current phase (since its first report) applied to
// what is left of it, plus the mean wall time of the finished phases times the phases still to come.
// For impacts it is an upper bound: a penetrator at rest ends its impact before run.duration.
struct ProgressLine {
  std::string unit;  // "s" (simulated time), "stroke", "step"
  std::vector<std::string> phases;
  bool upper_bound = false;
  using clock = std::chrono::steady_clock;
  std::size_t phase = 0;
  double last_done = -1.0;
  clock::time_point ref_wall, phase_start, last_print;
  double ref_done = 0.0;
  long ref_steps = 0;
  double finished_wall = 0.0;
  bool open = false;  // a line is on screen without its newline

  static double secs(clock::duration d) { return std::chrono::duration<double>(d).count(); }
  static std::string hms(double s) {
    char b[32];
    const long t = std::lround(s);
    if (t >= 3600) std::snprintf(b, sizeof b, "%ldh%02ldm", t / 3600, (t / 60) % 60);
    else if (t >= 60) std::snprintf(b, sizeof b, "%ldm%02lds", t / 60, t % 60);
    else std::snprintf(b, sizeof b, "%lds", t);
    return b;
  }
  void report(double done, double total, long steps) {
    const auto now = clock::now();
    if (last_done < 0.0 || done < last_done) {  // the first report of a phase
      if (last_done >= 0.0) { finished_wall += secs(now - phase_start); ++phase; }
      phase_start = ref_wall = now;
      ref_done = done;
      ref_steps = steps;
      last_done = done;
      return;
    }
    last_done = done;
    const bool end = done >= total;
    if (!end && secs(now - last_print) < 0.25) return;
    last_print = now;
    const double w = std::max(secs(now - ref_wall), 1e-9);
    const double rate = (done - ref_done) / w, sps = static_cast<double>(steps - ref_steps) / w;
    double eta = rate > 0.0 ? (total - done) / rate : -1.0;
    const std::size_t left = phases.size() > phase + 1 ? phases.size() - phase - 1 : 0;
    if (eta >= 0.0 && left > 0) {
      const double per_phase = phase > 0 ? finished_wall / static_cast<double>(phase) : secs(now - phase_start) + eta;
      eta += per_phase * static_cast<double>(left);
    }
    std::string head;
    if (phases.size() > 1) head = "[" + phases[std::min(phase, phases.size() - 1)] + " " + std::to_string(phase + 1) + "/" + std::to_string(phases.size()) + "] ";
    char line[256];
    if (unit == "s")
      std::snprintf(line, sizeof line, "t = %.4f / %.3f s", done, total);
    else
      std::snprintf(line, sizeof line, "%s %.0f / %.0f", unit.c_str(), done, total);
    const std::string eta_s = eta < 0.0 ? "?" : (upper_bound ? "<= " : "") + hms(eta);
    std::fprintf(stderr, "\r  %s%s   %.0f steps/s   ETA %s\033[K", head.c_str(), line, sps, eta_s.c_str());
    open = true;
    if (end && left == 0) finish();
  }
  void finish() {
    if (open) std::fputc('\n', stderr);
    open = false;
  }
};


ProgressHandle progress_fn(bool quiet, const std::string& unit, std::vector<std::string> phases) {
  if (quiet || !::isatty(2)) return {};
  auto line = std::make_shared<ProgressLine>();
  line->unit = unit;
  line->phases = std::move(phases);
  line->upper_bound = unit == "s";
  return {[line](double done, double total, long steps) { line->report(done, total, steps); }, line};
}

void ProgressHandle::finish() const {
  if (line) line->finish();
}

}  // namespace molesim::app

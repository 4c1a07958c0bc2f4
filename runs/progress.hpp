#pragma once
// Progress callback of the runners: called now and then with how far the run is (done of total, in
// the runner's own unit: simulated seconds for an impact, strokes for hammering, steps for the
// benchmark) and the steps taken so far.  The app decides whether and how to show it.
#include <functional>
#include <mutex>
#include <vector>

namespace molesim::runs {

using Progress = std::function<void(double done, double total, long steps)>;

// The progress of n runs that run side by side (run.concurrent_runs), reported as one: run i calls
// of(i) from its own thread; the sums of done, total and steps over the runs go to `out`, under a
// lock.  Empty callbacks stay empty (quiet).
class ConcurrentProgress {
 public:
  ConcurrentProgress(Progress out, std::size_t n) : out_(std::move(out)), done_(n, 0.0), total_(n, 0.0), steps_(n, 0) {}
  Progress of(std::size_t i) {
    if (!out_) return {};
    return [this, i](double done, double total, long steps) {
      std::lock_guard<std::mutex> lock(mu_);
      done_[i] = done;
      total_[i] = total;
      steps_[i] = steps;
      double d = 0.0, t = 0.0;
      long st = 0;
      for (std::size_t k = 0; k < done_.size(); ++k) {
        d += done_[k];
        t += total_[k] > 0.0 ? total_[k] : total;  // runs not started yet: assume this run's total
        st += steps_[k];
      }
      out_(d, t, st);
    };
  }

 private:
  Progress out_;
  std::mutex mu_;
  std::vector<double> done_, total_;
  std::vector<long> steps_;
};

}  // namespace molesim::runs

#pragma once
// Progress callback of the runners: called now and then with how far the run is (done of total, in
// the runner's own unit: simulated seconds for an impact, strokes for hammering, steps for the
// benchmark) and the steps taken so far.  The app decides whether and how to show it.
#include <functional>

namespace molesim::scenarios {

using Progress = std::function<void(double done, double total, long steps)>;

}  // namespace molesim::scenarios

// libFuzzer target for the scenario parser (scenarios/scenario.cpp: Scenario::from_string and the
// --set overrides) and the scenario -> physics translation that runs before any simulation
// (scenarios/setup.cpp: preflight, bed_model, deposition_params).  docs/fuzzing.md has the commands.
//
// Input: TOML text; after an optional line "%%" every further line is one --set assignment.
// The contract checked (anything else aborts, which libFuzzer reports as a crash):
//   * bad input throws InputError (the app prints it as ONE line and exits 2), never anything else;
//   * the message is one line (no newline) and is valid to print;
//   * an accepted scenario round-trips exactly through its resolved TOML (what results store).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "scenarios/scenario.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"

using molesim::scenarios::InputError;
using molesim::scenarios::Scenario;

namespace {
[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_scenario: %s: %s\n", what, detail.c_str());
  std::abort();
}

void check_message(const std::string& m) {
  if (m.empty()) fail("empty error message", m);
  if (m.find('\n') != std::string::npos || m.find('\r') != std::string::npos) fail("error message is not one line", m);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return 0;  // scenario files are small; keep the runs fast
  const std::string in(reinterpret_cast<const char*>(data), size);
  std::string toml = in;
  std::vector<std::string> sets;
  const auto sep = in.find("\n%%\n");
  if (sep != std::string::npos) {
    toml = in.substr(0, sep);
    std::size_t p = sep + 4;
    while (p <= in.size()) {
      const auto e = in.find('\n', p);
      sets.push_back(in.substr(p, e == std::string::npos ? std::string::npos : e - p));
      if (e == std::string::npos) break;
      p = e + 1;
    }
  }
  try {
    const Scenario a = Scenario::from_string(toml, sets, "fuzz.toml");
    const std::string resolved = a.to_toml();
    const Scenario b = Scenario::from_string(resolved, {}, "resolved.toml");
    if (b.to_toml() != resolved) fail("resolved scenario does not round-trip", resolved);
    molesim::scenarios::preflight(a);
    (void)molesim::scenarios::bed_model(a);
    (void)molesim::scenarios::deposition_params(a);
  } catch (const InputError& e) {
    check_message(e.what());
  }
  return 0;
}

// libFuzzer target for the bed importers (io/bed_io.hpp); built twice, for LAMMPS data files
// and (with MOLESIM_FUZZ_CSV) for CSV.  The property checked is bed_oracle.hpp's; a violation
// aborts, which libFuzzer reports as a crash.  How to run, and what it found: docs/interchange.md.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "tests/fuzz/bed_oracle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
#ifdef MOLESIM_FUZZ_CSV
  const bool csv = true;
#else
  const bool csv = false;
#endif
  if (!molesim::fuzz::bed_input_ok(std::string_view(reinterpret_cast<const char*>(data), size), csv)) std::abort();
  return 0;
}

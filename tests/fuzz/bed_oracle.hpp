#pragma once
// The property the bed importers must have for ANY input (used by the libFuzzer targets and by
// test_bed_io, which replays the fuzzer's findings in tests/fuzz/regressions/): either InputError,
// or a valid bed (radii, masses > 0, finite inertia, inside the box, ids 0..n-1) that survives
// export -> import unchanged.  A LAMMPS file stores a density, and not every mass is a double
// density times the volume (bed_io.hpp), so through LAMMPS the mass may come back one ulp away;
// everything else must be bit-identical.  Any other exception escapes to the caller.
#include <cmath>
#include <string_view>

#include "io/bed_io.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::fuzz {

inline bool same_bed(const granular::BedState& a, const granular::BedState& b, bool ulp_mass) {
  if (a.n != b.n) return false;
  for (std::size_t i = 0; i < a.n; ++i) {
    if (a.x()[i] != b.x()[i] || a.y()[i] != b.y()[i] || a.vx()[i] != b.vx()[i] || a.vy()[i] != b.vy()[i] ||
        a.w()[i] != b.w()[i] || a.r[i] != b.r[i] || a.species[i] != b.species[i] || a.id[i] != b.id[i])
      return false;
    const bool near = b.m[i] == std::nextafter(a.m[i], 0.0) || b.m[i] == std::nextafter(a.m[i], 1e300);
    if (a.m[i] != b.m[i] && !(ulp_mass && near)) return false;
  }
  return true;
}

// true: the importer behaved; false: a violated property (the fuzz target aborts on it).
inline bool bed_input_ok(std::string_view text, bool csv) {
  namespace bedio = io::bedio;
  bedio::FileBed fb;
  try {
    fb = csv ? bedio::parse_csv(text, "fuzz.csv", 0.5, 0.25) : bedio::parse_lammps(text, "fuzz.data", 0.5);
  } catch (const scenarios::InputError&) {
    return true;  // rejected with a message: the expected outcome for almost every input
  }
  const auto& s = fb.bed;
  if (s.n == 0 || !(fb.width > 0.0)) return false;
  for (std::size_t i = 0; i < s.n; ++i)
    if (!(s.r[i] > 0.0) || !(s.m[i] > 0.0) || !std::isfinite(s.inv_I[i]) || s.x()[i] < 0.0 || s.x()[i] >= fb.width ||
        s.y()[i] < 0.0 || s.id[i] >= s.n)
      return false;
  const bedio::FileBed a = bedio::parse_lammps(bedio::to_lammps(s, fb.width), "re.data", 0.5);
  const bedio::FileBed c = bedio::parse_csv(bedio::to_csv(s, fb.width), "re.csv", 0.5, 0.0);
  return same_bed(s, a.bed, true) && same_bed(s, c.bed, false);
}

}  // namespace molesim::fuzz

#pragma once
// Bed interchange (issue 6): beds as LAMMPS data files (atom_style sphere, 2D) and as CSV, so a bed
// built elsewhere can be the initial bed of any scenario (key bed.file) and ours can be run by LAMMPS
// (bench/compare_lammps).  Formats, units and the mass convention: docs/interchange.md.
//
// Coordinates: molesim's box is x in [0, width) (periodic) with the bottom wall at y = 0.  A LAMMPS
// box [xlo, xhi] x [ylo, yhi] maps to it by subtracting (xlo, ylo): the box's lower y bound is the
// bottom wall.  We write xlo = ylo = 0, so the round trip is exact.
//
// Mass convention: our discs carry 3D-equivalent masses (the paper's Sec. 3.2).  LAMMPS's read_data
// for atom_style sphere sets mass = density * (4 pi / 3) r^3 in 2D as in 3D (atom_vec_sphere.cpp,
// data_atom_post).  The exporter therefore writes density = m / ((4 pi / 3) r^3), picking among the
// doubles next to that quotient one whose product with the volume rounds back to m exactly (with
// Debian 12's LAMMPS and, where possible, with later versions' constant too), so LAMMPS's mass equals
// ours to the last bit; the importer computes the mass as Debian's LAMMPS does.
//
// No physics code reads files: this is the only place that knows these formats.
#include <string>
#include <string_view>
#include <vector>

#include "granular/state.hpp"

namespace molesim::io::bedio {

enum class Format { Lammps, Csv };

// A bed read from a file: discs only (no bodies), t = 0, surface_y measured; `width` is the box
// width the file states (LAMMPS: xhi - xlo; CSV: its "# width_m=" line), 0 if it states none.
struct FileBed {
  granular::BedState bed;
  double width = 0.0;
};

// Largest bed a file may hold (bed.particles' range): a header cannot make us allocate more.
inline constexpr std::size_t kMaxDiscs = 2000000;
inline constexpr double kMaxWidth = 10.0;  // m, bed.width's upper bound
inline constexpr double kMinRadius = 1e-9;  // m; radii up to half the box width
inline constexpr double kMinMass = 1e-30, kMaxMass = 1e6;  // kg

// Parsers.  Any defect throws scenarios::InputError("NAME:LINE: what is wrong").  `default_width` bounds x for
// a CSV file that states no width (ignored for LAMMPS files, whose box is mandatory).
FileBed parse_lammps(std::string_view text, const std::string& name, double inertia_factor);
FileBed parse_csv(std::string_view text, const std::string& name, double inertia_factor, double default_width);

// A sphere written after the discs, with its own atom type (the projectile of a LAMMPS comparison).
struct ExtraSphere {
  double x = 0.0, y = 0.0, radius = 0.0, mass = 0.0, vx = 0.0, vy = 0.0;
};

// Writers.  x is wrapped into [0, width).  Numbers are written in the shortest form that reads back
// to the same double, so export -> import reproduces the state bit for bit; the one exception is a
// LAMMPS file's mass when no double density gives it exactly (lammps_density_for): one ulp away.
std::string to_lammps(const granular::BedState& s, double width, const std::vector<ExtraSphere>& extra = {});
std::string to_csv(const granular::BedState& s, double width);

// LAMMPS's mass of a sphere of this diameter and density, evaluated as read_data does.
double lammps_mass(double diameter, double density);
// The density for which lammps_mass(diameter, density) == mass: exactly when such a double exists
// (about 90 % of arbitrary diameter/mass pairs, and the paper's discs), else within one ulp of the
// mass; among exact ones, one that is exact with later LAMMPS versions' constant as well.
double lammps_density_for(double diameter, double mass);

// ".csv" (any case) -> Csv, everything else -> Lammps.
Format format_of(const std::string& path);
Format parse_format(const std::string& name);  // "lammps" | "csv", else scenarios::InputError

// Read a bed file for a scenario (bed.file): missing/unreadable files, malformed lines, discs outside
// the box and a box width different from `width` (bed.width) all throw scenarios::InputError naming the file.
granular::BedState read_bed_file(const std::string& path, double width, double inertia_factor);
// Write atomically (temporary name + rename).  Throws scenarios::InputError if the file cannot be written.
void write_bed_file(const std::string& path, Format f, const granular::BedState& s, double width,
                    const std::vector<ExtraSphere>& extra = {});

}  // namespace molesim::io::bedio

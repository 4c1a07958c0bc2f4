#pragma once
// Measured data for the sim-to-real diagnosis (layout: docs/diagnosis.md).
//  HDF5: one group per run (= one experimental condition) directly under "/", with datasets t (s) and
//  depth (m, + down, of the penetrator's reference point below the free surface) required, velocity
//  (m/s, + down), acceleration (m/s^2, + down) and, for hammering, stroke_depth (m, tip depth at the
//  end of each stroke) optional; attributes command ("impact" | "hammer"), set (array of
//  variable-length strings "key=value": the overrides that define the condition, applied to the
//  model scenario) and optionally noise_sigma (m, of depth) and acceleration_noise_sigma (m/s^2).
//  CSV: one file per run, columns named with units ("t [s]", "depth [mm]", ...), plus a TOML manifest
//  listing the runs.
#include <string>
#include <vector>

namespace molesim::diagnosis {

struct MeasuredRun {
  std::string name;
  std::string command = "impact";
  std::vector<std::string> set;
  std::vector<double> t, depth, velocity, acceleration, stroke_depth;  // optional ones may be empty
  double noise_sigma = -1.0;                                           // m; < 0: not given
  double acceleration_noise_sigma = -1.0;                              // m/s^2, of acceleration; < 0: not given
};

struct Dataset {
  std::vector<MeasuredRun> runs;
  std::string origin;
};

// Every reader throws scenarios::InputError with one line naming the file, the run/column/line and
// what is wrong (missing columns, unknown units, non-monotone time, lengths that differ, NaNs).
Dataset read_h5(const std::string& path);
Dataset read_csv_manifest(const std::string& manifest_path);
Dataset read_data(const std::string& path);  // by extension: .h5/.hdf5 or .toml
void write_h5(const std::string& path, const Dataset& d);  // atomic (temporary + rename)
void validate(const MeasuredRun& r, const std::string& where);

}  // namespace molesim::diagnosis

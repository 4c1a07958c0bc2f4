#pragma once
// The relaxed-bed cache on disk: one HDF5 file per key, holding the whole state of the bed as built.
// What goes into the key is the runner's business (runs/bed.cpp, bed_cache_key).
#include <cstdint>
#include <string>

#include "granular/deposition.hpp"
#include "granular/state.hpp"

namespace molesim::io {

// $MOLESIM_CACHE, else $XDG_CACHE_HOME/molesim, else ~/.cache/molesim, else ./.molesim-cache.
std::string cache_dir();
std::uint64_t fnv1a(const std::string& s);
// cache_dir()/beds/bed-<fnv1a(key) hex>.h5
std::string cache_file_for(const std::string& key);
// Written to a temporary name and renamed (io/h5.hpp, AtomicH5); the key is stored with the bed.
void save_bed(const std::string& path, const granular::BedState& s, const std::string& key, const granular::RelaxReport& rep);
// false when the file is missing, unreadable, of an older layout or of another key (then rebuild).
bool load_bed(const std::string& path, const std::string& key, granular::BedState& s, granular::RelaxReport& rep);

}  // namespace molesim::io

#include "io/bed_cache.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "io/checkpoint.hpp"
#include "io/fields.hpp"
#include "io/h5.hpp"

namespace molesim::io {

namespace fs = std::filesystem;

std::string cache_dir() {
  if (const char* c = std::getenv("MOLESIM_CACHE")) return c;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return std::string(x) + "/molesim";
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/molesim";
  return ".molesim-cache";
}
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) { h ^= c; h *= 1099511628211ull; }
  return h;
}

// The whole relaxed state through its one field list (io/fields.hpp), so that a bed read back is the
// bed that was built, bit for bit: positions, velocities, angles, spins, per-disc constants, order, the
// wall's static reaction.  The key is stored beside it and must match.
void save_bed(const std::string& path, const granular::BedState& s, const std::string& key, const granular::RelaxReport& rep) {
  fs::create_directories(fs::path(path).parent_path());
  h5::AtomicH5 f(path);
  H5::Group g = f.root();
  h5::attr(g, "key", key);
  Archive a(g, true);
  granular::BedState bed = s;
  granular::RelaxReport relax = rep;
  fields(a, bed);
  Archive r = a.sub("relax");
  fields(r, relax);
  f.commit();
}

bool load_bed(const std::string& path, const std::string& key, granular::BedState& s, granular::RelaxReport& rep) {
  if (!fs::exists(path)) return false;
  try {
    H5::H5File f(path, H5F_ACC_RDONLY);
    H5::Group g = f.openGroup("/");
    if (!g.attrExists("key") || h5::attr_str(g, "key") != key) return false;
    Archive a(g, false);
    granular::BedState bed;
    granular::RelaxReport relax;
    fields(a, bed);
    Archive r = a.sub("relax");
    fields(r, relax);
    if (bed.n == 0 || bed.q.size() != 6 * bed.n + granular::kBodyBlock * bed.n_bodies || bed.r.size() != bed.n) return false;
    s = std::move(bed);
    rep = relax;
    return true;
  } catch (const H5::Exception&) {
    return false;  // unreadable or older cache entry: rebuild
  } catch (const std::exception&) {
    return false;
  }
}

std::string cache_file_for(const std::string& key) {
  std::ostringstream name;
  name << cache_dir() << "/beds/bed-" << std::hex << fnv1a(key) << ".h5";
  return name.str();
}

}  // namespace molesim::io

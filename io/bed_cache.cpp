#include "io/bed_cache.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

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

// The whole relaxed state, so that a bed read back is the bed that was built, bit for bit (positions,
// velocities, rotation angles and spins, per-disc constants, order, the wall's static reaction).
void save_bed(const std::string& path, const granular::BedState& s, const std::string& key, const granular::RelaxReport& rep) {
  fs::create_directories(fs::path(path).parent_path());
  h5::AtomicH5 f(path);
  H5::Group g = f.root();
  h5::attr(g, "key", key);
  h5::attr(g, "surface_y", s.surface_y);
  h5::attr(g, "t", s.t);
  h5::attr(g, "relax_time", rep.time);
  h5::attr(g, "relax_converged", rep.converged ? 1.0 : 0.0);
  h5::attr(g, "relax_kinetic_per_disc", rep.kinetic_per_disc);
  h5::attr(g, "relax_threshold", rep.threshold);
  h5::attr(g, "relax_steps", static_cast<double>(rep.steps));
  h5::write(g, "q", std::vector<double>(s.q.begin(), s.q.begin() + static_cast<std::ptrdiff_t>(6 * s.n)));
  h5::write(g, "r", s.r);
  h5::write(g, "m", s.m);
  h5::write(g, "inv_m", s.inv_m);
  h5::write(g, "inv_I", s.inv_I);
  h5::write(g, "wall_preload", s.wall_preload);
  std::vector<int> sp(s.species.begin(), s.species.end()), id(s.id.begin(), s.id.end());
  h5::write(g, "species", sp);
  h5::write(g, "id", id);
  f.commit();
}

bool load_bed(const std::string& path, const std::string& key, granular::BedState& s, granular::RelaxReport& rep) {
  if (!fs::exists(path)) return false;
  try {
    H5::H5File f(path, H5F_ACC_RDONLY);
    H5::Group g = f.openGroup("/");
    if (!g.attrExists("key") || h5::attr_str(g, "key") != key) return false;
    const auto q = h5::read(g, "q"), r = h5::read(g, "r"), m = h5::read(g, "m"), im = h5::read(g, "inv_m"),
               iI = h5::read(g, "inv_I"), wp = h5::read(g, "wall_preload");
    const auto sp = h5::read_int(g, "species"), id = h5::read_int(g, "id");
    const std::size_t n = r.size();
    if (n == 0 || q.size() != 6 * n || m.size() != n || im.size() != n || iI.size() != n || wp.size() != n ||
        sp.size() != n || id.size() != n)
      return false;
    s.resize(n, 0);
    std::copy(q.begin(), q.end(), s.q.begin());
    s.r = r;
    s.m = m;
    s.inv_m = im;
    s.inv_I = iI;
    s.wall_preload = wp;
    for (std::size_t i = 0; i < n; ++i) {
      s.species[i] = static_cast<std::uint8_t>(sp[i]);
      s.id[i] = static_cast<std::uint32_t>(id[i]);
    }
    s.surface_y = h5::attr_double(g, "surface_y");
    s.t = h5::attr_double(g, "t");
    rep.time = h5::attr_double(g, "relax_time");
    rep.converged = h5::attr_double(g, "relax_converged") > 0.5;
    rep.kinetic_per_disc = h5::attr_double(g, "relax_kinetic_per_disc");
    rep.threshold = h5::attr_double(g, "relax_threshold");
    rep.steps = static_cast<decltype(rep.steps)>(h5::attr_double(g, "relax_steps"));
    return true;
  } catch (const H5::Exception&) {
    return false;  // unreadable or older cache entry: rebuild
  }
}

std::string cache_file_for(const std::string& key) {
  std::ostringstream name;
  name << cache_dir() << "/beds/bed-" << std::hex << fnv1a(key) << ".h5";
  return name.str();
}

}  // namespace molesim::io

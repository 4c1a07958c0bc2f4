#include "io/bed_io.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <system_error>

#include "granular/deposition.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::io::bedio {
using namespace molesim::scenarios;

namespace {

// read_data's sphere volume factor 4 pi / 3, as Debian 12's LAMMPS (29 Sep 2021) evaluates it:
// 4.0*MY_PI/3.0 in double, 1 ulp below the correctly rounded 4 pi/3 (the constant MY_4PI3 that
// later LAMMPS versions use).  Verified against `lmp` with write_dump (bench/compare_lammps).
constexpr double k4Pi3 = 4.0 * std::numbers::pi / 3.0;
constexpr double k4Pi3Later = 4.18879020478639098461685784437;  // MY_4PI3

// One line of input and its 1-based number, for "NAME:LINE: ..." messages.
struct Reader {
  std::string_view text;
  std::string name;
  std::size_t pos = 0;
  long line = 0;
  bool next(std::string_view& out) {
    if (pos == 0 && text.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;  // a UTF-8 byte-order mark (spreadsheet exports)
    if (pos >= text.size()) return false;
    std::size_t e = text.find('\n', pos);
    if (e == std::string_view::npos) e = text.size();
    out = text.substr(pos, e - pos);
    if (!out.empty() && out.back() == '\r') out.remove_suffix(1);  // CRLF files
    pos = e + 1;
    ++line;
    return true;
  }
  [[noreturn]] void fail(const std::string& what) const { fail_at(line, what); }
  [[noreturn]] void fail_at(long ln, const std::string& what) const {
    throw InputError(name + ":" + std::to_string(ln) + ": " + what);
  }
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string_view strip_comment(std::string_view s) {
  const std::size_t h = s.find('#');
  return trim(h == std::string_view::npos ? s : s.substr(0, h));
}

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> t;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    if (j > i) t.push_back(s.substr(i, j - i));
    i = j;
  }
  return t;
}

// Shown in messages: at most 40 characters of the offending token, non-printables as '?'.
std::string show(std::string_view tok) {
  std::string o;
  for (char c : tok.substr(0, 40)) o += (c >= 32 && c < 127) ? c : '?';
  if (tok.size() > 40) o += "...";
  return "'" + o + "'";
}

bool to_double(std::string_view tok, double& v) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && p == tok.data() + tok.size() && std::isfinite(v);
}

bool to_long(std::string_view tok, long long& v) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && p == tok.data() + tok.size();
}

double number(const Reader& rd, std::string_view tok, const char* what) {
  double v;
  if (!to_double(tok, v)) rd.fail(std::string(what) + " = " + show(tok) + " is not a finite number");
  return v;
}

long long integer(const Reader& rd, std::string_view tok, const char* what) {
  long long v;
  if (!to_long(tok, v)) rd.fail(std::string(what) + " = " + show(tok) + " is not an integer");
  return v;
}

std::string num(double v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof b, v);  // shortest representation that reads back exactly
  return std::string(b, r.ptr);
}

// A disc as read, before it becomes part of a BedState.
struct Disc {
  long long id = 0;
  long line = 0;
  int species = 0;
  double x = 0, y = 0, r = 0, m = 0, vx = 0, vy = 0, w = 0;
  bool has_v = false;
};

void check_disc(const Reader& rd, const Disc& d, double width, double ytop) {
  // Generous physical bounds, so that every derived quantity (density, volume, inertia) is a normal
  // finite number: a disc no wider than the box, no lighter than a bacterium, no heavier than a ton.
  if (!(d.r > 0.0)) rd.fail("radius " + num(d.r) + " m: must be > 0");
  if (!(d.r >= kMinRadius && d.r <= 0.5 * width))
    rd.fail("radius " + num(d.r) + " m: allowed [" + num(kMinRadius) + ", " + num(0.5 * width) + "] m (half the box width)");
  if (!(d.m > 0.0)) rd.fail("mass " + num(d.m) + " kg: must be > 0");
  if (!(d.m >= kMinMass && d.m <= kMaxMass))
    rd.fail("mass " + num(d.m) + " kg: allowed [" + num(kMinMass) + ", " + num(kMaxMass) + "] kg");
  if (d.x < 0.0 || d.x > width)
    rd.fail("x = " + num(d.x) + " m is outside the box [0, " + num(width) + "] (after subtracting xlo)");
  if (d.y < 0.0 || d.y > ytop)
    rd.fail("y = " + num(d.y) + " m is outside the box [0, " + num(ytop) + "] (the bottom wall is at the lower bound)");
}

// Ids -> 0..n-1 by rank (BedState::id is an index), the discs in file order.
FileBed assemble(const Reader& rd, std::vector<Disc>& d, double width, double inertia_factor) {
  if (d.empty()) rd.fail_at(rd.line, "no discs in the file (a bed needs at least one)");
  std::vector<std::size_t> order(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return d[a].id < d[b].id; });
  FileBed fb;
  granular::BedState& s = fb.bed;
  s.resize(d.size(), 0);
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k > 0 && d[order[k]].id == d[order[k - 1]].id) {
      const Disc& a = d[std::min(order[k], order[k - 1])];
      const Disc& b = d[std::max(order[k], order[k - 1])];
      rd.fail_at(b.line, "id " + std::to_string(b.id) + " repeats the id of line " + std::to_string(a.line));
    }
    s.id[order[k]] = static_cast<std::uint32_t>(k);
  }
  for (std::size_t i = 0; i < d.size(); ++i) {
    granular::set_disc(s, i, {d[i].r, d[i].m}, static_cast<std::uint8_t>(d[i].species), inertia_factor);
    s.x()[i] = d[i].x >= width ? d[i].x - width : d[i].x;  // x == xhi is the periodic image of xlo
    s.y()[i] = d[i].y;
    s.vx()[i] = d[i].vx;
    s.vy()[i] = d[i].vy;
    s.w()[i] = d[i].w;
  }
  s.surface_y = granular::free_surface(s, width);
  fb.width = width;
  return fb;
}

bool is_section(std::string_view first_word) {
  // read_data's section keywords (the ones a header can never start with)
  static const char* const kw[] = {"Atoms", "Velocities", "Masses", "Ellipsoids", "Lines", "Triangles", "Bodies",
                                   "Bonds", "Angles", "Dihedrals", "Impropers", "Pair", "PairIJ", "Bond", "Angle",
                                   "Dihedral", "Improper", "BondBond", "BondAngle", "MiddleBondTorsion",
                                   "EndBondTorsion", "AngleTorsion", "AngleAngleTorsion", "BondBond13", "AngleAngle"};
  for (const char* k : kw)
    if (first_word == k) return true;
  return false;
}

}  // namespace

double lammps_mass(double diameter, double density) {
  const double r = 0.5 * diameter;
  double m = density;
  m *= k4Pi3 * r * r * r;  // read_data: rmass *= 4.0*MY_PI/3.0 * r*r*r (same operations, same order)
  return m;
}

double lammps_density_for(double diameter, double mass) {
  const double r = 0.5 * diameter;
  const double v = k4Pi3 * r * r * r, v_later = k4Pi3Later * r * r * r;
  const double rho = mass / v;
  // The doubles around the quotient (division and product each round once, so a few ulps suffice):
  // the first that gives the mass exactly with both LAMMPS constants, else with Debian's.
  double fallback = rho;
  bool have_fallback = false;
  double up = rho, dn = rho;
  for (int k = 0; k <= 16; ++k) {
    for (const double c : {up, dn}) {
      if (c * v != mass) continue;
      if (c * v_later == mass) return c;
      if (!have_fallback) { fallback = c; have_fallback = true; }
    }
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    dn = std::nextafter(dn, 0.0);
  }
  return fallback;
}

FileBed parse_lammps(std::string_view text, const std::string& name, double inertia_factor) {
  Reader rd{text, name};
  std::string_view ln;
  if (!rd.next(ln)) rd.fail_at(1, "empty file (a LAMMPS data file starts with a title line)");
  long long n_atoms = -1, n_types = -1;
  double xlo = 0, xhi = 0, ylo = 0, yhi = 0, zlo = -0.5, zhi = 0.5;
  bool have_x = false, have_y = false;
  // ---- header: "<values> <keyword>" lines until the first section keyword
  std::string section;
  while (rd.next(ln)) {
    const std::string_view body = strip_comment(ln);
    if (body.empty()) continue;
    const auto t = split_ws(body);
    if (is_section(t[0])) {
      section = std::string(t[0]);
      if (section == "Atoms" && t.size() > 1) rd.fail("unexpected text after 'Atoms' (a style hint goes after '#')");
      if (section == "Atoms" && body.size() < trim(ln).size()) {
        const std::string_view hint = trim(trim(ln).substr(trim(ln).find('#') + 1));
        if (!hint.empty() && hint != "sphere")
          rd.fail("Atoms section is for atom_style " + show(hint) + "; only atom_style sphere is supported");
      }
      break;
    }
    auto kw = [&](std::size_t nval, std::initializer_list<const char*> words) {
      if (t.size() != nval + words.size()) return false;
      std::size_t k = nval;
      for (const char* w : words)
        if (t[k++] != w) return false;
      return true;
    };
    if (kw(1, {"atoms"})) {
      n_atoms = integer(rd, t[0], "atoms");
      if (n_atoms < 1 || n_atoms > static_cast<long long>(kMaxDiscs))
        rd.fail(std::to_string(n_atoms) + " atoms: allowed 1.." + std::to_string(kMaxDiscs));
    } else if (kw(1, {"atom", "types"})) {
      n_types = integer(rd, t[0], "atom types");
      if (n_types < 1 || n_types > 256) rd.fail(std::to_string(n_types) + " atom types: allowed 1..256");
    } else if (kw(2, {"xlo", "xhi"})) {
      xlo = number(rd, t[0], "xlo");
      xhi = number(rd, t[1], "xhi");
      if (!(xhi > xlo)) rd.fail("xhi must be > xlo");
      have_x = true;
    } else if (kw(2, {"ylo", "yhi"})) {
      ylo = number(rd, t[0], "ylo");
      yhi = number(rd, t[1], "yhi");
      if (!(yhi > ylo)) rd.fail("yhi must be > ylo");
      have_y = true;
    } else if (kw(2, {"zlo", "zhi"})) {
      zlo = number(rd, t[0], "zlo");
      zhi = number(rd, t[1], "zhi");
      if (!(zlo < 0.0 && zhi > 0.0)) rd.fail("zlo zhi must straddle z = 0 in a 2D data file");
    } else if (kw(3, {"xy", "xz", "yz"})) {
      if (number(rd, t[0], "xy") != 0.0 || number(rd, t[1], "xz") != 0.0 || number(rd, t[2], "yz") != 0.0)
        rd.fail("triclinic (tilted) boxes are not supported: xy xz yz must be 0");
    } else {
      // other counts ("0 bonds", "0 ellipsoids", ...): a bed of spheres has none of them
      long long c = 0;
      if (!to_long(t[0], c) || t.size() < 2) rd.fail("header line " + show(body) + " not understood");
      if (c != 0)
        rd.fail("header line " + show(body) + " is not supported (a sphere bed has only atoms, atom types and box bounds)");
    }
  }
  if (section.empty()) rd.fail_at(rd.line, "no Atoms section");
  if (n_atoms < 0) rd.fail_at(rd.line, "the header gives no 'N atoms' line");
  if (n_types < 0) rd.fail_at(rd.line, "the header gives no 'N atom types' line");
  if (!have_x || !have_y) rd.fail_at(rd.line, "the header gives no '" + std::string(have_x ? "ylo yhi" : "xlo xhi") + "' line");
  const double width = xhi - xlo, ytop = yhi - ylo;
  if (!(width <= kMaxWidth)) rd.fail_at(rd.line, "box width xhi - xlo = " + num(width) + " m: allowed up to " + num(kMaxWidth) + " m (bed.width's range)");
  if (!std::isfinite(ytop)) rd.fail_at(rd.line, "box height yhi - ylo is not finite");
  std::vector<Disc> discs;
  std::vector<std::size_t> by_rank;  // filled for the Velocities section
  bool atoms_done = false, vel_done = false;
  // ---- sections
  while (!section.empty()) {
    const long section_line = rd.line;
    if (section != "Atoms" && section != "Velocities")
      rd.fail("section '" + section + "' is not supported (a sphere bed has only Atoms and Velocities)");
    if ((section == "Atoms" && atoms_done) || (section == "Velocities" && vel_done))
      rd.fail("second " + section + " section");
    if (section == "Velocities" && !atoms_done) rd.fail("Velocities section before the Atoms section");
    std::string next_section;
    long long count = 0;
    std::vector<bool> seen;
    std::vector<std::pair<long long, std::size_t>> ids;
    if (section == "Velocities") {
      ids.reserve(discs.size());
      for (std::size_t i = 0; i < discs.size(); ++i) ids.emplace_back(discs[i].id, i);
      std::sort(ids.begin(), ids.end());
      seen.assign(discs.size(), false);
    }
    while (rd.next(ln)) {
      const std::string_view body = strip_comment(ln);
      if (body.empty()) continue;
      const auto t = split_ws(body);
      if (is_section(t[0])) {
        next_section = std::string(t[0]);
        break;
      }
      if (count == n_atoms)
        rd.fail(section + " section has more lines than the header's " + std::to_string(n_atoms) + " atoms");
      ++count;
      if (section == "Atoms") {
        if (t.size() != 7 && t.size() != 10)
          rd.fail("an Atoms line of atom_style sphere has 7 values (atom-ID atom-type diameter density x y z) "
                  "or 10 (with image flags); found " + std::to_string(t.size()));
        Disc d;
        d.line = rd.line;
        d.id = integer(rd, t[0], "atom-ID");
        if (d.id < 1) rd.fail("atom-ID " + std::to_string(d.id) + " must be >= 1");
        const long long type = integer(rd, t[1], "atom-type");
        if (type < 1 || type > n_types)
          rd.fail("atom-type " + std::to_string(type) + " outside 1.." + std::to_string(n_types) + " (header's atom types)");
        d.species = static_cast<int>(type - 1);
        const double diameter = number(rd, t[2], "diameter");
        const double density = number(rd, t[3], "density");
        if (!(diameter > 0.0)) rd.fail("diameter " + num(diameter) + " m: must be > 0 (a point particle is no disc)");
        if (!(density > 0.0)) rd.fail("density " + num(density) + " kg/m^3: must be > 0");
        d.r = 0.5 * diameter;
        d.m = lammps_mass(diameter, density);
        d.x = number(rd, t[4], "x") - xlo;
        d.y = number(rd, t[5], "y") - ylo;
        if (number(rd, t[6], "z") != 0.0) rd.fail("z = " + std::string(t[6]) + ": a 2D bed needs z = 0");
        for (std::size_t k = 7; k < t.size(); ++k) integer(rd, t[k], "image flag");
        check_disc(rd, d, width, ytop);
        discs.push_back(d);
      } else {
        if (t.size() != 7)
          rd.fail("a Velocities line of atom_style sphere has 7 values (atom-ID vx vy vz wx wy wz); found " +
                  std::to_string(t.size()));
        const long long id = integer(rd, t[0], "atom-ID");
        const auto it = std::lower_bound(ids.begin(), ids.end(), std::make_pair(id, std::size_t{0}));
        if (it == ids.end() || it->first != id) rd.fail("atom-ID " + std::to_string(id) + " is not in the Atoms section");
        if (seen[it->second]) rd.fail("second velocity for atom-ID " + std::to_string(id));
        seen[it->second] = true;
        Disc& d = discs[it->second];
        d.vx = number(rd, t[1], "vx");
        d.vy = number(rd, t[2], "vy");
        number(rd, t[3], "vz");  // 2D: vz, wx, wy are ignored (fix enforce2d zeroes them)
        number(rd, t[4], "wx");
        number(rd, t[5], "wy");
        d.w = number(rd, t[6], "wz");
      }
    }
    if (count < n_atoms)
      rd.fail_at(section_line, section + " section has " + std::to_string(count) + " lines, the header says " +
                                   std::to_string(n_atoms) + " atoms");
    (section == "Atoms" ? atoms_done : vel_done) = true;
    section = next_section;
  }
  return assemble(rd, discs, width, inertia_factor);
}

FileBed parse_csv(std::string_view text, const std::string& name, double inertia_factor, double default_width) {
  Reader rd{text, name};
  std::string_view ln;
  double width = 0.0;
  // ---- comments (a "width_m=" one states the box), then the header row
  std::vector<std::string> cols;
  while (rd.next(ln)) {
    const std::string_view t = trim(ln);
    if (t.empty()) continue;
    if (t.front() == '#') {
      const std::size_t w = t.find("width_m=");
      if (w != std::string_view::npos) {
        width = number(rd, trim(t.substr(w + 8)), "width_m");
        if (!(width > 0.0 && width <= kMaxWidth))
          rd.fail("width_m = " + num(width) + ": allowed (0, " + num(kMaxWidth) + "] m (bed.width's range)");
      }
      continue;
    }
    std::size_t a = 0;
    while (true) {
      const std::size_t c = t.find(',', a);
      cols.emplace_back(trim(t.substr(a, c == std::string_view::npos ? std::string_view::npos : c - a)));
      if (c == std::string_view::npos) break;
      a = c + 1;
    }
    break;
  }
  if (cols.empty()) rd.fail_at(std::max(rd.line, 1L), "no header row (columns: id,species,x_m,y_m,radius_m,mass_kg,vx_m_per_s,vy_m_per_s,omega_rad_per_s)");
  static const char* const known[] = {"id", "species", "x_m", "y_m", "radius_m", "mass_kg", "vx_m_per_s", "vy_m_per_s", "omega_rad_per_s"};
  int col_of[9];
  std::fill(col_of, col_of + 9, -1);
  for (std::size_t c = 0; c < cols.size(); ++c) {
    int k = -1;
    for (int q = 0; q < 9; ++q)
      if (cols[c] == known[q]) k = q;
    if (k < 0)
      rd.fail("unknown column " + show(cols[c]) + "; allowed: id, species, x_m, y_m, radius_m, mass_kg, vx_m_per_s, vy_m_per_s, omega_rad_per_s");
    if (col_of[k] >= 0) rd.fail("column " + show(cols[c]) + " appears twice");
    col_of[k] = static_cast<int>(c);
  }
  for (int q : {2, 3, 4, 5})
    if (col_of[q] < 0) rd.fail(std::string("missing column '") + known[q] + "' (x_m, y_m, radius_m and mass_kg are required)");
  if (width == 0.0) width = default_width;
  if (!(width > 0.0)) rd.fail("the file states no '# width_m=' and no default width was given");
  std::vector<Disc> discs;
  std::vector<std::string_view> f;
  while (rd.next(ln)) {
    const std::string_view t = trim(ln);
    if (t.empty() || t.front() == '#') continue;
    f.clear();
    std::size_t a = 0;
    while (true) {
      const std::size_t c = t.find(',', a);
      f.push_back(trim(t.substr(a, c == std::string_view::npos ? std::string_view::npos : c - a)));
      if (c == std::string_view::npos) break;
      a = c + 1;
    }
    if (f.size() != cols.size())
      rd.fail(std::to_string(f.size()) + " fields, the header has " + std::to_string(cols.size()) + " columns");
    if (discs.size() == kMaxDiscs) rd.fail("more than " + std::to_string(kMaxDiscs) + " discs");
    Disc d;
    d.line = rd.line;
    d.id = col_of[0] >= 0 ? integer(rd, f[static_cast<std::size_t>(col_of[0])], "id") : static_cast<long long>(discs.size());
    if (d.id < 0) rd.fail("id " + std::to_string(d.id) + " must be >= 0");
    if (col_of[1] >= 0) {
      const long long sp = integer(rd, f[static_cast<std::size_t>(col_of[1])], "species");
      if (sp < 0 || sp > 255) rd.fail("species " + std::to_string(sp) + " outside 0..255");
      d.species = static_cast<int>(sp);
    }
    auto val = [&](int q, double def) {
      return col_of[q] >= 0 ? number(rd, f[static_cast<std::size_t>(col_of[q])], known[q]) : def;
    };
    d.x = val(2, 0.0);
    d.y = val(3, 0.0);
    d.r = val(4, 0.0);
    d.m = val(5, 0.0);
    d.vx = val(6, 0.0);
    d.vy = val(7, 0.0);
    d.w = val(8, 0.0);
    check_disc(rd, d, width, std::numeric_limits<double>::max());
    discs.push_back(d);
  }
  FileBed fb = assemble(rd, discs, width, inertia_factor);
  return fb;
}

std::string to_lammps(const granular::BedState& s, double width, const std::vector<ExtraSphere>& extra) {
  int types = 1;
  for (std::size_t i = 0; i < s.n; ++i) types = std::max(types, static_cast<int>(s.species[i]) + 1);
  const int extra_type = types + 1;
  if (!extra.empty()) types = extra_type;
  double ytop = 0.0, rmax = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) {
    ytop = std::max(ytop, s.y()[i] + s.r[i]);
    rmax = std::max(rmax, s.r[i]);
  }
  for (const auto& e : extra) {
    ytop = std::max(ytop, e.y + e.radius);
    rmax = std::max(rmax, e.radius);
  }
  auto wrap = [&](double x) {
    double w = std::fmod(x, width);
    if (w < 0.0) w += width;
    return w >= width ? 0.0 : w;
  };
  std::ostringstream o;
  o << "LAMMPS data file: molesim bed, " << s.n << " discs" << (extra.empty() ? "" : " + projectile")
    << " (2D, SI units; density = 3D-equivalent mass / (4 pi/3 r^3), see molesim docs/interchange.md)\n\n";
  o << s.n + extra.size() << " atoms\n" << types << " atom types\n\n";
  o << "0 " << num(width) << " xlo xhi\n0 " << num(1.25 * ytop + 2.0 * rmax) << " ylo yhi\n"
    << num(-rmax) << " " << num(rmax) << " zlo zhi\n\nAtoms # sphere\n\n";
  for (std::size_t i = 0; i < s.n; ++i) {
    const double d = 2.0 * s.r[i];
    o << s.id[i] + 1 << ' ' << static_cast<int>(s.species[i]) + 1 << ' ' << num(d) << ' '
      << num(lammps_density_for(d, s.m[i])) << ' ' << num(wrap(s.x()[i])) << ' ' << num(s.y()[i]) << " 0\n";
  }
  for (std::size_t k = 0; k < extra.size(); ++k) {
    const auto& e = extra[k];
    const double d = 2.0 * e.radius;
    o << s.n + k + 1 << ' ' << extra_type << ' ' << num(d) << ' ' << num(lammps_density_for(d, e.mass)) << ' '
      << num(wrap(e.x)) << ' ' << num(e.y) << " 0\n";
  }
  o << "\nVelocities\n\n";
  for (std::size_t i = 0; i < s.n; ++i)
    o << s.id[i] + 1 << ' ' << num(s.vx()[i]) << ' ' << num(s.vy()[i]) << " 0 0 0 " << num(s.w()[i]) << '\n';
  for (std::size_t k = 0; k < extra.size(); ++k)
    o << s.n + k + 1 << ' ' << num(extra[k].vx) << ' ' << num(extra[k].vy) << " 0 0 0 0\n";
  return o.str();
}

std::string to_csv(const granular::BedState& s, double width) {
  std::ostringstream o;
  o << "# molesim bed: " << s.n << " discs, 2D; x periodic in [0, width_m), bottom wall at y = 0; SI units\n"
    << "# mass_kg is the disc's 3D-equivalent mass (docs/interchange.md); omega counter-clockwise\n"
    << "# width_m=" << num(width) << "\n"
    << "id,species,x_m,y_m,radius_m,mass_kg,vx_m_per_s,vy_m_per_s,omega_rad_per_s\n";
  for (std::size_t i = 0; i < s.n; ++i) {
    double x = std::fmod(s.x()[i], width);
    if (x < 0.0) x += width;
    if (x >= width) x = 0.0;
    o << s.id[i] << ',' << static_cast<int>(s.species[i]) << ',' << num(x) << ',' << num(s.y()[i]) << ','
      << num(s.r[i]) << ',' << num(s.m[i]) << ',' << num(s.vx()[i]) << ',' << num(s.vy()[i]) << ',' << num(s.w()[i])
      << '\n';
  }
  return o.str();
}

Format format_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".csv" ? Format::Csv : Format::Lammps;
}

Format parse_format(const std::string& name) {
  if (name == "lammps") return Format::Lammps;
  if (name == "csv") return Format::Csv;
  throw InputError("--format '" + name + "': allowed: lammps, csv");
}

granular::BedState read_bed_file(const std::string& path, double width, double inertia_factor) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("bed.file '" + path + "': cannot open (" + std::strerror(errno) + ")");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw InputError("bed.file '" + path + "': read error");
  const std::string text = buf.str();
  FileBed fb = format_of(path) == Format::Csv ? parse_csv(text, path, inertia_factor, width)
                                              : parse_lammps(text, path, inertia_factor);
  if (std::abs(fb.width - width) > 1e-9 * width)
    throw InputError("bed.file '" + path + "': box width " + num(fb.width) + " m differs from bed.width = " + num(width) +
                     " m; set bed.width = " + num(fb.width));
  return std::move(fb.bed);
}

void write_bed_file(const std::string& path, Format f, const granular::BedState& s, double width,
                    const std::vector<ExtraSphere>& extra) {
  if (f == Format::Csv && !extra.empty()) throw InputError("--with-penetrator needs --format lammps");
  const std::string text = f == Format::Csv ? to_csv(s, width) : to_lammps(s, width, extra);
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("--out '" + path + "': cannot write (" + std::strerror(errno) + ")");
    out << text;
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError("--out '" + path + "': write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError("--out '" + path + "': cannot rename into place (" + ec.message() + ")");
  }
}

}  // namespace molesim::io::bedio

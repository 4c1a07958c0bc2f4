// Bed interchange (io/bed_io.hpp): LAMMPS data files (atom_style sphere, 2D) and CSV.
// Round trips must reproduce the state bit for bit (the writers print the shortest exact decimal
// form, and the LAMMPS density is chosen so that read_data's mass is ours); every malformed input
// must give one InputError naming the file, the line and the defect; the molesim binary turns it
// into one line on stderr and exit code 2.  Inputs found by the fuzzer (tests/fuzz/) are replayed
// at the end.
#include <catch2/catch.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "io/bed_io.hpp"
#include "scenarios/scenario.hpp"
#include "tests/fuzz/bed_oracle.hpp"

namespace bedio = molesim::io::bedio;
using molesim::granular::BedState;
using molesim::scenarios::InputError;

namespace {

// A bed with everything a state can carry: two species, ids not in storage order, velocities and
// spins with awkward decimal expansions.
BedState sample_bed(std::size_t n, double width) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  BedState s;
  s.resize(n, 0);
  std::vector<std::uint32_t> ids(n);
  for (std::size_t i = 0; i < n; ++i) ids[i] = static_cast<std::uint32_t>(i);
  std::shuffle(ids.begin(), ids.end(), rng);
  for (std::size_t i = 0; i < n; ++i) {
    const bool large = u(rng) < 0.5;
    molesim::granular::set_disc(s, i, {large ? 0.9e-3 : 0.6e-3, large ? 0.05e-3 : 0.022e-3},
                                static_cast<std::uint8_t>(large), 0.5);
    s.x()[i] = width * u(rng);
    s.y()[i] = 1e-3 + 0.05 * u(rng);
    s.vx()[i] = 0.1 * (u(rng) - 0.5);
    s.vy()[i] = -0.3 * u(rng);
    s.w()[i] = 10.0 * (u(rng) - 0.5);
    s.id[i] = ids[i];
  }
  return s;
}

void require_identical(const BedState& a, const BedState& b) {
  REQUIRE(a.n == b.n);
  REQUIRE(b.n_bodies == 0);
  for (std::size_t i = 0; i < a.n; ++i) {
    INFO("disc " << i);
    CHECK(a.x()[i] == b.x()[i]);
    CHECK(a.y()[i] == b.y()[i]);
    CHECK(a.vx()[i] == b.vx()[i]);
    CHECK(a.vy()[i] == b.vy()[i]);
    CHECK(a.w()[i] == b.w()[i]);
    CHECK(a.r[i] == b.r[i]);
    CHECK(a.m[i] == b.m[i]);
    CHECK(a.inv_m[i] == b.inv_m[i]);
    CHECK(a.inv_I[i] == b.inv_I[i]);
    CHECK(a.species[i] == b.species[i]);
    CHECK(a.id[i] == b.id[i]);
  }
}

std::string error_of(const std::string& text, bool csv) {
  try {
    if (csv)
      bedio::parse_csv(text, "bed.csv", 0.5, 0.25);
    else
      bedio::parse_lammps(text, "bed.data", 0.5);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const std::string kHead =
    "title\n\n2 atoms\n2 atom types\n\n0 0.25 xlo xhi\n0 0.1 ylo yhi\n-0.001 0.001 zlo zhi\n\nAtoms # sphere\n\n";
const std::string kAtom1 = "1 1 0.0012 2400 0.01 0.002 0\n";
const std::string kAtom2 = "2 2 0.0018 2000 0.02 0.003 0\n";
const std::string kCsvHead = "# width_m=0.25\nid,species,x_m,y_m,radius_m,mass_kg\n";

struct TempDir {
  std::filesystem::path p;
  TempDir() {
    p = std::filesystem::temp_directory_path() / ("molesim_bedio_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(p, ec);
  }
};

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("LAMMPS density: read_data's mass of the exported density equals the disc mass exactly", "[granular][bedio]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> lr(-5.0, -2.0), lm(-7.0, -1.0);
  int exact = 0, quotient_exact = 0;
  const int trials = 20000;
  for (int k = 0; k < trials; ++k) {
    const double d = std::pow(10.0, lr(rng)), m = std::pow(10.0, lm(rng));
    const double rho = bedio::lammps_density_for(d, m);
    exact += bedio::lammps_mass(d, rho) == m;
    quotient_exact += bedio::lammps_mass(d, m / (4.0 * M_PI / 3.0 * (0.5 * d) * (0.5 * d) * (0.5 * d))) == m;
    // not every mass is reachable (consecutive densities step the product by more than one ulp of
    // the mass when the volume's significand is large), but never more than one ulp away
    REQUIRE(std::abs(bedio::lammps_mass(d, rho) - m) <= std::nextafter(m, 1.0) - m);
  }
  INFO(exact << " of " << trials << " exact, the plain quotient " << quotient_exact);
  CHECK(exact >= quotient_exact);  // the search never does worse than the quotient (about 90 % are reachable)
  // the paper's discs, which bench/compare_lammps checks against lmp itself
  CHECK(bedio::lammps_mass(1.2e-3, bedio::lammps_density_for(1.2e-3, 0.022e-3)) == 0.022e-3);
  CHECK(bedio::lammps_mass(1.8e-3, bedio::lammps_density_for(1.8e-3, 0.05e-3)) == 0.05e-3);
}

TEST_CASE("Bed round trip: export then import reproduces the state bit for bit (LAMMPS and CSV)", "[granular][bedio]") {
  const double width = 0.25;
  const BedState s = sample_bed(500, width);
  SECTION("LAMMPS data file") {
    const std::string text = bedio::to_lammps(s, width);
    CHECK(has(text, "Atoms # sphere"));
    CHECK(has(text, "500 atoms"));
    CHECK(has(text, "2 atom types"));
    const bedio::FileBed fb = bedio::parse_lammps(text, "mem.data", 0.5);
    CHECK(fb.width == width);
    require_identical(s, fb.bed);
    // and a second export is byte-identical
    CHECK(bedio::to_lammps(fb.bed, width) == text);
  }
  SECTION("CSV") {
    const std::string text = bedio::to_csv(s, width);
    CHECK(has(text, "id,species,x_m,y_m,radius_m,mass_kg,vx_m_per_s,vy_m_per_s,omega_rad_per_s"));
    const bedio::FileBed fb = bedio::parse_csv(text, "mem.csv", 0.5, 0.0);
    CHECK(fb.width == width);
    require_identical(s, fb.bed);
    CHECK(bedio::to_csv(fb.bed, width) == text);
  }
  SECTION("files, atomically written, read back for a scenario") {
    TempDir d;
    for (const char* name : {"bed.data", "bed.csv"}) {
      const std::string path = (d.p / name).string();
      bedio::write_bed_file(path, bedio::format_of(path), s, width);
      for (const auto& e : std::filesystem::directory_iterator(d.p))  // no temporary left behind
        CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
      require_identical(s, bedio::read_bed_file(path, width, 0.5));
    }
  }
}

TEST_CASE("Bed import: a LAMMPS file written elsewhere (offset box, image flags, CRLF, no Velocities) is read", "[granular][bedio]") {
  const std::string text =
      "LAMMPS data file via write_data\r\n\r\n3 atoms\r\n2 atom types\r\n0 bonds\r\n\r\n"
      "-0.1 0.1 xlo xhi\r\n-0.05 0.2 ylo yhi\r\n-0.5 0.5 zlo zhi\r\n0 0 0 xy xz yz\r\n\r\n"
      "Atoms # sphere\r\n\r\n"
      "7 1 0.0012 2400 -0.1 -0.0494 0 0 0 0\r\n3 2 0.0018 2000 0.05 -0.049 0.0 1 0 0\r\n5 1 0.0012 2400 0.1 0.0 0\r\n";
  const bedio::FileBed fb = bedio::parse_lammps(text, "w.data", 0.5);
  REQUIRE(fb.bed.n == 3);
  CHECK(fb.width == Approx(0.2));
  CHECK(fb.bed.x()[0] == Approx(0.0).margin(1e-15));  // x - xlo
  CHECK(fb.bed.y()[0] == Approx(0.0006));            // y - ylo: the box's lower bound is the wall
  CHECK(fb.bed.x()[2] == Approx(0.0).margin(1e-15));  // x = xhi is the periodic image of xlo
  CHECK(fb.bed.id[0] == 2);  // ids 7, 3, 5 -> ranks 2, 0, 1
  CHECK(fb.bed.id[1] == 0);
  CHECK(fb.bed.id[2] == 1);
  CHECK(fb.bed.species[1] == 1);
  CHECK(fb.bed.r[1] == 0.0009);
  CHECK(fb.bed.m[1] == Approx(2000.0 * 4.0 / 3.0 * M_PI * 0.0009 * 0.0009 * 0.0009).epsilon(1e-14));
  CHECK(fb.bed.vx()[0] == 0.0);
}

TEST_CASE("Bed import: malformed LAMMPS files name the file, the line and the defect", "[granular][bedio]") {
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"", "bed.data:1: empty file"},
      {"t\n\n2 atoms\n\n0 0.25 xlo xhi\n0 0.1 ylo yhi\n\nAtoms\n\n" + kAtom1 + kAtom2, "no 'N atom types'"},
      {"t\n2 atom types\n0 0.25 xlo xhi\n0 0.1 ylo yhi\nAtoms\n\n" + kAtom1, "no 'N atoms'"},
      {"t\n1 atoms\n1 atom types\n0 0.1 ylo yhi\nAtoms\n\n" + kAtom1, "no 'xlo xhi'"},
      {"t\n1 atoms\n1 atom types\n0 0.25 xlo xhi\n0 0.1 ylo yhi\n", "no Atoms section"},
      {"t\nmany atoms\n", "bed.data:2: atoms = 'many' is not an integer"},
      {"t\n3000000 atoms\n", "bed.data:2: 3000000 atoms: allowed 1..2000000"},
      {"t\n1 atoms\n1 atom types\n0.25 0 xlo xhi\n", "bed.data:4: xhi must be > xlo"},
      {"t\n1 atoms\n1 atom types\n-1e308 1e308 xlo xhi\n0 1 ylo yhi\nAtoms\n", "box width xhi - xlo = inf m: allowed up to 10 m"},
      {"t\n1 atoms\n1 atom types\n0 1 zlo zhi\n", "bed.data:4: zlo zhi must straddle z = 0"},
      {"t\n1 atoms\n1 atom types\n0.1 0 0 xy xz yz\n", "triclinic"},
      {"t\n1 atoms\n5 bonds\n", "bed.data:3: header line '5 bonds' is not supported"},
      {"t\nhello world\n", "bed.data:2: header line 'hello world' not understood"},
      {"t\n1 atoms\n1 atom types\n0 0.25 xlo xhi\n0 0.1 ylo yhi\nAtoms # atomic\n\n1 1 0 0 0\n", "only atom_style sphere"},
      {kHead + "1 1 0.0012 2400 0.01 0.002\n" + kAtom2, "bed.data:12: an Atoms line of atom_style sphere has 7 values"},
      {kHead + "1 1 -0.0012 2400 0.01 0.002 0\n" + kAtom2, "bed.data:12: diameter -0.0012 m: must be > 0"},
      {kHead + "1 1 0.0012 0 0.01 0.002 0\n" + kAtom2, "bed.data:12: density 0 kg/m^3: must be > 0"},
      {kHead + "1 1 0.0012 abc 0.01 0.002 0\n" + kAtom2, "bed.data:12: density = 'abc' is not a finite number"},
      {kHead + "1 1 0.0012 2400 nan 0.002 0\n" + kAtom2, "bed.data:12: x = 'nan' is not a finite number"},
      {kHead + "1 1 0.0012 2400 0.3 0.002 0\n" + kAtom2, "bed.data:12: x = 0.3 m is outside the box [0, 0.25]"},
      {kHead + "1 1 0.0012 2400 0.01 -0.002 0\n" + kAtom2, "bed.data:12: y = -0.002 m is outside the box"},
      {kHead + "1 1 0.0012 2400 0.01 0.002 0.001\n" + kAtom2, "bed.data:12: z = 0.001: a 2D bed needs z = 0"},
      {kHead + "1 3 0.0012 2400 0.01 0.002 0\n" + kAtom2, "bed.data:12: atom-type 3 outside 1..2"},
      {kHead + "0 1 0.0012 2400 0.01 0.002 0\n" + kAtom2, "bed.data:12: atom-ID 0 must be >= 1"},
      {kHead + kAtom1 + "1 2 0.0018 2000 0.02 0.003 0\n", "bed.data:13: id 1 repeats the id of line 12"},
      {kHead + kAtom1, "bed.data:10: Atoms section has 1 lines, the header says 2 atoms"},
      {kHead + kAtom1 + kAtom2 + "3 2 0.0018 2000 0.02 0.003 0\n", "bed.data:14: Atoms section has more lines"},
      {kHead + kAtom1 + kAtom2 + "\nMasses\n\n1 1.0\n", "bed.data:15: section 'Masses' is not supported"},
      {kHead + kAtom1 + kAtom2 + "\nVelocities\n\n1 0 0 0 0 0 0\n9 0 0 0 0 0 0\n", "bed.data:18: atom-ID 9 is not in the Atoms section"},
      {kHead + kAtom1 + kAtom2 + "\nVelocities\n\n1 0 0 0 0 0 0\n1 0 0 0 0 0 0\n", "bed.data:18: second velocity for atom-ID 1"},
      {kHead + kAtom1 + kAtom2 + "\nVelocities\n\n1 0 0 0 0 0\n", "bed.data:17: a Velocities line of atom_style sphere has 7 values"},
      {kHead + kAtom1 + kAtom2 + "\nVelocities\n\n1 0 0 0 0 0 0\n2 0 1e999 0 0 0 0\n", "bed.data:18: vy = '1e999' is not a finite number"},
      {kHead + kAtom1 + kAtom2 + "\nAtoms\n\n" + kAtom1 + kAtom2, "second Atoms section"},
      {"t\n1 atoms\n1 atom types\n0 0.25 xlo xhi\n0 0.1 ylo yhi\nVelocities\n\n1 0 0 0 0 0 0\n", "Velocities section before the Atoms section"},
  };
  for (const auto& c : cases) {
    const std::string msg = error_of(c.text, false);
    INFO("input:\n" << c.text << "\nmessage: " << msg);
    CHECK(has(msg, c.expect));
    CHECK(msg.find('\n') == std::string::npos);
  }
  // the well-formed base case is accepted
  CHECK(error_of(kHead + kAtom1 + kAtom2, false).empty());
}

TEST_CASE("Bed import: malformed CSV files name the file, the line and the defect", "[granular][bedio]") {
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"", "bed.csv:1: no header row"},
      {"x_m,y_m,radius_m\n1,2,3\n", "missing column 'mass_kg'"},
      {"x_m,y_m,radius_m,mass_kg,colour\n", "bed.csv:1: unknown column 'colour'"},
      {"x_m,y_m,radius_m,mass_kg,x_m\n", "bed.csv:1: column 'x_m' appears twice"},
      {kCsvHead, "no discs in the file"},
      {kCsvHead + "0,0,0.1,0.01,0.0006\n", "bed.csv:3: 5 fields, the header has 6 columns"},
      {kCsvHead + "0,0,0.1,0.01,0,2e-5\n", "bed.csv:3: radius 0 m: must be > 0"},
      {kCsvHead + "0,0,0.1,0.01,0.0006,-1\n", "bed.csv:3: mass -1 kg: must be > 0"},
      {kCsvHead + "0,0,0.1,0.01,0.0006,1e-40\n", "bed.csv:3: mass 1e-40 kg: allowed [1e-30, 1e+06] kg"},
      {kCsvHead + "0,0,0.1,0.01,0.2,2e-5\n", "bed.csv:3: radius 0.2 m: allowed [1e-09, 0.125] m"},
      {kCsvHead + "0,0,0.26,0.01,0.0006,2e-5\n", "bed.csv:3: x = 0.26 m is outside the box [0, 0.25]"},
      {kCsvHead + "0,0,0.1,-0.01,0.0006,2e-5\n", "bed.csv:3: y = -0.01 m is outside the box"},
      {kCsvHead + "0,300,0.1,0.01,0.0006,2e-5\n", "bed.csv:3: species 300 outside 0..255"},
      {kCsvHead + "-1,0,0.1,0.01,0.0006,2e-5\n", "bed.csv:3: id -1 must be >= 0"},
      {kCsvHead + "0,0,0.1,0.01,0.0006,2e-5\n0,0,0.2,0.01,0.0006,2e-5\n", "bed.csv:4: id 0 repeats the id of line 3"},
      {kCsvHead + "0,0,0.1,0.01,0.0006,2 e-5\n", "bed.csv:3: mass_kg = '2 e-5' is not a finite number"},
      {"# width_m=-3\nx_m,y_m,radius_m,mass_kg\n", "bed.csv:1: width_m = -3: allowed (0, 10] m"},
  };
  for (const auto& c : cases) {
    const std::string msg = error_of(c.text, true);
    INFO("input:\n" << c.text << "\nmessage: " << msg);
    CHECK(has(msg, c.expect));
    CHECK(msg.find('\n') == std::string::npos);
  }
  // minimal columns, no width line, a spreadsheet's byte-order mark: bounded by the scenario's
  // width, ids default to the row index
  const bedio::FileBed fb = bedio::parse_csv("\xEF\xBB\xBFx_m,y_m,radius_m,mass_kg\n0.1,0.01,0.0006,2.2e-5\n0.2,0.01,0.0009,5e-5\n", "m.csv", 0.5, 0.25);
  CHECK(fb.bed.n == 2);
  CHECK(fb.width == 0.25);
  CHECK(fb.bed.id[1] == 1);
}

TEST_CASE("bed.file: missing file, width mismatch and bad lines give one line on stderr and exit 2", "[granular][bedio][cli]") {
  TempDir d;
  auto run = [&](const std::string& args) {
    const std::string out = (d.p / "o.txt").string(), err = (d.p / "e.txt").string();
    const int rc = std::system((std::string("'") + MOLESIM_BINARY + "' " + args + " >'" + out + "' 2>'" + err + "'").c_str());
    return std::make_pair(WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(err));
  };
  auto lines = [](const std::string& s) { return std::count(s.begin(), s.end(), '\n'); };
  const std::string bed = (d.p / "bed.data").string(), copy = (d.p / "copy.data").string();
  bedio::write_bed_file(bed, bedio::Format::Lammps, sample_bed(300, 0.25), 0.25);
  {  // export-bed from bed.file reproduces the file byte for byte (import -> state -> export)
    const auto [rc, err] = run("export-bed --bench --set bed.file='" + bed + "' --format lammps -q --out '" + copy + "'");
    INFO(err);
    CHECK(rc == 0);
    CHECK(slurp(copy) == slurp(bed));
  }
  {
    const auto [rc, err] = run("export-bed --bench --set bed.file='" + (d.p / "none.data").string() + "' --out '" + copy + "'");
    CHECK(rc == 2);
    CHECK(lines(err) == 1);
    CHECK(has(err, "none.data"));
    CHECK(has(err, "cannot open"));
  }
  {
    const auto [rc, err] = run("export-bed --bench --set bed.file='" + bed + "' --set bed.width=0.2 --out '" + copy + "'");
    CHECK(rc == 2);
    CHECK(lines(err) == 1);
    CHECK(has(err, "box width 0.25 m differs from bed.width = 0.2 m"));
  }
  {
    std::ofstream((d.p / "bad.data").string()) << kHead << kAtom1 << "2 2 0.0018 2000 0.02 0.003\n";
    const auto [rc, err] = run("export-bed --bench --set bed.file='" + (d.p / "bad.data").string() + "' --out '" + copy + "'");
    CHECK(rc == 2);
    CHECK(lines(err) == 1);
    CHECK(has(err, "bad.data:13: an Atoms line"));
  }
}

TEST_CASE("Bed import: every input the fuzzer flagged (tests/fuzz/regressions) now behaves", "[granular][bedio]") {
  namespace fs = std::filesystem;
  int files = 0;
  for (const char* fmt : {"lammps", "csv"}) {
    const fs::path dir = fs::path(MOLESIM_SOURCE_DIR) / "tests/fuzz/regressions" / fmt;
    if (!fs::is_directory(dir)) continue;  // git keeps no empty folder: no finding for this format yet
    for (const auto& e : fs::directory_iterator(dir)) {
      INFO(e.path());
      CHECK(molesim::fuzz::bed_input_ok(slurp(e.path()), std::string(fmt) == "csv"));
      ++files;
    }
  }
  CHECK(files >= 1);
  // the first finding: a disc (r = 8.6 mm, m = 2.2e-5 kg) whose mass no double density reproduces
  // through LAMMPS's density * 4/3 pi r^3 (the file itself is now refused for another disc's mass
  // of 2.2e-50 kg); through LAMMPS the mass comes back one ulp away, through CSV exactly
  const bedio::FileBed fb = bedio::parse_csv("x_m,y_m,radius_m,mass_kg\n0.1,0.0006,0.0086,2.2e-05\n", "f.csv", 0.5, 0.25);
  const bedio::FileBed back = bedio::parse_lammps(bedio::to_lammps(fb.bed, fb.width), "b.data", 0.5);
  REQUIRE(fb.bed.n == 1);
  CHECK(back.bed.m[0] == std::nextafter(fb.bed.m[0], 1.0));
  CHECK(molesim::fuzz::same_bed(fb.bed, back.bed, true));
}

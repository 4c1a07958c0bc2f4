// The regression set of malformed scenarios (tests/app/bad_scenarios/*.toml, plus bad --set syntax and
// missing or unreadable files here): each gives exit code 2 and exactly ONE line on stderr that names
// what the file's "# expect:" line lists (key, value, allowed range), and a run command refuses it
// before building a bed or creating its --out directory.  Inputs found by fuzzing the parser
// (tests/fuzz, docs/fuzzing.md) are added to the same directory.
#include <catch2/catch.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Run {
  int code = -1;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct TempDir {
  fs::path p;
  TempDir() {
    p = fs::temp_directory_path() / ("molesim_bad_" + std::to_string(::getpid()));
    fs::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

Run molesim(const TempDir& d, const std::vector<std::string>& args) {
  std::ostringstream cmd;
  cmd << quote(MOLESIM_BINARY);
  for (const auto& a : args) cmd << ' ' << quote(a);
  const fs::path err = d.p / "stderr.txt";
  cmd << " >/dev/null 2>" << quote(err.string());
  const int rc = std::system(cmd.str().c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(err)};
}

std::vector<std::string> expected(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string first;
  std::getline(in, first);
  const std::string tag = "# expect: ";
  REQUIRE(first.rfind(tag, 0) == 0);
  std::vector<std::string> parts;
  std::stringstream ss(first.substr(tag.size()));
  std::string p;
  while (std::getline(ss, p, '|')) {
    p.erase(0, p.find_first_not_of(' '));
    p.erase(p.find_last_not_of(' ') + 1);
    if (!p.empty()) parts.push_back(p);
  }
  return parts;
}

void check_one_line(const Run& r, const std::vector<std::string>& want) {
  INFO("stderr: " << r.err);
  CHECK(r.code == 2);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.err.rfind("molesim: error: ", 0) == 0);
  for (const auto& w : want) {
    INFO("expected to contain: " << w);
    CHECK(r.err.find(w) != std::string::npos);
  }
}

}  // namespace

TEST_CASE("bad scenarios: every file of tests/app/bad_scenarios gives one line naming the key and exit 2", "[scenario][cli][bad]") {
  TempDir d;
  const fs::path dir = fs::path(MOLESIM_SOURCE_DIR) / "tests" / "app" / "bad_scenarios";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() >= 25);
  for (const auto& f : files) {
    INFO("scenario " << f.filename());
    const auto want = expected(f);
    check_one_line(molesim(d, {"check", f.string()}), want);
    // a run command refuses it before the bed is built and before --out is created
    const fs::path out = d.p / ("out_" + f.stem().string());
    check_one_line(molesim(d, {"impact", f.string(), "--quiet", "--no-plot", "--out", out.string()}), want);
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("bad scenarios: bad --set syntax and values give one line naming the assignment and exit 2", "[scenario][cli][bad]") {
  TempDir d;
  const fs::path good = d.p / "good.toml";
  std::ofstream(good) << "[bed]\nparticles = 300\n";
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"bed.width", {"--set 'bed.width'", "expected key=value"}},
      {"=0.1", {"--set '=0.1'", "expected key=value"}},
      {"bed.widht=0.1", {"'bed.widht'", "bed.width"}},
      {"bed.width=abc", {"bed.width", "\"abc\"", "not a number"}},
      {"bed.width=[1,", {"bed.width", "not a number"}},
      {"bed.width=1e999", {"bed.width", "not a number"}},
      {"bed.width=1e-9", {"bed.width", "out of range", "[0.005, 10]"}},
      {"run.plot=maybe", {"run.plot", "not a boolean"}},
      {"bed.particles=1e3", {"bed.particles", "not an integer"}},
      {"bed.bottom=a\nb", {"bed.bottom", "a\\nb"}},
      {"bed.bottom=\xff", {"bed.bottom", "\\xff"}},
      {"run.dt=5e-4", {"run.dt", "allowed: dt <"}},
  };
  for (const auto& [set, want] : cases) {
    INFO("--set " << set);
    check_one_line(molesim(d, {"check", good.string(), "--set", set}), want);
  }
}

TEST_CASE("bad scenarios: missing, unreadable and non-file scenario paths give one line and exit 2", "[scenario][cli][bad]") {
  TempDir d;
  check_one_line(molesim(d, {"check", (d.p / "missing.toml").string()}), {"missing.toml", "does not exist"});
  check_one_line(molesim(d, {"check", d.p.string()}), {"is not a regular file"});  // a directory
  // unreadable: as root every file is readable, so only check it when permissions apply
  const fs::path locked = d.p / "locked.toml";
  std::ofstream(locked) << "[bed]\nparticles = 300\n";
  fs::permissions(locked, fs::perms::none);
  if (::geteuid() != 0) check_one_line(molesim(d, {"check", locked.string()}), {"locked.toml", "cannot be read"});
  // a file key of the scenario that names a missing file is the importer's (interchange) business
}

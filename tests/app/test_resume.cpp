// Checkpoints and `molesim resume` (io/checkpoint.hpp): a run killed with SIGKILL after a
// checkpoint and resumed ends with results.h5 arrays IDENTICAL, byte for byte, to an uninterrupted
// run at the same thread count (2), whose checkpoints are off - so this also shows that checkpoints do
// not perturb a run.  And: resuming a finished run, or a directory without checkpoint, is one line on
// stderr and exit code 2.
#include <catch2/catch.hpp>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <H5Cpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "scenarios/scenario.hpp"

namespace fs = std::filesystem;
using molesim::scenarios::Scenario;

namespace {

struct TempDir {
  fs::path p;
  explicit TempDir(const std::string& tag) {
    p = fs::temp_directory_path() / ("molesim_resume_" + tag + "_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(p, ec);
  }
};

// Start molesim with stdout/stderr to files; returns the child's pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    std::vector<char*> argv;
    std::string bin = MOLESIM_BINARY;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run(const std::vector<std::string>& args, const fs::path& log) { return wait_exit(spawn(args, log)); }

// Every dataset of an HDF5 file: path -> raw bytes.
void collect(const H5::Group& g, const std::string& path, std::map<std::string, std::vector<char>>& out) {
  for (hsize_t k = 0; k < g.getNumObjs(); ++k) {
    const std::string name = g.getObjnameByIdx(k);
    const H5G_obj_t type = g.getObjTypeByIdx(k);
    if (type == H5G_GROUP) {
      collect(g.openGroup(name), path + "/" + name, out);
    } else if (type == H5G_DATASET) {
      H5::DataSet ds = g.openDataSet(name);
      const std::size_t bytes = ds.getSpace().getSimpleExtentNpoints() * ds.getDataType().getSize();
      std::vector<char> buf(bytes);
      if (bytes) ds.read(buf.data(), ds.getDataType());
      out[path + "/" + name] = std::move(buf);
    }
  }
}

std::map<std::string, std::vector<char>> datasets(const fs::path& file) {
  H5::Exception::dontPrint();
  H5::H5File f(file.string(), H5F_ACC_RDONLY);
  std::map<std::string, std::vector<char>> out;
  collect(f.openGroup("/"), "", out);
  return out;
}

// Next stroke recorded in the hammer's checkpoint (0 if none readable yet).
long checkpoint_stroke(const fs::path& file) {
  if (!fs::exists(file)) return 0;
  try {
    H5::Exception::dontPrint();
    H5::H5File f(file.string(), H5F_ACC_RDONLY);
    H5::Group root = f.openGroup("/");
    if (!root.attrExists("next_stroke")) return 0;
    std::int64_t v = 0;
    root.openAttribute("next_stroke").read(H5::PredType::NATIVE_INT64, &v);
    return v;
  } catch (const H5::Exception&) {
    return 0;
  }
}

// The reference run (checkpoints off), then the same run with checkpoints every `every` s, SIGKILLed
// as soon as `ready()` says a usable checkpoint is there, resumed; the two results.h5 are compared.
void kill_resume_compare(const std::string& tag, const std::string& command, const std::string& toml,
                         const std::string& every, const std::function<bool(const fs::path&)>& ready,
                         const std::vector<std::string>& resume_args = {}) {
  TempDir d(tag);
  const fs::path scen = d.p / "s.toml", ref = d.p / "ref", cut = d.p / "cut";
  std::ofstream(scen) << toml;
  const int rc_ref = run({command, scen.string(), "--quiet", "--set", "run.checkpoint_every=0", "--out", ref.string()}, d.p / "ref.log");
  INFO("reference log: " << slurp(d.p / "ref.log"));
  REQUIRE(rc_ref == 0);
  CHECK_FALSE(fs::exists(ref / "checkpoint"));  // checkpoints off: nothing written

  const pid_t pid = spawn({command, scen.string(), "--quiet", "--set", "run.checkpoint_every=" + every, "--out", cut.string()}, d.p / "cut.log");
  bool hit = false;
  for (int k = 0; k < 1200 && !hit; ++k) {  // <= 120 s
    int st = 0;
    if (::waitpid(pid, &st, WNOHANG) == pid) break;  // ended by itself: fails below
    hit = ready(cut / "checkpoint" / "0.h5");
    if (!hit) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  REQUIRE(hit);
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  INFO("killed run log: " << slurp(d.p / "cut.log"));
  REQUIRE(WIFSIGNALED(st));
  REQUIRE_FALSE(fs::exists(cut / "summary.json"));  // killed mid-run
  REQUIRE_FALSE(fs::exists(cut / "results.h5"));

  std::vector<std::string> res_args = {"resume", cut.string(), "--quiet"};
  res_args.insert(res_args.end(), resume_args.begin(), resume_args.end());
  const int rc_res = run(res_args, d.p / "resume.log");
  INFO("resume log: " << slurp(d.p / "resume.log"));
  REQUIRE(rc_res == 0);
  CHECK(fs::exists(cut / "summary.json"));
  CHECK_FALSE(fs::exists(cut / "checkpoint"));  // removed once the results are written
  const auto a = datasets(ref / "results.h5"), b = datasets(cut / "results.h5");
  REQUIRE(a.size() > 10);
  CHECK(a.size() == b.size());
  std::size_t same = 0;
  for (const auto& [name, bytes] : a) {
    INFO(name);
    const auto it = b.find(name);
    REQUIRE(it != b.end());
    CHECK(it->second == bytes);
    same += it->second == bytes;
  }
  std::printf("[%s] %zu of %zu datasets byte-identical after kill -9 and resume\n", tag.c_str(), same, a.size());
  CHECK(slurp(ref / "scenario.toml").find("checkpoint_every = 0") != std::string::npos);
}

}  // namespace

TEST_CASE("resume: a SIGKILLed impact resumes to byte-identical results", "[resume][cli]") {
  // 2000 discs, a 60 deg cone at 1 m/s, 7500 Verlet steps on 2 threads (a few seconds).  The spring
  // tangential law: its springs (pair, wall and body, ForceWork::*_xi) must come back from the checkpoint.
  const std::string toml = R"(
[material]
tangential = "spring"
[run]
dt = 2e-5
integrator = "verlet"
duration = 0.15
threads = 2
plot = false
snapshots = 3
stop_speed = 0.0
[bed]
width = 0.05
particles = 2000
relax_max_time = 1.0
[penetrator]
speed = 1.0
)";
  // a checkpoint every 0.3 s of wall time; kill once the first one is there
  kill_resume_compare("impact", "impact", toml, "0.3", [](const fs::path& f) { return fs::exists(f); });
}

// test_coupled's small bed and mole (4,000 discs, a 12 cm mole 5 cm in, strokes capped at 0.06 s) on 2
// threads, with `mole` and `hammer` lines added to those tables.
std::string small_hammer(long strokes, const std::string& mole_extra = "", const std::string& hammer_extra = "") {
  return R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 2
plot = false
[bed]
width = 0.1
particles = 4000
relax_max_time = 1.0
[material]
k = 1.5e3
tangential = "spring"
[mole]
length = 0.12
initial_depth = 0.05
settle_time = 0.03
)" + mole_extra + "[hammer]\nstrokes = " + std::to_string(strokes) + "\nstroke_max_time = 0.06\n" + hammer_extra;
}

TEST_CASE("resume: a SIGKILLed hammer run resumes at a stroke boundary to byte-identical results", "[resume][cli]") {
  // 3 strokes; checkpoint at every stroke boundary, kill once the one before stroke 2 is written (so
  // strokes 2 and 3 run in the resumed process).
  kill_resume_compare("hammer", "hammer", small_hammer(3), "0.001", [](const fs::path& f) { return checkpoint_stroke(f) >= 2; });
}

TEST_CASE("resume: a SIGKILLed 2-thread hammer run resumed on 1 thread gives byte-identical results", "[resume][cli]") {
  // the results do not depend on the thread count (granular/forces.cpp's chunks), so `resume --threads`
  // may change it: 3 strokes on 2 threads, strokes 2 and 3 on 1
  kill_resume_compare("threads", "hammer", small_hammer(3), "0.001", [](const fs::path& f) { return checkpoint_stroke(f) >= 2; },
                      {"--threads", "1"});
}

TEST_CASE("resume: a SIGKILLed hammer run whose bed followed the mole resumes after the extension to byte-identical results", "[resume][cli][window]") {
  // tests/runs/test_window.cpp's bed and mole: the window extends the bed before stroke 2 (hammer.window,
  // granular/bed_extend.hpp), and the checkpoint at that boundary holds the extended bed, the lifted
  // frame and stroke 2's window record; kill once it is written, so strokes 2 and 3 run resumed.
  const std::string toml = R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false
[bed]
width = 0.06
particles = 2500
relax_max_time = 1.0
[material]
tangential = "spring"
[mole]
initial_depth = 0.03
[hammer]
strokes = 3
stroke_max_time = 1.0
rest_damping = 60.0
window = true
window_margin = 0.05
window_shift = 0.02
)";
  kill_resume_compare("window", "hammer", toml, "0.001", [](const fs::path& f) { return checkpoint_stroke(f) >= 2; });
}

TEST_CASE("resume: a SIGKILLed pinned run resumes after the arm's re-press to byte-identical results", "[resume][cli][pinning]") {
  // the arm re-pressed every 2 strokes (mole.lateral_load_repress): before stroke 3 its contact point
  // moves to the casing, and stroke 4 presses from there; kill once the checkpoint before stroke 4 is
  // written, so the resumed process must take the re-pressed contact point from the checkpoint.
  const std::string toml = small_hammer(4, "lateral_load = 2.0\nlateral_load_stiffness = 2e3\nlateral_load_repress = 2\n",
                                        "rest_damping = 60.0\nwindow_settle = 0.02\n");
  kill_resume_compare("repress", "hammer", toml, "0.001", [](const fs::path& f) { return checkpoint_stroke(f) >= 4; });
}

TEST_CASE("resume: a finished run, a directory without checkpoint and a missing directory give one line and exit 2", "[resume][cli]") {
  TempDir d("errors");
  const fs::path scen = d.p / "s.toml", done = d.p / "done", empty = d.p / "empty";
  std::ofstream(scen) << "[run]\nduration = 0.002\nplot = false\nthreads = 1\n[bed]\nwidth = 0.03\nparticles = 300\nrelax_max_time = 0.3\n";
  REQUIRE(run({"impact", scen.string(), "--quiet", "--out", done.string()}, d.p / "run.log") == 0);
  fs::create_directories(empty);
  const std::vector<std::pair<fs::path, std::string>> cases = {
      {done, "has finished"}, {empty, "no checkpoint"}, {d.p / "no_such_dir", "no such directory"}};
  for (const auto& [dir, what] : cases) {
    const int rc = run({"resume", dir.string()}, d.p / "resume.log");
    const std::string err = slurp(d.p / "resume.log");
    INFO(dir << ": " << err);
    CHECK(rc == 2);
    CHECK(std::count(err.begin(), err.end(), '\n') == 1);
    CHECK(err.find(what) != std::string::npos);
    CHECK(err.find(dir.filename().string()) != std::string::npos);
  }
}

TEST_CASE("resume: the resolved scenario round-trips every number exactly", "[resume]") {
  // A resumed run rebuilds its scenario from the stored TOML: one changed bit would change the physics.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const double dt = 1e-6 + 1e-4 * u(rng), w = 0.01 + 5.0 * u(rng), mu = 10.0 * u(rng);
    std::ostringstream os;
    os.precision(17);
    os << "[run]\ndt = " << dt << "\n[bed]\nwidth = " << w << "\n[material]\nmu = " << mu << "\n";
    const Scenario a = Scenario::from_string(os.str());
    const Scenario b = Scenario::from_string(a.to_toml());
    INFO(os.str());
    CHECK(b.f("run.dt") == a.f("run.dt"));
    CHECK(b.f("bed.width") == a.f("bed.width"));
    CHECK(b.f("material.mu") == a.f("material.mu"));
    CHECK(b.to_toml() == a.to_toml());
  }
}

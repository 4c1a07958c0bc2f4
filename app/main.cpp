// The molesim command.  Thin: parse the command line, load and validate the scenario, call a runner
// in scenarios/, write summary.json + results.h5 atomically, optionally plot.  Bad input: one line on
// stderr and exit code 2.
#include <CLI/CLI.hpp>
#include <H5Cpp.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "scenarios/h5.hpp"
#include "scenarios/impact.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"
#include "scenarios/tips.hpp"

#ifndef MOLESIM_SOURCE_DIR
#define MOLESIM_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;
using namespace molesim::scenarios;
using nlohmann::json;

namespace {

struct Common {
  std::string scenario;
  std::vector<std::string> sets;
  std::string out;
  bool quiet = false;
  bool no_plot = false;
};

void add_common(CLI::App* c, Common& o) {
  c->add_option("scenario", o.scenario, "scenario file (TOML)")->required();
  c->add_option("--set", o.sets, "override a scenario key: --set key=value (repeatable)");
  c->add_option("--out", o.out, "output directory")->required();
  c->add_flag("--quiet,-q", o.quiet, "no progress on stderr");
  c->add_flag("--no-plot", o.no_plot, "do not write PNG plots");
}

Progress progress_fn(bool quiet) {
  if (quiet || !::isatty(2)) return {};
  auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [start](double t, double t_end, long steps) {
    const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
    std::fprintf(stderr, "\r  t = %.4f / %.3f s  (%ld steps, %.0f steps/s)   ", t, t_end, steps, steps / std::max(w, 1e-9));
    if (t >= t_end) std::fputc('\n', stderr);
  };
}

void prepare_out(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw InputError("--out '" + dir + "': cannot create the directory");
}

void plot(const std::string& dir, const std::string& kind, bool quiet) {
  const std::string py = "/usr/bin/python3";
  const std::string script = std::string(MOLESIM_SOURCE_DIR) + "/tools/plot.py";
  if (!fs::exists(py) || !fs::exists(script)) {
    if (!quiet) std::cerr << "molesim: plots skipped (" << py << " or " << script << " missing)\n";
    return;
  }
  const std::string cmd = py + " '" + script + "' " + kind + " '" + dir + "'" + (quiet ? " >/dev/null 2>&1" : "");
  if (std::system(cmd.c_str()) != 0) std::cerr << "molesim: plotting failed (results are complete)\n";
}

json base_summary(const Scenario& sc, const std::string& command, const BedInfo& bi) {
  return {{"command", command}, {"scenario_file", sc.origin}, {"bed_cache", bi.cache_file},
          {"bed_from_cache", bi.from_cache}, {"bed_relax_time_s", bi.relax.time},
          {"bed_relax_converged", bi.relax.converged}, {"bed_build_wall_s", bi.build_wall_s}};
}

int cmd_impact(const Common& o) {
  const auto t0 = std::chrono::steady_clock::now();
  Scenario sc = Scenario::load_file(o.scenario, o.sets);
  prepare_out(o.out);
  BedInfo bi;
  auto bed = make_bed(sc, &bi, !o.quiet);
  const auto body = penetrator_body(sc);
  ImpactResult r = run_impact(sc, bed, body, false, progress_fn(o.quiet));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  {
    h5::AtomicH5 f(o.out + "/results.h5");
    H5::Group root = f.root();
    h5::attr(root, "scenario", sc.to_toml());
    h5::attr(root, "command", "impact");
    write_impact(root, r);
    f.commit();
  }
  json s = base_summary(sc, "impact", bi);
  s.update({{"name", r.name}, {"final_depth_m", r.final_depth}, {"max_depth_m", r.max_depth},
            {"stop_time_s", r.stop_time}, {"stopped", r.stopped}, {"particles", r.particles}, {"steps", r.steps},
            {"wall_s", wall}, {"impact_wall_s", r.wall_s}, {"tip_length_m", r.tip_length}});
  h5::write_text_atomic(o.out + "/summary.json", s.dump(2) + "\n");
  h5::write_text_atomic(o.out + "/scenario.toml", sc.to_toml());
  if (!o.quiet)
    std::printf("%s: final depth %.2f mm, max %.2f mm, at rest at t = %.4f s (%ld steps, %.1f s wall)\n", r.name.c_str(),
                1e3 * r.final_depth, 1e3 * r.max_depth, r.stop_time, r.steps, wall);
  if (sc.b("run.plot") && !o.no_plot) plot(o.out, "impact", o.quiet);
  return 0;
}

int cmd_tips(const Common& o) {
  const auto t0 = std::chrono::steady_clock::now();
  Scenario sc = Scenario::load_file(o.scenario, o.sets);
  prepare_out(o.out);
  BedInfo bi;
  auto bed = make_bed(sc, &bi, !o.quiet);
  TipsResult tr = run_tips(sc, bed, progress_fn(o.quiet));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  {
    h5::AtomicH5 f(o.out + "/results.h5");
    H5::Group root = f.root();
    h5::attr(root, "scenario", sc.to_toml());
    h5::attr(root, "command", "tips");
    H5::Group tg = h5::group(root, "tips");
    for (const auto& r : tr.tips) {
      H5::Group g = h5::group(tg, r.name);
      write_impact(g, r);
    }
    if (!tr.wall_contrast.empty()) {
      H5::Group wg = h5::group(root, "wall_contrast");
      for (const auto& r : tr.wall_contrast) {
        H5::Group g = h5::group(wg, r.bottom);
        write_impact(g, r);
      }
    }
    f.commit();
  }
  json s = base_summary(sc, "tips", bi);
  s.update(tr.summary);
  s["particles"] = bed.n;
  s["wall_s"] = wall;
  h5::write_text_atomic(o.out + "/summary.json", s.dump(2) + "\n");
  h5::write_text_atomic(o.out + "/scenario.toml", sc.to_toml());
  if (!o.quiet) {
    std::printf("%-8s %9s %14s %13s\n", "tip", "angle", "final depth", "tip length");
    for (const auto& j : tr.summary["tips"]) {
      std::string a = j["angle_deg"].is_null() ? "-" : std::to_string(static_cast<int>(j["angle_deg"].get<double>()));
      std::printf("%-8s %9s %11.2f mm %10.2f mm\n", j["name"].get<std::string>().c_str(), a.c_str(),
                  1e3 * j["final_depth_m"].get<double>(), 1e3 * j["tip_length_m"].get<double>());
    }
    std::printf("depth increases as the angle decreases: %s   (%.1f s wall)\n",
                tr.summary["depth_increases_as_angle_decreases"].get<bool>() ? "yes" : "NO", wall);
  }
  if (sc.b("run.plot") && !o.no_plot) plot(o.out, "tips", o.quiet);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"molesim: a planetary mole penetrator in a 2D DEM granular bed"};
  app.require_subcommand(1);
  Common impact_o, tips_o;
  add_common(app.add_subcommand("impact", "one impact of the scenario's penetrator"), impact_o);
  add_common(app.add_subcommand("tips", "the tip study: cones and the ogive from one shared bed"), tips_o);
  auto* keys = app.add_subcommand("keys", "print every scenario key (markdown table)");
  auto* check = app.add_subcommand("check", "validate a scenario file and print the resolved scenario");
  std::string check_file;
  std::vector<std::string> check_sets;
  check->add_option("scenario", check_file)->required();
  check->add_option("--set", check_sets);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (app.got_subcommand("impact")) return cmd_impact(impact_o);
    if (app.got_subcommand("tips")) return cmd_tips(tips_o);
    if (keys->parsed()) { std::cout << schema_markdown(); return 0; }
    if (check->parsed()) { std::cout << Scenario::load_file(check_file, check_sets).to_toml(); return 0; }
  } catch (const InputError& e) {
    std::cerr << "molesim: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "molesim: error: " << e.what() << "\n";
    return 2;
  } catch (const H5::Exception& e) {
    std::cerr << "molesim: HDF5 error: " << e.getDetailMsg() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "molesim: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

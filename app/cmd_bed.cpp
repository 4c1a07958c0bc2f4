// `molesim export-bed` and `molesim effects`.
#include "app/app.hpp"

#include <H5Cpp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "io/bed_io.hpp"
#include "io/h5.hpp"
#include "io/results_h5.hpp"
#include "parallel/spread.hpp"
#include "runs/bed.hpp"
#include "scenarios/effects_catalog.hpp"
#include "scenarios/setup.hpp"

namespace molesim::app {

using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::runs;
using namespace molesim::parallel;

// `molesim effects`: the candidate-effects catalogue (scenarios/effects_catalog.hpp), as JSON or a table.
int cmd_effects(bool as_json) {
  if (as_json) {
    std::cout << effects_json() << "\n";
    return 0;
  }
  for (const auto& e : effects_catalog()) {
    std::printf("%s%s\n  %s\n", e.name.c_str(), e.acts_on_impact ? "" : "  (mole only)", e.description.c_str());
    for (const auto& key : e.params) {
      const KeySpec* k = find_key(key);
      const double def = k->type == KType::Int ? double(std::get<long>(k->def)) : std::get<double>(k->def);
      std::printf("    %-44s default %-8g range [%g, %g] %s\n", key.c_str(), def, k->min, k->max, k->unit.c_str());
    }
  }
  std::printf("switch one on: --set effects.<name>.enabled=true --set effects.<name>.<parameter>=<value>\n");
  return 0;
}

// molesim export-bed: the scenario's initial bed (built, cached or read from bed.file) as a LAMMPS data
// file or CSV (io/bed_io.hpp, docs/interchange.md), written atomically.

int cmd_export_bed(const ExportOpts& e) {
  if (!spread_is_root()) return 0;  // one file, written by one process
  if (e.bench == !e.scenario.empty())
    throw InputError("export-bed: give either a SCENARIO file or --bench (the bed of molesim bench)");
  if (!e.bench && e.particles_given)
    throw InputError("export-bed: --particles goes with --bench; for a scenario use --set bed.particles=N");
  const bedio::Format fmt = bedio::parse_format(e.format);
  const Scenario sc = e.bench ? bench_scenario(e.particles, "verlet", 0, e.sets) : Scenario::load_file(e.scenario, e.sets);
  BedInfo bi;
  if (sc.i("bed.dimension") == 3) {  // a 3D bed is LAMMPS's own data file already: build it, copy it
    if (fmt != bedio::Format::Lammps || e.with_penetrator)
      throw InputError("bed.dimension = 3: export-bed writes a 3D bed as the LAMMPS data file it is; allowed: --format lammps without --with-penetrator");
    engine_preflight(sc, "impact");
    make_bed(sc, &bi, !e.quiet);
    std::error_code ec;
    std::filesystem::copy_file(bed3d_file(sc), e.out, std::filesystem::copy_options::overwrite_existing, ec);
    if (ec) throw InputError("export-bed --out " + e.out + ": " + ec.message());
    return 0;
  }
  molesim::granular::BedState bed = make_bed(sc, &bi, !e.quiet);
  std::vector<bedio::ExtraSphere> extra;
  if (e.with_penetrator) {
    if (sc.s("penetrator.shape") != "disc")
      throw InputError("--with-penetrator: penetrator.shape = \"" + sc.s("penetrator.shape") +
                       "\"; only a disc projectile is a sphere atom (allowed: disc)");
    if (fmt != bedio::Format::Lammps) throw InputError("--with-penetrator needs --format lammps");
    const molesim::granular::Body body = penetrator_body(sc);
    const molesim::granular::BedModel model = bed_model(sc);
    const std::size_t b = place_body(bed, model, body, sc.f("penetrator.x"), sc.f("penetrator.gap"), sc.f("penetrator.speed"), nullptr, sc.s("penetrator.gap_from") == "surface");
    const double* bq = bed.body(b);
    extra.push_back({bq[molesim::granular::BX], bq[molesim::granular::BY], body.circle_radius, body.mass,
                     bq[molesim::granular::BVX], bq[molesim::granular::BVY]});
    bed.clear_bodies();
  }
  bedio::write_bed_file(e.out, fmt, bed, sc.f("bed.width"), extra);
  if (!e.scenario_out.empty()) h5::write_text_atomic(e.scenario_out, sc.to_toml());
  if (!e.quiet)
    std::printf("%s: %zu discs%s, width %.6g m (%s)\n", e.out.c_str(), bed.n, extra.empty() ? "" : " + the projectile",
                sc.f("bed.width"), e.format.c_str());
  return 0;
}

}  // namespace molesim::app

// The effect registry (scenarios/effects/registry.cpp): every unit named as its [effects.<name>]
// table owns exactly its keys, the schema and the catalogue list them in registry order, and
// settle_needed() follows the units' changes_bed_equilibrium flags.
#include <catch2/catch.hpp>

#include <set>
#include <string>

#include "scenarios/effects/unit.hpp"
#include "scenarios/effects_catalog.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

using namespace molesim::scenarios;

TEST_CASE("effect registry: each unit owns effects.<name>.*, enabled first, and the schema lists them in order", "[scenario][effects]") {
  const auto& units = effect_units();
  REQUIRE(units.size() == 9);
  std::set<std::string> names;
  std::vector<std::string> registry_keys;
  for (const auto& u : units) {
    CHECK(names.insert(u.name).second);
    REQUIRE(u.keys.size() >= 2);  // the switch and at least one parameter (the main strength first)
    CHECK(u.keys.front().key == "effects." + u.name + ".enabled");
    CHECK(u.keys.front().type == KType::Bool);
    CHECK(u.apply != nullptr);
    for (const auto& k : u.keys) {
      CHECK(k.key.rfind("effects." + u.name + ".", 0) == 0);
      registry_keys.push_back(k.key);
    }
  }
  std::vector<std::string> schema_keys;
  for (const auto& k : schema())
    if (k.key.rfind("effects.", 0) == 0) schema_keys.push_back(k.key);
  CHECK(schema_keys == registry_keys);
  REQUIRE(effects_catalog().size() == units.size());
  for (std::size_t i = 0; i < units.size(); ++i) {
    CHECK(effects_catalog()[i].name == units[i].name);
    CHECK(effects_catalog()[i].description == units[i].keys.front().doc);
    CHECK(find_effect(units[i].name) == &effects_catalog()[i]);
  }
}

TEST_CASE("effect registry: settle_needed is the units' changes_bed_equilibrium, effect by effect", "[scenario][effects]") {
  CHECK_FALSE(settle_needed(Scenario::defaults()));
  const std::set<std::string> settling = {"rolling_resistance", "hertz", "cohesion", "overburden"};
  for (const auto& u : effect_units()) {
    Scenario sc = Scenario::defaults();
    sc.set(u.keys.front().key + "=true");
    INFO(u.name);
    CHECK(settle_needed(sc) == (settling.count(u.name) > 0));
  }
  Scenario sc = Scenario::defaults();
  sc.set("effects.reflecting_bottom.enabled=true");
  CHECK_FALSE(settle_needed(sc));  // k_factor = 1: the wall the cached bed was relaxed on
  sc.set("effects.reflecting_bottom.k_factor=2");
  CHECK(settle_needed(sc));
}

TEST_CASE("effect registry: the cached bed's model knows only the units in the cached bed (rotation)", "[scenario][effects]") {
  Scenario sc = Scenario::defaults();
  for (const auto& u : effect_units()) sc.set(u.keys.front().key + "=true");
  const auto cached = bed_model(sc, false);
  const auto full = bed_model(sc);
  CHECK(cached.effects.rotation.enabled);
  CHECK_FALSE(cached.effects.rolling.enabled);
  CHECK_FALSE(cached.effects.hertz.enabled);
  CHECK_FALSE(cached.effects.cohesion.enabled);
  CHECK_FALSE(cached.effects.overburden.enabled);
  CHECK(full.effects.rolling.enabled);
  CHECK(full.effects.hertz.enabled);
  CHECK(full.effects.cohesion.enabled);
  CHECK(full.effects.overburden.enabled);
  CHECK(full.bottom.kind == molesim::granular::BottomKind::Standard);
  const auto body = penetrator_body(sc);
  CHECK(body.drag_force == sc.f("effects.tether_drag.force"));
  for (double mu : body.edge_mu) CHECK(mu == sc.f("effects.hull_friction.mu"));
  CHECK(mole_params(sc).e_hammer == sc.f("mole.e_hammer") * (1.0 - sc.f("effects.hammer_restitution.loss")));
}

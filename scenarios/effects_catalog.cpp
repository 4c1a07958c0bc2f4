#include "scenarios/effects_catalog.hpp"

#include <nlohmann/json.hpp>

#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

namespace {
EffectInfo make(const std::string& name, bool impact, bool hammer) {
  EffectInfo e;
  e.name = name;
  e.acts_on_impact = impact;
  e.acts_on_hammer = hammer;
  const std::string prefix = "effects." + name + ".";
  for (const auto& k : schema()) {
    if (k.key.rfind(prefix, 0) != 0) continue;
    if (k.key == prefix + "enabled")
      e.description = k.doc;
    else
      e.params.push_back(k.key);
  }
  return e;
}
}  // namespace

const std::vector<EffectInfo>& effects_catalog() {
  static const std::vector<EffectInfo> c = {
      make("rotation", true, true),          make("rolling_resistance", true, true),
      make("hertz", true, true),             make("cohesion", true, true),
      make("hull_friction", true, true),     make("overburden", true, true),
      make("tether_drag", true, true),       make("reflecting_bottom", true, true),
      make("hammer_restitution", false, true),
  };
  return c;
}

const EffectInfo* find_effect(const std::string& name) {
  for (const auto& e : effects_catalog())
    if (e.name == name) return &e;
  return nullptr;
}

std::string effects_json() {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& e : effects_catalog()) {
    nlohmann::json params = nlohmann::json::array();
    for (const auto& key : e.params) {
      const KeySpec* k = find_key(key);
      double def = k->type == KType::Int ? double(std::get<long>(k->def)) : std::get<double>(k->def);
      params.push_back({{"name", key.substr(key.rfind('.') + 1)}, {"key", key}, {"unit", k->unit},
                        {"min", k->min}, {"max", k->max}, {"default", def}, {"description", k->doc}});
    }
    out.push_back({{"name", e.name}, {"description", e.description}, {"parameters", params},
                   {"acts_on_impact", e.acts_on_impact}, {"acts_on_hammer", e.acts_on_hammer}});
  }
  return out.dump(2);
}

}  // namespace molesim::scenarios

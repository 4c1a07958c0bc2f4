#include "scenarios/effects_catalog.hpp"

#include <nlohmann/json.hpp>

#include "scenarios/effects/unit.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

const std::vector<EffectInfo>& effects_catalog() {
  static const std::vector<EffectInfo> c = [] {
    std::vector<EffectInfo> out;
    for (const auto& u : effect_units()) {
      EffectInfo e;
      e.name = u.name;
      e.description = u.keys.front().doc;
      for (std::size_t k = 1; k < u.keys.size(); ++k) e.params.push_back(u.keys[k].key);
      e.acts_on_impact = u.acts_on_impact;
      e.acts_on_hammer = u.acts_on_hammer;
      out.push_back(std::move(e));
    }
    return out;
  }();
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

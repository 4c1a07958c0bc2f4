#pragma once
// The catalogue of candidate effects, read from the registry (scenarios/effects/registry.cpp): each
// lives in the scenario as [effects.<name>] with `enabled` and named parameters declared by its unit
// (scenarios/effects/<name>.cpp: unit, range, default).  The first parameter is the effect's main
// strength: the sim-to-real diagnosis fits it.  `molesim effects [--json]` prints this catalogue.
#include <string>
#include <vector>

namespace molesim::scenarios {

struct EffectInfo {
  std::string name;                 // "cohesion" -> keys effects.cohesion.*
  std::string description;          // the `enabled` key's documentation
  std::vector<std::string> params;  // full keys, main strength first
  bool acts_on_impact = true;       // changes a single-impact run
  bool acts_on_hammer = true;       // changes a hammering run
};

const std::vector<EffectInfo>& effects_catalog();
const EffectInfo* find_effect(const std::string& name);
// [{"name", "description", "parameters": [{"name", "unit", "min", "max", "default"}]}]
std::string effects_json();

}  // namespace molesim::scenarios

# The scenario files' schema, parsing and the one typed translation to models (setup.cpp).
add_library(molesim_scenarios
  schema.cpp
  scenario.cpp
  setup.cpp
  effects_catalog.cpp
  # the candidate effects: one unit per effect, one registry (docs/physics.md, "Effects")
  effects/registry.cpp
  effects/rotation.cpp
  effects/rolling_resistance.cpp
  effects/hertz.cpp
  effects/cohesion.cpp
  effects/hull_friction.cpp
  effects/overburden.cpp
  effects/tether_drag.cpp
  effects/reflecting_bottom.cpp
  effects/hammer_restitution.cpp
)
target_include_directories(molesim_scenarios PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_scenarios PUBLIC molesim_coupling tomlplusplus::tomlplusplus PRIVATE molesim_warnings)

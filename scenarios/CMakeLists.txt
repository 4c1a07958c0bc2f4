# The scenario files' schema, parsing and the one typed translation to models (setup.cpp).
add_library(molesim_scenarios
  schema.cpp
  scenario.cpp
  setup.cpp
  effects_catalog.cpp
)
target_include_directories(molesim_scenarios PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_scenarios PUBLIC molesim_coupling tomlplusplus::tomlplusplus PRIVATE molesim_warnings)

add_library(molesim_granular
  state.cpp
  neighbor.cpp
  body_contact.cpp
  forces.cpp
  contact_history.cpp
  timestep.cpp
  health.cpp
  simulation.cpp
  deposition.cpp
  bed_extend.cpp
)
target_include_directories(molesim_granular PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_granular PUBLIC molesim_warnings Eigen3::Eigen Boost::headers OpenMP::OpenMP_CXX)
# sqrt without the errno branch (nothing in granular/ reads errno), and FP operations that may be
# evaluated on both sides of a select (nothing here enables or tests FP exceptions): GCC then if-converts
# the spring law's capped update (contact_law.hpp) and vectorises its pair pass.  Neither changes a
# result: no reassociation, no finite-math or signed-zero assumptions.
target_compile_options(molesim_granular PRIVATE -fno-math-errno -fno-trapping-math)

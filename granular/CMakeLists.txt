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
)
target_include_directories(molesim_granular PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_granular PUBLIC molesim_warnings Eigen3::Eigen Boost::headers OpenMP::OpenMP_CXX)
# sqrt without the errno branch (nothing in granular/ reads errno); no other change to FP semantics.
target_compile_options(molesim_granular PRIVATE -fno-math-errno)

# The runners: an impact, the tip study, the hammering mole, the DEM benchmark, and the bed they start
# from (built, cached, settled; a body placed), with the thread policy.
add_library(molesim_runs
  threads.cpp
  bed.cpp
  impact.cpp
  tips.cpp
  hammer.cpp
  bench.cpp
)
target_include_directories(molesim_runs PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(molesim_runs PRIVATE ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(molesim_runs PUBLIC molesim_io molesim_parallel molesim_scenarios molesim_coupling OpenMP::OpenMP_CXX
  PRIVATE molesim_warnings)

add_library(molesim_diagnosis
  data.cpp
  model_runs.cpp
  lm.cpp
  diagnose.cpp
  selfcheck.cpp
  report.cpp
)
target_include_directories(molesim_diagnosis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_diagnosis PUBLIC molesim_runs Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE molesim_warnings)

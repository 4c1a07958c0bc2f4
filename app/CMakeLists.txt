# The `molesim` command: main.cpp parses the options and dispatches; the commands and what they share
# (progress line, run directory, outputs) are a library, so that they can be linked by tests.
add_library(molesim_app progress.cpp run_dir.cpp cmd_runs.cpp cmd_bench.cpp cmd_bed.cpp cmd_diagnose.cpp)
target_include_directories(molesim_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_app PUBLIC molesim_diagnosis molesim_analysis molesim_runs PRIVATE molesim_warnings)
target_compile_definitions(molesim_app PRIVATE MOLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(molesim main.cpp)
target_link_libraries(molesim PRIVATE molesim_app CLI11::CLI11)
set_target_properties(molesim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

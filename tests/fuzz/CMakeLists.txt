# libFuzzer targets (clang only): cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++
#   -DCMAKE_C_COMPILER=clang -DMOLESIM_FUZZ=ON && cmake --build build-fuzz --target fuzz_bed_lammps fuzz_bed_csv
# Commands, corpus and findings: docs/interchange.md.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOLESIM_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

# the scenario parser (docs/fuzzing.md)
add_executable(fuzz_scenario fuzz_scenario.cpp)
target_link_libraries(fuzz_scenario PRIVATE molesim_scenarios)
target_link_options(fuzz_scenario PRIVATE -fsanitize=fuzzer)

# the bed importers (docs/interchange.md)
foreach(fmt lammps csv)
  add_executable(fuzz_bed_${fmt} fuzz_bed_import.cpp ${PROJECT_SOURCE_DIR}/scenarios/bed_io.cpp)
  target_include_directories(fuzz_bed_${fmt} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_bed_${fmt} PRIVATE molesim_granular)
  target_compile_options(fuzz_bed_${fmt} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
  target_link_options(fuzz_bed_${fmt} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_compile_definitions(fuzz_bed_csv PRIVATE MOLESIM_FUZZ_CSV)

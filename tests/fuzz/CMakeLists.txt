# libFuzzer targets: the scenario parser and the measured-data importer (docs/fuzzing.md), and the bed
# importers (docs/interchange.md).
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
#         -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOLESIM_FUZZ=ON -DBUILD_TESTING=OFF
#   cmake --build build-fuzz --target fuzz_scenario fuzz_data fuzz_bed_lammps fuzz_bed_csv
# This directory is always added: without MOLESIM_FUZZ only the regression replays below are built.
if(MOLESIM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOLESIM_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()

# molesim_fuzzer(NAME INPUTS dir-or-file...) for a target NAME.cpp:
#  * with MOLESIM_FUZZ (clang; the libraries are then instrumented, top-level CMakeLists.txt): the
#    fuzzer NAME, linked with -fsanitize=fuzzer;
#  * with BUILD_TESTING (any compiler): NAME_replay (the same target + replay_main.cpp) and the ctest
#    "fuzz regressions: NAME", which feeds it every listed input (the fuzzer's findings in
#    regressions_NAME/ and the seeds); label fuzz-sanitize: it also runs under ASan + UBSan in CI.
function(molesim_fuzzer name)
  cmake_parse_arguments(F "" "" "INPUTS;LIBS" ${ARGN})
  if(NOT F_LIBS)
    set(F_LIBS molesim_io)
  endif()
  if(MOLESIM_FUZZ)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE ${F_LIBS})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endif()
  if(BUILD_TESTING)
    add_executable(${name}_replay ${name}.cpp replay_main.cpp)
    target_link_libraries(${name}_replay PRIVATE ${F_LIBS})
    add_test(NAME "fuzz regressions: ${name}" COMMAND ${name}_replay ${F_INPUTS})
    set_tests_properties("fuzz regressions: ${name}" PROPERTIES LABELS fuzz-sanitize)
    if(TARGET molesim_sanitize_subset)
      add_dependencies(molesim_sanitize_subset ${name}_replay)
    endif()
  endif()
endfunction()

file(GLOB _shipped_scenarios ${PROJECT_SOURCE_DIR}/scenarios/*.toml)
molesim_fuzzer(fuzz_scenario INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions_scenario
               ${PROJECT_SOURCE_DIR}/tests/app/bad_scenarios ${_shipped_scenarios})

# the diagnosis's measured-data importer (a TOML manifest and its CSV run; docs/fuzzing.md)
molesim_fuzzer(fuzz_data INPUTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus_data
               LIBS molesim_diagnosis)

# the bed importers, one fuzzer per format (their regressions are replayed by tests/io/test_bed_io.cpp)
if(MOLESIM_FUZZ)
  foreach(fmt lammps csv)
    add_executable(fuzz_bed_${fmt} fuzz_bed_import.cpp ${PROJECT_SOURCE_DIR}/io/bed_io.cpp)
    target_include_directories(fuzz_bed_${fmt} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(fuzz_bed_${fmt} PRIVATE molesim_granular)
    target_compile_options(fuzz_bed_${fmt} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
    target_link_options(fuzz_bed_${fmt} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
  target_compile_definitions(fuzz_bed_csv PRIVATE MOLESIM_FUZZ_CSV)
endif()

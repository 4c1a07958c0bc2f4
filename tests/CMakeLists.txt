include(Catch)
# The tests labelled "sanitize" are the short subset that CI also runs under ASan + UBSan
# (tools/bootstrap.sh test, build-asan/); this target builds just them and the binary they call.
add_custom_target(molesim_sanitize_subset)
add_dependencies(molesim_sanitize_subset molesim)
function(molesim_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LABEL" ${ARGN})  # LABEL: one or more labels
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE molesim_runs Catch2::Catch2WithMain)
  target_compile_definitions(${name} PRIVATE MOLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MOLESIM_BINARY="$<TARGET_FILE:molesim>")
  if("sanitize" IN_LIST T_LABEL)
    add_dependencies(molesim_sanitize_subset ${name})
  endif()
  if(T_LABEL)
    # one label joined by '-' ("granular-sanitize"): Catch's discovery flattens lists, and ctest -L is
    # a regular expression, so `ctest -L granular` and `ctest -L sanitize` both select it
    list(JOIN T_LABEL "-" _label)
    catch_discover_tests(${name} PROPERTIES LABELS ${_label} ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
  else()
    catch_discover_tests(${name} PROPERTIES ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
  endif()
endfunction()

molesim_test(test_contact SOURCES test_contact.cpp LABEL granular sanitize)
molesim_test(test_three_mass SOURCES test_three_mass.cpp LABEL coupled sanitize)
molesim_test(test_integrators SOURCES test_integrators.cpp LABEL granular)
molesim_test(test_boundaries SOURCES test_boundaries.cpp LABEL granular)
molesim_test(test_geometry SOURCES test_geometry.cpp LABEL granular sanitize)
molesim_test(test_scenario_cli SOURCES test_scenario_cli.cpp LABEL granular sanitize)
molesim_test(test_coupled SOURCES test_coupled.cpp LABEL coupled)
molesim_test(test_tip_trend SOURCES test_tip_trend.cpp LABEL granular)
molesim_test(test_effects SOURCES test_effects.cpp LABEL granular)
molesim_test(test_neighbor SOURCES test_neighbor.cpp LABEL granular)
molesim_test(test_effects_coupled SOURCES test_effects_coupled.cpp LABEL coupled)
molesim_test(test_diagnosis SOURCES test_diagnosis.cpp LABEL diagnosis)
target_link_libraries(test_diagnosis PRIVATE molesim_diagnosis)
molesim_test(test_health SOURCES test_health.cpp LABEL granular)
molesim_test(test_run_output SOURCES test_run_output.cpp LABEL viz)
molesim_test(test_placement SOURCES test_placement.cpp LABEL granular)

# ParaView's own readers (the default one, the legacy XDMF Reader, the Xdmf3 ones) on molesim's XDMF
# descriptors (needs pvpython: Debian paraview + python3-paraview)
add_test(NAME "XDMF: ParaView's readers open impact, tip-study and hammer snapshots as stored"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viz/xdmf_paraview.sh $<TARGET_FILE:molesim>)
set_tests_properties("XDMF: ParaView's readers open impact, tip-study and hammer snapshots as stored" PROPERTIES
                     LABELS viz SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
molesim_test(test_bed_io SOURCES test_bed_io.cpp LABEL granular)
molesim_test(test_resume SOURCES test_resume.cpp LABEL resume sanitize)
molesim_test(test_bad_scenarios SOURCES test_bad_scenarios.cpp LABEL scenario sanitize)

# MPI (parallel/spread.hpp): the API on 1 rank and on 2, and serial vs `mpirun -np 2` runs of the
# tip study and of hammer.compare_tips, compared bit for bit.  Skipped only if mpirun is missing.
add_executable(spread_check spread_check.cpp)
target_link_libraries(spread_check PRIVATE molesim_runs)
add_test(NAME spread_serial COMMAND spread_check)
foreach(mode spread tips hammer input)
  if(mode STREQUAL spread)
    set(bin $<TARGET_FILE:spread_check>)
  else()
    set(bin $<TARGET_FILE:molesim>)
  endif()
  add_test(NAME mpi_${mode} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_compare.sh ${bin} ${PROJECT_SOURCE_DIR}
           ${CMAKE_CURRENT_BINARY_DIR}/mpi_${mode} ${mode})
endforeach()
set_tests_properties(spread_serial mpi_spread mpi_tips mpi_hammer mpi_input PROPERTIES
  LABELS mpi TIMEOUT 180 SKIP_RETURN_CODE 77 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# The bed cache (runs/bed.cpp, io/bed_cache.cpp): a built and a cached bed give identical results; the key
# covers the relaxation's thread count.  Runs in its own private cache folder.
add_test(NAME bed_cache_built_equals_cached COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cache_compare.sh
         $<TARGET_FILE:molesim> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/bed_cache)
set_tests_properties(bed_cache_built_equals_cached PROPERTIES LABELS scenario TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# Behaviour unchanged by moves and refactors: short shipped runs hashed dataset by dataset against
# the checksums recorded before (tests/checksums/run.sh; skipped on another toolchain).  Re-record
# only for a change that is meant to change results:  tests/checksums/run.sh ... record
set(MOLESIM_TOOLCHAIN "${CMAKE_CXX_COMPILER_ID}-${CMAKE_CXX_COMPILER_VERSION}-${CMAKE_BUILD_TYPE}-native=${MOLESIM_NATIVE}-sanitize=${MOLESIM_SANITIZE}")
add_test(NAME checksums_of_short_runs_unchanged COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checksums/run.sh
         $<TARGET_FILE:molesim> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checksums "${MOLESIM_TOOLCHAIN}" check)
set_tests_properties(checksums_of_short_runs_unchanged PROPERTIES LABELS scenario TIMEOUT 600 SKIP_RETURN_CODE 77
                     ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

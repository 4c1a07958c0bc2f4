# The molesim command as a user runs it: bad scenarios, the scenario CLI, what a run prints and keeps,
# resume after a kill, the bed cache, the checksums of short shipped runs, ParaView on the XDMF files.
molesim_test(test_scenario_cli SOURCES test_scenario_cli.cpp LINK molesim_runs LABEL cli sanitize BINARY)
molesim_test(test_run_output SOURCES test_run_output.cpp LINK molesim_runs LABEL cli BINARY)
molesim_test(test_resume SOURCES test_resume.cpp LINK molesim_runs LABEL resume sanitize BINARY)
molesim_test(test_bad_scenarios SOURCES test_bad_scenarios.cpp LINK molesim_runs LABEL scenario sanitize BINARY)

# ParaView's own readers (the default one, the legacy XDMF Reader, the Xdmf3 ones) on molesim's XDMF
# descriptors (needs pvpython: Debian paraview + python3-paraview)
add_test(NAME "XDMF: ParaView's readers open impact, tip-study and hammer snapshots as stored"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viz/xdmf_paraview.sh $<TARGET_FILE:molesim>)
set_tests_properties("XDMF: ParaView's readers open impact, tip-study and hammer snapshots as stored" PROPERTIES
                     LABELS viz SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# The bed cache (runs/bed.cpp, io/bed_cache.cpp): a built and a cached bed give identical results; the key
# covers the relaxation's thread count.  Runs in its own private cache folder.
add_test(NAME bed_cache_built_equals_cached COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cache_compare.sh
         $<TARGET_FILE:molesim> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/bed_cache)
set_tests_properties(bed_cache_built_equals_cached PROPERTIES LABELS scenario TIMEOUT 300 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

# Behaviour unchanged by moves and refactors: short shipped runs hashed dataset by dataset against
# the checksums recorded before (tests/app/checksums/run.sh; skipped on another toolchain).  Re-record
# only for a change that is meant to change results:  tests/app/checksums/run.sh ... record
set(MOLESIM_TOOLCHAIN "${CMAKE_CXX_COMPILER_ID}-${CMAKE_CXX_COMPILER_VERSION}-${CMAKE_BUILD_TYPE}-native=${MOLESIM_NATIVE}-sanitize=${MOLESIM_SANITIZE}")
add_test(NAME checksums_of_short_runs_unchanged COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checksums/run.sh
         $<TARGET_FILE:molesim> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/checksums "${MOLESIM_TOOLCHAIN}" check)
set_tests_properties(checksums_of_short_runs_unchanged PROPERTIES LABELS scenario TIMEOUT 600 SKIP_RETURN_CODE 77
                     ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)

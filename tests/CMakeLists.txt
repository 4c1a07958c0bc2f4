include(Catch)
# The tests labelled "sanitize" are the short subset that CI also runs under ASan + UBSan
# (tools/bootstrap.sh test, build-asan/); this target builds just them and the binary they call.
add_custom_target(molesim_sanitize_subset)
add_dependencies(molesim_sanitize_subset molesim)
# molesim_test(NAME SOURCES ... LINK <library> [LABEL ...] [BINARY]): a Catch2 test linked with ONE
# layer's library (and what that library itself links), so a test shows which layer it needs; BINARY:
# it also runs the molesim command (MOLESIM_BINARY), which it then depends on.
function(molesim_test name)
  cmake_parse_arguments(T "BINARY" "LINK" "SOURCES;LABEL" ${ARGN})  # LABEL: one or more labels
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LINK} Catch2::Catch2WithMain)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/granular)
  target_compile_definitions(${name} PRIVATE MOLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(T_BINARY)
    target_compile_definitions(${name} PRIVATE MOLESIM_BINARY="$<TARGET_FILE:molesim>")
    add_dependencies(${name} molesim)
  endif()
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

# Grouped by layer, each folder's tests linking only that layer (tests/granular links nothing but
# granular/): granular, mole, coupling, scenarios, io, runs, parallel, analysis, diagnosis, and app (the molesim
# command as a user runs it).
foreach(layer granular mole coupling scenarios io runs parallel analysis diagnosis app)
  add_subdirectory(${layer})
endforeach()



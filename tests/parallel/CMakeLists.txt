# MPI (parallel/spread.hpp): the API on 1 rank and on 2, and serial vs `mpirun -np 2` runs of the
# tip study and of hammer.compare_tips, compared bit for bit.  Skipped only if mpirun is missing.
add_executable(spread_check spread_check.cpp)
target_link_libraries(spread_check PRIVATE molesim_io molesim_parallel)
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

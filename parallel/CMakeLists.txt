# The MPI spread of independent runs over ranks (the MPI C API; the C++ bindings are deprecated and
# would need libmpi_cxx).  It knows the errors it carries between ranks (InputError, BlowUp, HDF5's).
add_library(molesim_parallel spread.cpp)
target_include_directories(molesim_parallel PUBLIC ${PROJECT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(molesim_parallel PUBLIC molesim_scenarios nlohmann_json::nlohmann_json hdf5::hdf5_cpp hdf5::hdf5
  MPI::MPI_C OpenMP::OpenMP_CXX PRIVATE molesim_warnings)
target_compile_definitions(molesim_parallel PUBLIC OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)

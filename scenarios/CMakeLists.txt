add_library(molesim_scenarios
  schema.cpp
  scenario.cpp
  h5.cpp
  xdmf.cpp
  checkpoint.cpp
  setup.cpp
  impact.cpp
  tips.cpp
  hammer.cpp
  bench.cpp
  bed_io.cpp
  effects_catalog.cpp
  spread.cpp
  codec.cpp
)
target_include_directories(molesim_scenarios PUBLIC ${PROJECT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_include_directories(molesim_scenarios PRIVATE ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(molesim_scenarios PUBLIC molesim_coupling tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json hdf5::hdf5_cpp hdf5::hdf5)
# spread.cpp: the MPI C API (C++ bindings skipped: deprecated, and they would need libmpi_cxx)
target_link_libraries(molesim_scenarios PUBLIC MPI::MPI_C OpenMP::OpenMP_CXX)
target_compile_definitions(molesim_scenarios PUBLIC OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)

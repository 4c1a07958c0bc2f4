# Result IO: the run records (results.hpp) and their formats -- HDF5 + XDMF, CBOR, checkpoints --,
# the bed cache on disk, bed import/export (LAMMPS data, CSV).
add_library(molesim_io
  h5.cpp
  results_h5.cpp
  xdmf.cpp
  codec.cpp
  checkpoint.cpp
  bed_cache.cpp
  bed_io.cpp
)
target_include_directories(molesim_io PUBLIC ${PROJECT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(molesim_io PUBLIC molesim_scenarios nlohmann_json::nlohmann_json hdf5::hdf5_cpp hdf5::hdf5
  PRIVATE molesim_warnings)

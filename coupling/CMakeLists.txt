add_library(molesim_coupling
  penetrator.cpp
  mole_coupler.cpp
  native_bed.cpp
  lammps_bed.cpp
)
target_include_directories(molesim_coupling PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_coupling PUBLIC molesim_granular molesim_mole)
if(LAMMPS_FOUND)
  target_link_libraries(molesim_coupling PRIVATE LAMMPS::lammps)
  target_compile_definitions(molesim_coupling PRIVATE MOLESIM_HAVE_LAMMPS)
endif()

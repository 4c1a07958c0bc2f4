cmake_minimum_required(VERSION 3.25)
project(molesim VERSION 0.1 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

option(MOLESIM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(MOLESIM_NATIVE "Tune for the build machine (-march=native)" OFF)
option(MOLESIM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; implies ASan + UBSan; docs/fuzzing.md, docs/interchange.md)" OFF)

# Dependencies: Debian 12 packages only (see README and docs/dependencies.md).
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED CONFIG)
find_package(SUNDIALS 6.4 REQUIRED CONFIG COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(OpenMP REQUIRED)
# MPI spreads independent runs over ranks (parallel/spread.cpp); only the C API is used.
find_package(MPI REQUIRED COMPONENTS C)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(tomlplusplus 3 REQUIRED CONFIG)
find_package(Catch2 2.13 REQUIRED CONFIG)
# The second bed engine (coupling/lammps_bed.cpp, bed.engine = "lammps"): Debian's liblammps-dev.
# Optional: without it molesim builds with the native engine only and a scenario that asks for LAMMPS
# gets one line and exit 2.  MOLESIM_LAMMPS=OFF builds without it even where it is installed.
option(MOLESIM_LAMMPS "Build the LAMMPS bed engine when liblammps-dev is found" ON)
if(MOLESIM_LAMMPS)
  find_package(LAMMPS CONFIG QUIET)
endif()
if(LAMMPS_FOUND)
  message(STATUS "LAMMPS engine: on (liblammps ${LAMMPS_VERSION})")
else()
  message(STATUS "LAMMPS engine: off (liblammps-dev not found, or MOLESIM_LAMMPS=OFF)")
endif()

add_library(molesim_warnings INTERFACE)
target_compile_options(molesim_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(MOLESIM_SANITIZE)
  target_compile_options(molesim_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(molesim_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(MOLESIM_FUZZ)  # everything linked into a fuzz target gets ASan/UBSan and coverage
  target_compile_options(molesim_warnings INTERFACE -fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer)
  target_link_options(molesim_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(MOLESIM_NATIVE)
  target_compile_options(molesim_warnings INTERFACE -march=native)
endif()

# The bed builder's version: a hash of every source that deposits, relaxes or stores a bed, and of the
# compiler and flags that built it.  A cached bed is keyed by it (scenarios/setup.cpp, bed_cache_key),
# so a bed left by other code or another build is never reused.  CMake re-runs when one of them changes.
set(MOLESIM_BED_BUILDER_SOURCES)
file(GLOB _granular_src ${PROJECT_SOURCE_DIR}/granular/*.cpp ${PROJECT_SOURCE_DIR}/granular/*.hpp)
list(SORT _granular_src)
# (the effect units too: the rotation unit translates its keys into the cached bed's model; and the
# field list and HDF5 archive the cache file is written with; and the LAMMPS engine, whose 3D builder
# deposits and settles the 3D beds)
file(GLOB _effect_src ${PROJECT_SOURCE_DIR}/scenarios/effects/*.cpp ${PROJECT_SOURCE_DIR}/scenarios/effects/*.hpp)
list(SORT _effect_src)
list(APPEND MOLESIM_BED_BUILDER_SOURCES ${_granular_src} ${_effect_src} ${PROJECT_SOURCE_DIR}/scenarios/setup.cpp
     ${PROJECT_SOURCE_DIR}/scenarios/schema.cpp ${PROJECT_SOURCE_DIR}/runs/bed.cpp
     ${PROJECT_SOURCE_DIR}/io/bed_cache.cpp ${PROJECT_SOURCE_DIR}/io/fields.hpp ${PROJECT_SOURCE_DIR}/io/checkpoint.cpp
     ${PROJECT_SOURCE_DIR}/io/h5.cpp ${PROJECT_SOURCE_DIR}/coupling/lammps_bed.cpp)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MOLESIM_BED_BUILDER_SOURCES})
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
set(_bed_id "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}} sanitize=${MOLESIM_SANITIZE} fuzz=${MOLESIM_FUZZ} native=${MOLESIM_NATIVE}")
foreach(f ${MOLESIM_BED_BUILDER_SOURCES})
  file(SHA256 ${f} _h)
  file(RELATIVE_PATH _rel ${PROJECT_SOURCE_DIR} ${f})
  string(APPEND _bed_id ";${_rel}=${_h}")
endforeach()
string(SHA256 MOLESIM_BED_BUILDER_VERSION "${_bed_id}")
configure_file(${PROJECT_SOURCE_DIR}/runs/bed_builder_version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/bed_builder_version.hpp @ONLY)

# Dependency direction: app -> diagnosis -> runs -> coupling -> {granular, mole}; beside the chain,
# runs use io (result formats, the bed cache), parallel (the MPI spread) and scenarios (the one
# translation of scenario keys to models); analysis (summaries, fits, rankings) reads io's records.  docs/architecture.md has the picture.
add_subdirectory(granular)
add_subdirectory(mole)
add_subdirectory(coupling)
add_subdirectory(scenarios)
add_subdirectory(io)
add_subdirectory(parallel)
add_subdirectory(runs)
add_subdirectory(analysis)
add_subdirectory(diagnosis)
add_subdirectory(app)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(tests/fuzz)  # libFuzzer targets (MOLESIM_FUZZ) and their regression replays (tests)

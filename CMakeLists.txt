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
option(MOLESIM_FUZZ "Build the libFuzzer targets (clang only; tests/fuzz, docs/interchange.md)" OFF)

# Dependencies: Debian 12 packages only (see README and docs/dependencies.md).
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED CONFIG)
find_package(SUNDIALS 6.4 REQUIRED CONFIG COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(OpenMP REQUIRED)
# MPI spreads independent runs over ranks (scenarios/spread.cpp); only the C API is used.
find_package(MPI REQUIRED COMPONENTS C)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(tomlplusplus 3 REQUIRED CONFIG)
find_package(Catch2 2.13 REQUIRED CONFIG)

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

# Dependency direction: app -> diagnosis -> scenarios -> coupling -> {granular, mole}
add_subdirectory(granular)
add_subdirectory(mole)
add_subdirectory(coupling)
add_subdirectory(scenarios)
add_subdirectory(diagnosis)
add_subdirectory(app)

if(MOLESIM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

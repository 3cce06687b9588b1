cmake_minimum_required(VERSION 3.25)
project(nephele VERSION 0.1.0 LANGUAGES CXX)

# nephele: volumetric metaball clouds from satellite images (Dobashi et al. 1999 and beyond).

option(NEPHELE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(NEPHELE_BUILD_BENCHMARKS "Build the Google Benchmark programs in bench/" OFF)
# libFuzzer targets for the readers (needs clang; the `fuzz` preset, scripts/fuzz.sh). Without
# it, the same targets build as replay programs that the tests run on the corpus.
option(NEPHELE_BUILD_FUZZERS "Build the fuzz targets with libFuzzer (clang)" OFF)
# Warnings as errors (the `werror` preset; scripts/run-tests.sh and so CI build with it).
option(NEPHELE_WERROR "Treat compiler warnings as errors" OFF)
# The Python module `nephele` (python/, pybind11 from Debian): import it with
# PYTHONPATH=build/python, or install it with cmake --install. scripts/run-tests.sh turns it on.
option(NEPHELE_BUILD_PYTHON "Build the Python module nephele (pybind11)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# One place for the warnings every target gets (pbrt-v4's pbrt_warnings).
add_library(nephele_warnings INTERFACE)
target_compile_options(nephele_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<IF:$<CXX_COMPILER_ID:GNU>,-Wshadow=local,-Wshadow-uncaptured-local>)
if(NEPHELE_WERROR)
  target_compile_options(nephele_warnings INTERFACE -Werror)
endif()

find_package(GDAL CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc video photo)
find_package(tinyxml2 REQUIRED)

if(NEPHELE_BUILD_PYTHON)
  # The static library goes into a shared Python extension.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()
add_subdirectory(src/modules)  # GDAL, OpenCV, OpenVDB behind dlopen (util/module.h)
add_subdirectory(src/nephele)
add_subdirectory(apps/nephele)
add_subdirectory(web)  # the browser viewer's page (nephele view), when node and npm are there

if(NEPHELE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NEPHELE_BUILD_PYTHON)
  add_subdirectory(python)  # after enable_testing(): it registers the pytest suite
endif()
if(NEPHELE_BUILD_TESTS OR NEPHELE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(NEPHELE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

cmake_minimum_required(VERSION 3.25)
project(pdma VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Pinning-based distributed multi-agent secondary control for islanded microgrids")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Release is -O3 (CMake's default Release flags are "-O3 -DNDEBUG" for GCC/Clang); never -ffast-math.

option(PDMA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PDMA_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(PDMA_WITH_MPI "Distributed dataset generation with MPI (on when found)" ON)
option(PDMA_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang and libclang-rt-14-dev)" OFF)
option(PDMA_NATIVE "Compile with -march=native (figures in docs say when it was used)" OFF)
set(PDMA_SANITIZE "" CACHE STRING "Sanitizers, e.g. 'address;undefined' (tests only)")
option(PDMA_PYTHON "Build the Python module pdma (python/; when pybind11 and Python 3 are found)" ON)

include(GNUInstallDirs)
include(FeatureSummary)
include(cmake/pdmaDependencies.cmake)
include(cmake/pdmaWarnings.cmake)

# The parts, bottom to top (docs/architecture.md): every arrow points to a part added before it.
foreach(part core pinning infer interop datafile generator trainer microgrid simulation pipeline cli)
  add_subdirectory(${part})
endforeach()

set(PDMA_HAVE_PYTHON OFF)
if(PDMA_PYTHON AND NOT PDMA_SANITIZE)
  add_subdirectory(python)
endif()

if(PDMA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PDMA_FUZZ AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/CMakeLists.txt)
  add_subdirectory(tests/fuzz)
endif()
if(PDMA_BUILD_BENCH AND benchmark_FOUND)
  add_subdirectory(bench)
endif()

add_feature_info(tests PDMA_BUILD_TESTS "GoogleTest suite through ctest")
add_feature_info(bench PDMA_BUILD_BENCH "Google Benchmark programs in bench/")
add_feature_info(mpi PDMA_HAVE_MPI "mpirun -np R pdma generate")
add_feature_info(python PDMA_HAVE_PYTHON "the Python module pdma (PYTHONPATH=build/python)")
add_feature_info(native PDMA_NATIVE "-march=native")
feature_summary(WHAT ALL)

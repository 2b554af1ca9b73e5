cmake_minimum_required(VERSION 3.25)
project(maglev VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(MAGLEV_BUILD_TESTS "Build the unit tests" ON)
option(MAGLEV_WERROR "Treat warnings in the project's own code as errors" ON)
# MAGLEV_SANITIZE (sanitizers on the project's code and tests) and MAGLEV_FUZZ (fuzz/): before
# the packages and targets, which they affect (docs/reliability.md).
include(${CMAKE_SOURCE_DIR}/cmake/MaglevHardening.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Boost 1.74 REQUIRED)
# Result files (docs/formats.md 2.6, docs/dependencies.md): HDF5 for timeseries.h5, matio for
# the .mat export (both from Debian: libhdf5-dev, libmatio-dev).
# Through pkg-config: CMake's FindHDF5 needs the C language enabled.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

# Determinism (SPEC 5): no fused multiply-add contraction, no fast-math, in every build.
set(MAGLEV_FP_FLAGS -ffp-contract=off -fno-fast-math -fno-trapping-math)
# -Wno-restrict: GCC 12 reports false positives inside std::string operator+ (GCC bug 105329).
set(MAGLEV_WARN_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND MAGLEV_WARN_FLAGS -Wno-restrict)
endif()
if(MAGLEV_WERROR)
  list(APPEND MAGLEV_WARN_FLAGS -Werror)
endif()

file(GLOB_RECURSE MAGLEV_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/src/maglev/*.cc)
list(FILTER MAGLEV_CORE_SOURCES EXCLUDE REGEX ".*/cli/main\\.cc$")

add_library(maglev_core STATIC ${MAGLEV_CORE_SOURCES})
target_include_directories(maglev_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_compile_options(maglev_core PRIVATE ${MAGLEV_WARN_FLAGS} PUBLIC ${MAGLEV_FP_FLAGS})
target_compile_definitions(maglev_core PUBLIC MAGLEV_VERSION="${PROJECT_VERSION}" MAGLEV_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Third-party headers are SYSTEM so that -Werror applies to our code only.
target_link_libraries(maglev_core PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json Boost::headers CLI11::CLI11 PRIVATE PkgConfig::HDF5 PkgConfig::MATIO)
set_target_properties(maglev_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Precompiled third-party and standard headers (compile time: docs/performance.md, "Build and CI
# time"). Only headers outside the project, so a project header's edit rebuilds as before.
option(MAGLEV_PCH "Precompile the heavy third-party headers" ON)
set(MAGLEV_PCH_HEADERS <algorithm> <array> <cmath> <cstdint> <filesystem> <functional> <map>
  <memory> <string> <string_view> <vector> <nlohmann/json.hpp> <toml++/toml.h> <Eigen/Core>
  <boost/numeric/odeint/stepper/runge_kutta4.hpp> <boost/numeric/odeint/algebra/array_algebra.hpp>)
if(MAGLEV_PCH)
  target_precompile_headers(maglev_core PRIVATE ${MAGLEV_PCH_HEADERS})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # With the standard headers precompiled, GCC 12 no longer treats the string code it inlines
    # as system-header code and reports its known false positives (GCC bug 105329 and kin).
    list(APPEND MAGLEV_WARN_FLAGS -Wno-stringop-overflow -Wno-array-bounds)
    target_compile_options(maglev_core PRIVATE -Wno-stringop-overflow -Wno-array-bounds)
  endif()
endif()

add_executable(maglev ${CMAKE_SOURCE_DIR}/src/maglev/cli/main.cc)
target_compile_options(maglev PRIVATE ${MAGLEV_WARN_FLAGS})
target_link_libraries(maglev PRIVATE maglev_core)
find_package(Threads REQUIRED)
target_link_libraries(maglev PRIVATE Threads::Threads)

if(MAGLEV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB_RECURSE MAGLEV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*_test.cc)
  add_executable(maglev_tests ${MAGLEV_TEST_SOURCES})
  target_compile_options(maglev_tests PRIVATE ${MAGLEV_WARN_FLAGS})
  target_link_libraries(maglev_tests PRIVATE maglev_core GTest::gtest_main Threads::Threads
    PkgConfig::MATIO)  # the .mat export is read back with matio's own reader
  target_include_directories(maglev_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(maglev_tests PRIVATE MAGLEV_BINARY="$<TARGET_FILE:maglev>")
  add_dependencies(maglev_tests maglev)
  if(MAGLEV_PCH)
    target_precompile_headers(maglev_tests PRIVATE ${MAGLEV_PCH_HEADERS} <gtest/gtest.h>)
  endif()
  gtest_discover_tests(maglev_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()

# Benchmarks (Google Benchmark): `make bench`.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(maglev_bench ${CMAKE_SOURCE_DIR}/bench/maglev_bench.cc)
  target_compile_options(maglev_bench PRIVATE ${MAGLEV_WARN_FLAGS})
  target_link_libraries(maglev_bench PRIVATE maglev_core benchmark::benchmark)
endif()

if(MAGLEV_BUILD_TESTS)
  # docs/formats.md's key table is generated from `maglev keys --markdown` and must be current.
  add_test(NAME docs.keys_table_current
           COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/gen_keys_doc.sh --check $<TARGET_FILE:maglev>)
endif()

if(MAGLEV_BUILD_TESTS)
  # A real single-node Slurm cluster runs docs/sweeps.md's job array (scripts/slurm_cluster_test.sh;
  # skipped, with the reason printed, where the daemons cannot start).
  add_test(NAME cluster.slurm
           COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/slurm_cluster_test.sh $<TARGET_FILE:maglev>)
  set_tests_properties(cluster.slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# Python package `maglev` (python/, docs/python.md): built when pybind11 and the Python headers
# are found (Debian's /usr/bin/python3 by default), skipped with a message otherwise.
option(MAGLEV_BUILD_PYTHON "Build the Python package (needs pybind11-dev and python3-dev)" ON)
if(MAGLEV_BUILD_PYTHON)
  add_subdirectory(python)
else()
  set(MAGLEV_PYTHON_MODULE OFF)
  message(STATUS "maglev Python module: not built (MAGLEV_BUILD_PYTHON=OFF)")
endif()
if(MAGLEV_BUILD_TESTS AND MAGLEV_PYTHON_MODULE)
  add_test(NAME python.pytest
           COMMAND ${MAGLEV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_SOURCE_DIR}/tests/python)
  set_tests_properties(python.pytest PROPERTIES TIMEOUT 900
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MAGLEV_BINARY=$<TARGET_FILE:maglev>")
  # The notebooks of examples/notebooks/, executed headless (nbclient + ipykernel), and checked
  # to be committed without outputs (scripts/run_notebooks.py).
  add_test(NAME examples.notebooks
           COMMAND ${MAGLEV_PYTHON} ${CMAKE_SOURCE_DIR}/scripts/run_notebooks.py
                   ${CMAKE_SOURCE_DIR}/examples/notebooks)
  set_tests_properties(examples.notebooks PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MAGLEV_BINARY=$<TARGET_FILE:maglev>")
endif()

# Sanitized runs (ctest environment) and the fuzz targets: cmake/MaglevHardening.cmake.
maglev_hardening_finalize()

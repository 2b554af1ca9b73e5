# Hardening builds (issue 5, docs/reliability.md): sanitizers for the project's code and tests, and
# the libFuzzer targets of fuzz/. Included by the top-level CMakeLists.txt before the third-party
# packages are found and before any target is defined.
#
#   -DMAGLEV_SANITIZE=address,undefined   instrument every target of this project (maglev_core,
#                                         maglev, maglev_tests, maglev_bench, the fuzzers); GCC or
#                                         Clang. `make sanitize` builds this in build-asan.
#   -DMAGLEV_FUZZ=ON                      build the libFuzzer targets of fuzz/ (Clang only);
#                                         `make fuzz` builds them in build-fuzz and runs them.
#
# Debian's system libraries (libgtest, libtomlplusplus) are not instrumented; the header-only ones
# (Eigen, Boost, nlohmann_json, CLI11) are, as they are compiled into our objects. In a fuzz build
# toml++ is used header-only too, so that the fuzzer sees (and instruments) the TOML parser.

set(MAGLEV_SANITIZE "" CACHE STRING
    "Comma-separated -fsanitize= list for the project's code and tests (e.g. address,undefined); empty: none")
option(MAGLEV_FUZZ "Build the libFuzzer targets in fuzz/ (needs Clang)" OFF)

if(MAGLEV_SANITIZE)
  # Every finding is fatal (no recovery), with a usable stack trace.
  set(MAGLEV_SANITIZE_FLAGS -fsanitize=${MAGLEV_SANITIZE} -fno-omit-frame-pointer
      -fno-sanitize-recover=all)
  if(MAGLEV_SANITIZE MATCHES "undefined")
    # Also report float -> integer conversions that overflow (not part of `undefined` in GCC).
    list(APPEND MAGLEV_SANITIZE_FLAGS -fsanitize=float-cast-overflow)
  endif()
  add_compile_options(${MAGLEV_SANITIZE_FLAGS})
  add_link_options(${MAGLEV_SANITIZE_FLAGS})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 with the sanitizers' inlining flags the counting operator new/delete pair of
    # tests/sim/allocation_test.cc (malloc/free inside replaced global operators) as mismatched;
    # a false positive for replacement allocation functions, so not an error here.
    add_compile_options(-Wno-mismatched-new-delete)
  endif()
  message(STATUS "maglev: sanitizers ${MAGLEV_SANITIZE} on the project's code and tests")
endif()

if(MAGLEV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MAGLEV_FUZZ needs Clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # toml++ header-only (the target find_package(tomlplusplus) would import is defined first, so the
  # package's own config leaves it alone): the parser is compiled with coverage and sanitizers.
  if(NOT TARGET tomlplusplus::tomlplusplus)
    find_path(MAGLEV_TOML_INCLUDE_DIR toml++/toml.h REQUIRED)
    add_library(tomlplusplus::tomlplusplus INTERFACE IMPORTED)
    set_target_properties(tomlplusplus::tomlplusplus PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${MAGLEV_TOML_INCLUDE_DIR}"
      INTERFACE_COMPILE_DEFINITIONS "TOML_HEADER_ONLY=1")
  endif()
endif()

# Called at the end of the top-level CMakeLists.txt, once every target and test exists.
function(maglev_hardening_finalize)
  if(MAGLEV_FUZZ)
    add_subdirectory(${CMAKE_SOURCE_DIR}/fuzz ${CMAKE_BINARY_DIR}/fuzz)
  endif()
  if(NOT MAGLEV_SANITIZE OR NOT MAGLEV_BUILD_TESTS)
    return()
  endif()
  # The tests inherit ASAN_OPTIONS / UBSAN_OPTIONS from ctest's environment (`make sanitize` sets
  # them); the sanitizers' defaults already stop at the first error and report leaks.
  if(TEST python.pytest)
    # The extension module is instrumented but python3 is not: the sanitizer runtimes must be
    # preloaded, and CPython's own allocations at exit are not leaks of ours.
    set(preload "")
    foreach(rt libasan.so libubsan.so)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${rt}
                      OUTPUT_VARIABLE path OUTPUT_STRIP_TRAILING_WHITESPACE)
      if(IS_ABSOLUTE "${path}" AND EXISTS "${path}")
        list(APPEND preload ${path})
      endif()
    endforeach()
    list(JOIN preload " " preload)
    set_property(TEST python.pytest APPEND PROPERTY ENVIRONMENT
      "LD_PRELOAD=${preload}"
      "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0"
      "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  endif()
endfunction()

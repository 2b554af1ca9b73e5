# libFuzzer targets (issue 5, docs/reliability.md): `make fuzz` configures this with Clang,
# -DMAGLEV_FUZZ=ON -DMAGLEV_SANITIZE=address,undefined (cmake/MaglevHardening.cmake), builds the
# two targets below and runs each for a bounded time on the seed corpora in fuzz/corpus/.
#
# Only the code under test is compiled for fuzzing (the scenario reader and the CSV reader), with
# coverage instrumentation (-fsanitize=fuzzer-no-link), so a fuzz build takes well under a minute.

add_library(maglev_fuzz_io STATIC
  ${CMAKE_SOURCE_DIR}/src/maglev/io/config.cc
  ${CMAKE_SOURCE_DIR}/src/maglev/io/csv_reader.cc
  ${CMAKE_SOURCE_DIR}/src/maglev/io/files.cc
  ${CMAKE_SOURCE_DIR}/src/maglev/load/time_function.cc)
target_include_directories(maglev_fuzz_io PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_compile_options(maglev_fuzz_io PRIVATE ${MAGLEV_WARN_FLAGS}
  PUBLIC ${MAGLEV_FP_FLAGS} -fsanitize=fuzzer-no-link)
target_link_libraries(maglev_fuzz_io PUBLIC tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

foreach(name scenario csv)
  add_executable(maglev_fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzzer.cc)
  target_compile_options(maglev_fuzz_${name} PRIVATE ${MAGLEV_WARN_FLAGS})
  target_link_libraries(maglev_fuzz_${name} PRIVATE maglev_fuzz_io)
  target_link_options(maglev_fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()

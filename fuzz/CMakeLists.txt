# Fuzz targets, one a reader (fuzz/README.md). With NEPHELE_BUILD_FUZZERS (clang) they link
# libFuzzer; otherwise replay_main.cpp runs them over the seed corpus and the regressions, as
# tests.
set(fuzz_targets fuzz_model fuzz_flow_json fuzz_svg fuzz_image)
foreach(target IN LISTS fuzz_targets)
  if(NEPHELE_BUILD_FUZZERS)
    add_executable(${target} ${target}.cpp)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${target} ${target}.cpp replay_main.cpp)
    add_test(NAME fuzz_replay/${target}
             COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target}
                     ${PROJECT_SOURCE_DIR}/tests/data/bad)
  endif()
  target_link_libraries(${target} PRIVATE nephele_lib nephele_warnings)
endforeach()

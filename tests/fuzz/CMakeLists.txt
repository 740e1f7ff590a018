# Fuzz targets (tests/fuzz/targets.cpp) for the NC parser + controller and
# every file loader (the trace reader, CSV and binary, included). Two drivers:
#   pivot_fuzz_replay  (always, any compiler): replays tests/fuzz/corpus/<t>/
#                      as ctest tests fuzz_replay.<t> (label fuzz)
#   pivot_fuzz         (PIVOT_FUZZ=ON, clang): the libFuzzer binary that
#                      tools/fuzz runs for a timed campaign
add_library(pivot_fuzz_targets STATIC targets.cpp parser_target.cpp aacmm_target.cpp)
target_link_libraries(pivot_fuzz_targets PUBLIC pivot::interpreter pivot::machines pivot::offsets pivot::params
                                                pivot::calibration pivot::sim)
target_compile_definitions(pivot_fuzz_targets PRIVATE PIVOT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
pivot_target_warnings(pivot_fuzz_targets)

add_executable(pivot_fuzz_replay replay_main.cpp)
target_link_libraries(pivot_fuzz_replay PRIVATE pivot_fuzz_targets)
pivot_target_warnings(pivot_fuzz_replay)

foreach(t IN ITEMS parser nc nc5 offsets params machine calibrate aacmm robot trace)
  add_test(NAME fuzz_replay.${t}
           COMMAND pivot_fuzz_replay ${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  set_tests_properties(fuzz_replay.${t} PROPERTIES LABELS fuzz TIMEOUT ${PIVOT_TEST_TIMEOUT})
endforeach()

if(PIVOT_FUZZ)
  # The parser alone: three sources, no Eigen (quick to build for long runs).
  add_executable(pivot_fuzz_parser parser_target.cpp ${CMAKE_SOURCE_DIR}/interpreter/src/parser.cpp
                                   ${CMAKE_SOURCE_DIR}/interpreter/src/source.cpp)
  target_include_directories(pivot_fuzz_parser PRIVATE ${CMAKE_SOURCE_DIR}/interpreter/include
                                                       ${CMAKE_SOURCE_DIR}/diag/include)
  target_compile_definitions(pivot_fuzz_parser PRIVATE PIVOT_LIBFUZZER_MAIN)
  target_link_options(pivot_fuzz_parser PRIVATE -fsanitize=fuzzer)
  add_executable(pivot_fuzz libfuzzer_main.cpp)
  target_link_libraries(pivot_fuzz PRIVATE pivot_fuzz_targets)
  target_link_options(pivot_fuzz PRIVATE -fsanitize=fuzzer)
endif()

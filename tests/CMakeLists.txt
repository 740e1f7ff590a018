include(GoogleTest)
set(PIVOT_TEST_DATA_DIR "${CMAKE_SOURCE_DIR}")
# shared/ sits beside the repository (../shared); tests that need it skip
# with a message when it is absent.
get_filename_component(PIVOT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" ABSOLUTE)

function(pivot_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    PIVOT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    PIVOT_SHARED_DIR="${PIVOT_SHARED_DIR}"
    PIVOT_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

add_subdirectory(kinematics)
add_subdirectory(calibration)
add_subdirectory(hybrid)
add_subdirectory(probing)
add_subdirectory(offsets)
add_subdirectory(params)
add_subdirectory(machines)
add_subdirectory(interpreter)
add_subdirectory(tools)
add_subdirectory(bench)
add_subdirectory(golden)
add_subdirectory(post)
add_subdirectory(app)

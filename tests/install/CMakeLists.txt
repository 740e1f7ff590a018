# The installed package works for another CMake project: install this build
# into a fresh prefix, configure and build tests/install/consumer against it
# with find_package(pivot), run the consumer (it checks its own results).
string(REPLACE ";" " " pivot_install_test_flags "${PIVOT_SANITIZE_FLAGS}")
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DPIVOT_BUILD_DIR=${CMAKE_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
    -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    "-DEXTRA_FLAGS=${pivot_install_test_flags}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install.find_package_consumer PROPERTIES
  LABELS "install;slow" TIMEOUT ${PIVOT_SLOW_TEST_TIMEOUT}
  # It builds a consumer: keep it from running beside the other builds' tests.
  RUN_SERIAL TRUE)

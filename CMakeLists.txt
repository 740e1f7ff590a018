cmake_minimum_required(VERSION 3.25)
project(pivot VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(PIVOT_BUILD_TESTS "Build the test suite" ON)
option(PIVOT_BUILD_BENCH "Build the Google Benchmark targets" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)

option(PIVOT_WERROR "Treat compiler warnings as errors (tools/test turns it on when CI=true)" OFF)
option(PIVOT_SANITIZE "Build everything with ASan + UBSan (and float-cast-overflow), no recovery" OFF)
set(PIVOT_TEST_TIMEOUT 300 CACHE STRING "ctest TIMEOUT (s) of each test")
set(PIVOT_SLOW_TEST_TIMEOUT 900 CACHE STRING "ctest TIMEOUT (s) of each test labelled slow")

# errno is read only after system calls, never after a math function, so the
# compiler need not keep libm's errno: sqrt becomes one instruction and a
# libm call is known to leave memory alone. The results are the same bits
# (IEEE operations as before; nothing here is -ffast-math): the traces and
# goldens compare byte for byte. Measured in tools/bench.md (2026-12-25,
# third stop): run without trace 4 % less time.
add_compile_options(-fno-math-errno)

if(PIVOT_SANITIZE)
  # GCC's -fsanitize=undefined leaves out float-cast-overflow (double -> int
  # out of range), so it is named; -fno-sanitize-recover makes every report
  # fail the test that caused it.
  set(PIVOT_SANITIZE_FLAGS -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
      -fno-omit-frame-pointer)
  add_compile_options(${PIVOT_SANITIZE_FLAGS})
  add_link_options(${PIVOT_SANITIZE_FLAGS})
endif()

# ThreadSanitizer (the tsan preset): the code that runs on more than one
# thread (sim::SummaryThread, the regress pool). Not with PIVOT_SANITIZE.
option(PIVOT_TSAN "Build everything with ThreadSanitizer, no recovery" OFF)
if(PIVOT_TSAN)
  if(PIVOT_SANITIZE)
    message(FATAL_ERROR "PIVOT_TSAN and PIVOT_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# libFuzzer build (tests/fuzz, tools/fuzz): clang only; everything gets the
# fuzzer's coverage instrumentation plus ASan + UBSan.
option(PIVOT_FUZZ "Build the libFuzzer binary pivot_fuzz (clang; tools/fuzz)" OFF)
if(PIVOT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PIVOT_FUZZ needs clang++ (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Per-target warnings and the library helper (alias, include dirs, install, export).
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PivotLibrary)

# Where `pivot run` looks for machines named in a program's (MACHINE name) comment.
set(PIVOT_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

# Dependency direction (see README, Architecture):
#   diag <- kinematics <- offsets, params <- machines <- interpreter <- tools
add_subdirectory(diag)
add_subdirectory(kinematics)
add_subdirectory(probing)
add_subdirectory(calibration)
add_subdirectory(offsets)
add_subdirectory(params)
add_subdirectory(machines)
add_subdirectory(interpreter)
add_subdirectory(sim)
add_subdirectory(post)
add_subdirectory(servo)
add_subdirectory(regress)
add_subdirectory(tools)
# Directories whose targets do not use pivot_library yet get the warnings here.
foreach(dir IN ITEMS tools)
  pivot_directory_warnings(${dir})
endforeach()

# find_package(pivot): the exported libraries (pivot_library) as pivot::<name>.
include(CMakePackageConfigHelpers)
set(PIVOT_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pivot)
install(EXPORT pivotTargets NAMESPACE pivot:: DESTINATION ${PIVOT_CMAKE_INSTALL_DIR})
export(EXPORT pivotTargets NAMESPACE pivot:: FILE ${CMAKE_CURRENT_BINARY_DIR}/pivotTargets.cmake)
configure_package_config_file(cmake/pivotConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/pivotConfig.cmake
  INSTALL_DESTINATION ${PIVOT_CMAKE_INSTALL_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pivotConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pivotConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pivotConfigVersion.cmake
  DESTINATION ${PIVOT_CMAKE_INSTALL_DIR})

if(PIVOT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

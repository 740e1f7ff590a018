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

add_compile_options(-Wall -Wextra -Wpedantic)
# GCC 12 at -O2 reports -Wrestrict inside libstdc++'s basic_string::_M_replace
# for `"literal" + std::string` and similar (GCC bug 105329, a false
# positive fixed in GCC 13); it names no line of ours, so it is off for GCC 12.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()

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
add_subdirectory(servo)
add_subdirectory(tools)

if(PIVOT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

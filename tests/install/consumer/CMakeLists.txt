# A project outside pivot that uses the installed libraries (tests/install).
cmake_minimum_required(VERSION 3.25)
project(pivot_consumer LANGUAGES CXX)
find_package(pivot 0.1 REQUIRED)
add_executable(pivot_consumer main.cpp)
target_link_libraries(pivot_consumer PRIVATE pivot::kinematics pivot::calibration pivot::params pivot::interpreter pivot::machines)

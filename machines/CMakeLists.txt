# YAML -> validated MachineConfig.
add_library(pivot_machines STATIC src/config.cpp src/drives.cpp src/robot.cpp src/hybrid.cpp)
target_include_directories(pivot_machines PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_machines PUBLIC pivot_kinematics pivot_diag PRIVATE yaml-cpp fmt::fmt)

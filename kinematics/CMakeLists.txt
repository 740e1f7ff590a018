# Bottom layer: pure math on Eigen. May use nothing else.
add_library(pivot_kinematics STATIC src/kinematics.cpp src/error_motions.cpp src/pivot.cpp src/hybrid.cpp)
target_include_directories(pivot_kinematics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_kinematics PUBLIC Eigen3::Eigen)

# Virtual touch probe and error-map least squares: pure math on kinematics + Eigen.
add_library(pivot_probing STATIC src/probe.cpp src/fit.cpp src/errormap.cpp)
target_include_directories(pivot_probing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_probing PUBLIC pivot_kinematics pivot_diag Eigen3::Eigen)

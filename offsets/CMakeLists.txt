# Work/tool offset tables and macro variables, with atomic persistence.
add_library(pivot_offsets STATIC src/store.cpp)
target_include_directories(pivot_offsets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_offsets PUBLIC Eigen3::Eigen pivot_diag PRIVATE pivot_kinematics)

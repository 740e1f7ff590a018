# The postprocessor: CL parser, machine-layout analysis and the four mode
# writers (DPP, RTDFO, RTCP, TW). No I/O beyond reading a CL file.
add_library(pivot_post STATIC src/post.cpp)
target_include_directories(pivot_post PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_post PUBLIC pivot_machines pivot_kinematics pivot_diag PRIVATE fmt::fmt)

# CLI glue. pivot_app holds the command implementations (testable);
# the pivot executable only wires CLI11 to them.
add_library(pivot_app STATIC src/check.cpp src/output.cpp src/svg_plot.cpp src/errormap.cpp src/params_cli.cpp src/post.cpp src/trace.cpp src/diff.cpp src/run.cpp src/axis_track_cli.cpp src/calibrate.cpp src/aacmm_cli.cpp)
target_include_directories(pivot_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_app PUBLIC pivot_calibration pivot_probing pivot_interpreter pivot_machines pivot_offsets pivot_params pivot_kinematics fmt::fmt CLI11::CLI11)
target_compile_definitions(pivot_app PRIVATE PIVOT_SOURCE_DIR="${PIVOT_SOURCE_DIR}")

add_executable(pivot src/main.cpp)
target_link_libraries(pivot PRIVATE pivot_app CLI11::CLI11)

# Calibration from measured data (axis tracks, sphere centres). Maths on Eigen;
# may use kinematics and diag.
add_library(pivot_calibration STATIC src/axis_track.cpp src/axis_track_io.cpp
  src/probe_csv.cpp src/sphere_model.cpp src/calibrate.cpp src/synth.cpp
  src/distance.cpp src/distance_csv.cpp)
target_include_directories(pivot_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_calibration PUBLIC pivot_kinematics pivot_diag Eigen3::Eigen)

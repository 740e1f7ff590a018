# Calibration from measured data (axis tracks, sphere centres). Maths on Eigen;
# may use kinematics and diag.
pivot_library(calibration SOURCES src/axis_track.cpp src/axis_track_io.cpp
  src/probe_csv.cpp src/sphere_model.cpp src/calibrate.cpp src/synth.cpp
  src/robot_data.cpp src/robot_calibrate.cpp src/robot_model.cpp
  src/distance.cpp src/distance_csv.cpp src/local_structure.cpp
  PUBLIC pivot_kinematics pivot_diag Eigen3::Eigen
  PRIVATE yaml-cpp)  # robot_model.cpp reads saved models (JSON)

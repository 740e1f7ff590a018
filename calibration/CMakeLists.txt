# Calibration from measured data (axis tracks, sphere centres). Maths on Eigen;
# may use kinematics and diag.
pivot_library(calibration SOURCES src/axis_track.cpp src/axis_track_io.cpp
  src/probe_csv.cpp src/sphere_model.cpp src/calibrate.cpp src/synth.cpp
  PUBLIC pivot_kinematics pivot_diag Eigen3::Eigen)

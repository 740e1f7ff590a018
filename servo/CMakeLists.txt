# Servo dynamics and five-axis contour errors (issue 11): drives, controllers,
# the servo reference, contour errors and their estimators.
pivot_library(servo SOURCES src/sencer_ac.cpp src/trajectory.cpp src/drive.cpp src/contour.cpp src/experiment.cpp
  src/reference.cpp src/joint_path.cpp src/stream.cpp
  PUBLIC pivot_machines pivot_kinematics Eigen3::Eigen)
add_subdirectory(nc)

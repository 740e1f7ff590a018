# The Motion -> servo path adapter: NC programs as servo references (issue 11).
# Its own library so that pivot_servo does not depend on the interpreter.
pivot_library(servo_nc SOURCES src/nc_path.cpp PUBLIC pivot_servo pivot_interpreter pivot_kinematics Eigen3::Eigen)

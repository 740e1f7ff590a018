pivot_add_test(servo_test SOURCES sencer_ac_test.cpp trajectory_test.cpp drive_test.cpp contour_test.cpp
  experiment_test.cpp drives_yaml_test.cpp LIBS pivot_servo pivot_machines pivot_kinematics)

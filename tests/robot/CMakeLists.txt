# issue 13: serial robot (ABB IRB 120) + laser tracker calibration.
pivot_add_test(serial_robot_test SOURCES serial_robot_test.cpp LIBS pivot_kinematics pivot_machines)
pivot_add_test(robot_data_test SOURCES robot_data_test.cpp LIBS pivot_calibration)
pivot_add_test(robot_calibrate_test SOURCES robot_calibrate_test.cpp LIBS pivot_calibration pivot_machines)
pivot_add_test(robot_cli_test SOURCES robot_cli_test.cpp LIBS pivot_app pivot_calibration pivot_machines)

pivot_add_test(servo_test SOURCES sencer_ac_test.cpp trajectory_test.cpp drive_test.cpp contour_test.cpp
  experiment_test.cpp drives_yaml_test.cpp LIBS pivot_servo pivot_machines pivot_kinematics)
pivot_add_test(servo_path_test SOURCES joint_path_test.cpp LIBS pivot_servo pivot_machines pivot_kinematics)
# NC programs through the controller (pivot_servo_nc) and `pivot servo --path PROGRAM.nc`
pivot_add_test(servo_nc_test SOURCES nc_path_test.cpp LIBS pivot_servo_nc pivot_servo pivot_interpreter pivot_machines
  pivot_offsets pivot_kinematics)
# pivot run --servo: the trace through the drives (app::run_program, the CLI)
pivot_add_test(servo_run_test SOURCES servo_run_test.cpp LIBS pivot_app)

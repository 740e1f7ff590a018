# tests for calibration: the sphere-centre loop of `pivot calibrate` (issue 5
# §1-3), its CSV reader and the error motions of the kinematics core.
pivot_add_test(calibrate_test SOURCES calibrate_test.cpp LIBS pivot_calibration pivot_machines SLOW)
# issue 5 §4: axis tracks (laser-tracker circle points, one joint at a time)
pivot_add_test(axis_track_test SOURCES axis_track_test.cpp LIBS pivot_calibration pivot_app)
# issue 13 §3: two-axis (elbow) families and the fanuc-lt-cpa J1-J3 finding
pivot_add_test(axis_track_elbow_test SOURCES axis_track_elbow_test.cpp LIBS pivot_calibration)
pivot_add_test(probe_csv_test SOURCES probe_csv_test.cpp LIBS pivot_calibration)
pivot_add_test(error_motions_test SOURCES error_motions_test.cpp LIBS pivot_kinematics pivot_machines)
pivot_add_test(calibrate_cli_test SOURCES calibrate_cli_test.cpp LIBS pivot_params pivot_offsets pivot_machines SLOW)
add_dependencies(calibrate_cli_test pivot)

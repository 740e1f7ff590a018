# issue 12: the Exechon-type hybrid machine (kinematics/hybrid.hpp) and its
# distance-based calibration (calibration/distance.hpp, machines/hybrid.hpp).
pivot_add_test(hybrid_kinematics_test SOURCES hybrid_kinematics_test.cpp LIBS pivot_kinematics)
pivot_add_test(hybrid_distance_test SOURCES distance_test.cpp LIBS pivot_calibration pivot_machines)
pivot_add_test(hybrid_tcp_test SOURCES hybrid_tcp_test.cpp LIBS pivot_interpreter pivot_machines)
pivot_add_test(hybrid_run_test SOURCES hybrid_run_test.cpp LIBS pivot_app SLOW)
add_dependencies(hybrid_run_test pivot)
pivot_add_test(hybrid_design_test SOURCES design_test.cpp LIBS pivot_calibration pivot_machines SLOW)

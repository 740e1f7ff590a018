# issue 12: the Exechon-type hybrid machine (kinematics/hybrid.hpp) and its
# distance-based calibration (calibration/distance.hpp, machines/hybrid.hpp).
pivot_add_test(hybrid_kinematics_test SOURCES hybrid_kinematics_test.cpp LIBS pivot_kinematics)
pivot_add_test(hybrid_distance_test SOURCES distance_test.cpp LIBS pivot_calibration pivot_machines)

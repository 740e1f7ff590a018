# tests for kinematics
pivot_add_test(kinematics_test SOURCES kinematics_test.cpp model_test.cpp LIBS pivot_kinematics)

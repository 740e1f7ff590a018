# tests for kinematics
pivot_add_test(kinematics_test SOURCES kinematics_test.cpp model_test.cpp LIBS pivot_kinematics)
pivot_add_test(kinematics_mixed_selection_test SOURCES mixed_selection_test.cpp LIBS pivot_kinematics)

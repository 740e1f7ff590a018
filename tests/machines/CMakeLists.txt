# tests for machines
pivot_add_test(machines_test SOURCES config_test.cpp LIBS pivot_machines)
pivot_add_test(machines_setup_test SOURCES setup_test.cpp LIBS pivot_machines)

# tests for machines
pivot_add_test(machines_test SOURCES config_test.cpp LIBS pivot_machines)

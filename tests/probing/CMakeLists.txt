# tests for probing
pivot_add_test(probing_test SOURCES probing_test.cpp LIBS pivot_probing)
pivot_add_test(probing_errormap_test SOURCES errormap_test.cpp LIBS pivot_probing)

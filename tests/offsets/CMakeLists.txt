# tests for offsets
pivot_add_test(offsets_test SOURCES store_test.cpp LIBS pivot_offsets)

# tests for offsets
pivot_add_test(offsets_test SOURCES store_test.cpp LIBS pivot_offsets)
# durability runs the pivot binary (concurrent runs, lock time-out)
pivot_add_test(offsets_durability_test SOURCES durability_test.cpp LIBS pivot_offsets)
add_dependencies(offsets_durability_test pivot)

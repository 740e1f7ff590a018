# tests for params: the store (definitions, PWE, mapping, file, log, crash safety)
pivot_add_test(params_test SOURCES store_test.cpp LIBS pivot_params)

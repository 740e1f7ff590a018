# tests for params: the store (definitions, PWE, mapping, file, log, crash
# safety), and `pivot params ...` through its CLI11 wiring (needs pivot_app
# with tools/src/params_cli.cpp).
pivot_add_test(params_test SOURCES store_test.cpp LIBS pivot_params)
pivot_add_test(params_cli_test SOURCES params_cli_test.cpp LIBS pivot_app CLI11::CLI11)
pivot_add_test(params_lock_test SOURCES lock_test.cpp LIBS pivot_app)

pivot_add_test(app_trace_test SOURCES trace_test.cpp LIBS pivot_app)
pivot_add_test(app_modes_test SOURCES modes_test.cpp LIBS pivot_app)
pivot_add_test(app_params_run_test SOURCES params_run_test.cpp LIBS pivot_app)
pivot_add_test(app_errormap_test SOURCES errormap_test.cpp LIBS pivot_app)

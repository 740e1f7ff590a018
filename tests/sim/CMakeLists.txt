# sim/: trace reader and trace comparison (closed-form and brute-force oracles).
pivot_add_test(sim_diff_test SOURCES diff_test.cpp LIBS pivot_sim)
pivot_add_test(sim_fixed_decimal_test SOURCES fixed_decimal_test.cpp LIBS pivot_sim)

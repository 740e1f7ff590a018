# tests for tools
# Bad-input corpus (tests/golden/bad), the pivot executable end to end, and
# mutation fuzzing. Test suite names are bad_programs / cli / fuzz so that
# `ctest -R 'bad_programs|cli|fuzz'` selects them.
pivot_add_test(bad_programs_test SOURCES bad_programs_test.cpp LIBS pivot_app)

pivot_add_test(cli_test SOURCES cli_test.cpp LIBS pivot_app)
add_dependencies(cli_test pivot)

pivot_add_test(fuzz_test SLOW SOURCES fuzz_test.cpp LIBS pivot_app)

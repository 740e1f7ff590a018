# The postprocessor (post/, pivot_post) and `pivot post` (tools/src/post.cpp, cli/post.cpp).
pivot_add_test(post_test SOURCES post_test.cpp LIBS pivot_app)
add_dependencies(post_test pivot)

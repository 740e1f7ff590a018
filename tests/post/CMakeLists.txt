# The postprocessor (`pivot post`, tools/src/post.cpp, in pivot_app).
pivot_add_test(post_test SOURCES post_test.cpp LIBS pivot_app)

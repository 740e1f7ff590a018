# The postprocessor (`pivot post`, tools/src/post.cpp). Until
# tools/CMakeLists.txt lists src/post.cpp in pivot_app, the test compiles it
# itself; once pivot_app has it, this falls back to linking pivot_app only.
# (Paths use CMAKE_CURRENT_LIST_DIR so that standalone.cmake can include
# this file from the top-level directory.)
get_target_property(_pivot_app_sources pivot_app SOURCES)
set(_post_test_sources ${CMAKE_CURRENT_LIST_DIR}/post_test.cpp)
if(NOT "${_pivot_app_sources}" MATCHES "post\\.cpp")
  list(APPEND _post_test_sources ${CMAKE_CURRENT_LIST_DIR}/../../tools/src/post.cpp)
endif()
pivot_add_test(post_test SOURCES ${_post_test_sources} LIBS pivot_app CLI11::CLI11)

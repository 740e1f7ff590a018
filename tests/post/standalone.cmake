# Builds tests/post while tests/CMakeLists.txt does not add it yet:
#   cmake -S . -B build-post -DCMAKE_PROJECT_pivot_INCLUDE=$PWD/tests/post/standalone.cmake
# The add_subdirectory is deferred to the end of the top-level CMakeLists.txt
# (after tests/ has defined pivot_add_test) and skipped once tests/ adds
# post itself.
function(_pivot_post_standalone)
  if(PIVOT_BUILD_TESTS AND NOT TARGET post_test)
    add_subdirectory(${CMAKE_SOURCE_DIR}/tests/post ${CMAKE_BINARY_DIR}/tests/post)
  endif()
endfunction()
cmake_language(DEFER CALL _pivot_post_standalone)

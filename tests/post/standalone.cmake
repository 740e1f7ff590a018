# Builds tests/post while tests/CMakeLists.txt does not add it yet:
#   cmake -S . -B build-post -DCMAKE_PROJECT_pivot_INCLUDE=$PWD/tests/post/standalone.cmake
# Deferred to the end of the top-level CMakeLists.txt (after tests/ has
# defined pivot_add_test); CMake allows no add_subdirectory there, so the
# list file is included into the top-level directory instead. Does nothing
# once tests/CMakeLists.txt adds post itself.
function(_pivot_post_standalone)
  if(PIVOT_BUILD_TESTS AND NOT TARGET post_test)
    include(${CMAKE_CURRENT_FUNCTION_LIST_DIR}/CMakeLists.txt)
  endif()
endfunction()
cmake_language(DEFER CALL _pivot_post_standalone)

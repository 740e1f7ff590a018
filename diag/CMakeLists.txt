# Header-only: SourceLocation and Diagnostic, usable by every module.
add_library(pivot_diag INTERFACE)
target_include_directories(pivot_diag INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# lex -> parse -> Block (spans) -> modal state -> Motion. Uses offsets, kinematics, diag.
add_library(pivot_interpreter STATIC
  src/parser.cpp src/source.cpp src/motion.cpp src/controller.cpp src/twp.cpp src/parameters.cpp
  src/program_library.cpp)
target_include_directories(pivot_interpreter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pivot_interpreter PUBLIC pivot_kinematics pivot_offsets pivot_diag)

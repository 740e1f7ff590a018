# lex -> parse -> Block (spans) -> modal state -> Motion. Uses offsets, kinematics, diag.
pivot_library(interpreter SOURCES
  src/parser.cpp src/source.cpp src/motion.cpp src/twp.cpp src/parameters.cpp
  src/words.cpp src/macro.cpp src/decode.cpp src/plain.cpp src/transforms.cpp src/mirror.cpp src/scaling.cpp src/polar.cpp src/reference.cpp src/plan.cpp src/flow.cpp src/program_library.cpp
  src/devices.cpp src/controller.cpp src/comp_frame.cpp src/cutter_comp.cpp src/comp_suspend.cpp src/corner_arc.cpp src/dialect.cpp
  src/cycles.cpp src/m_code_calls.cpp src/work_sets.cpp
  src/modes/five_axis.cpp src/modes/dpp.cpp src/modes/fixture_offset.cpp src/modes/tcp.cpp
  src/modes/tilted_plane.cpp src/modes/hybrid.cpp
  PUBLIC pivot_kinematics pivot_offsets pivot_diag)

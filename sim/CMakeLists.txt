# The virtual machine around the controller: true-geometry evaluation of the
# commanded joints (trace writer, summary), the virtual touch probe, and the
# one trace reader and trace comparison (`pivot diff`). No printing, no clock.
pivot_library(sim SOURCES src/trace.cpp src/trace_reader.cpp src/diff.cpp src/virtual_probe.cpp
  src/programmed_path.cpp src/hybrid_check.cpp src/servo_trace.cpp src/summary_thread.cpp
  PUBLIC pivot_servo_nc pivot_servo pivot_interpreter pivot_probing pivot_machines pivot_kinematics pivot_diag fmt::fmt)

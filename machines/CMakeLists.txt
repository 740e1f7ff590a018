# YAML -> validated MachineConfig (with drives:), setup files, the hybrid and
# serial-robot machine files.
pivot_library(machines SOURCES src/config.cpp src/drives.cpp src/robot.cpp src/hybrid.cpp
  PUBLIC pivot_kinematics pivot_diag
  PRIVATE yaml-cpp fmt::fmt)

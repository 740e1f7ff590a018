# Work/tool offset tables and macro variables, with atomic persistence.
# May use diag and kinematics (units).
pivot_library(offsets SOURCES src/store.cpp src/text_file.cpp src/file_lock.cpp
  PUBLIC Eigen3::Eigen pivot_diag PRIVATE pivot_kinematics)

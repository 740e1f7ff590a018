# Virtual touch probe and error-map least squares: pure math on kinematics + Eigen.
pivot_library(probing SOURCES src/probe.cpp src/fit.cpp src/errormap.cpp
  PUBLIC pivot_kinematics pivot_diag Eigen3::Eigen)

// Tests of pivot/kinematics/model.hpp.

#include "pivot/kinematics/model.hpp"

#include <gtest/gtest.h>

namespace pivot::kin {
namespace {

MachineModel two_axis_model() {
  MachineModel m;
  Axis x;
  x.name = "X";
  Axis b;
  b.name = "B";
  b.type = AxisType::Rotary;
  b.errors.delta_mm = Eigen::Vector3d(0.004, 0.0, -0.006);
  b.errors.epsilon_rad = Eigen::Vector3d(0.0, 1e-5, 0.0);
  m.axes = {x, b};
  m.tool_chain = {0};
  m.table_chain = {1};
  return m;
}

TEST(KinematicsModel, FindAxisByName) {
  const MachineModel m = two_axis_model();
  EXPECT_EQ(m.axis_count(), 2);
  EXPECT_EQ(m.find_axis("X"), 0);
  EXPECT_EQ(m.find_axis("B"), 1);
  EXPECT_EQ(m.find_axis("C"), -1);
  EXPECT_EQ(m.find_axis("x"), -1);  // names are case-sensitive
}

TEST(KinematicsModel, WithoutErrorsClearsOnlyTheErrors) {
  const MachineModel m = two_axis_model();
  EXPECT_FALSE(m.axes[1].errors.is_zero());
  const MachineModel nominal = m.without_errors();
  for (const Axis& a : nominal.axes) EXPECT_TRUE(a.errors.is_zero());
  EXPECT_EQ(nominal.axes[1].type, AxisType::Rotary);
  EXPECT_EQ(nominal.table_chain, m.table_chain);
  EXPECT_FALSE(m.axes[1].errors.is_zero());  // the original is unchanged
}

}  // namespace
}  // namespace pivot::kin

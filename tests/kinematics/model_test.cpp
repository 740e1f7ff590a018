// Tests of pivot/kinematics/model.hpp.

#include "pivot/kinematics/model.hpp"
#include "pivot/kinematics/pivot.hpp"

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

// eq. 10 on a BC table whose nominal lines do not meet: the pivot is the C
// line's x and y at the B line's height, whatever the offsets.
TEST(SinglePointPivot, NonIntersectingLinesGiveCLineXYAndBLineZ) {
  pivot::kin::MachineModel m;
  m.name = "bc-skew";
  pivot::kin::Axis b;
  b.name = "B";
  b.type = pivot::kin::AxisType::Rotary;
  b.direction = Eigen::Vector3d::UnitY();
  b.point = Eigen::Vector3d(10.0, 3.0, -200.0);
  pivot::kin::Axis c = b;
  c.name = "C";
  c.direction = Eigen::Vector3d::UnitZ();
  c.point = Eigen::Vector3d(10.25, 0.057, -150.0);
  m.axes = {b, c};
  m.table_chain = {0, 1};
  const auto p = pivot::kin::single_point_pivot(m);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->point.x(), 10.25, 1e-12);
  EXPECT_NEAR(p->point.y(), 0.057, 1e-12);
  EXPECT_NEAR(p->point.z(), -200.0, 1e-12);
  EXPECT_NEAR(p->gap_mm, 0.25, 1e-12);
  const pivot::kin::MachineModel pm = pivot::kin::pivot_model(m, p->point);
  EXPECT_EQ(pm.axes[0].point, p->point);
  EXPECT_EQ(pm.axes[1].point, p->point);
}

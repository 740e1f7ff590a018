// G53.1 selection on a mixed (head-table) machine, FANUC.md section 3: the
// table rotary moves least first, then the head rotary. The two solutions
// for a tool axis tilted towards -Y are (B 25, C 90) and (B -25, C -90).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pivot/kinematics/kinematics.hpp"

using namespace pivot::kin;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

MachineModel head_table() {
  MachineModel m;
  m.name = "head-table-test";
  m.kind = MachineKind::HeadTable;
  const char* names[] = {"X", "Y", "Z"};
  for (int k = 0; k < 3; ++k) {
    Axis a;
    a.name = names[k];
    a.type = AxisType::Linear;
    a.direction = Eigen::Vector3d::Unit(k);
    m.axes.push_back(a);
  }
  Axis b;
  b.name = "B";
  b.type = AxisType::Rotary;
  b.direction = Eigen::Vector3d::UnitY();
  b.point = Eigen::Vector3d(0, 0, 200);
  b.min = -100 * kDeg;
  b.max = 100 * kDeg;
  m.axes.push_back(b);
  Axis c;
  c.name = "C";
  c.type = AxisType::Rotary;
  c.direction = Eigen::Vector3d::UnitZ();
  c.continuous = true;
  m.axes.push_back(c);
  m.tool_chain = {0, 1, 2, 3};
  m.table_chain = {4};
  return m;
}

}  // namespace

TEST(MixedSelection, TableRotaryMovesLeastFirst) {
  const MachineModel m = head_table();
  const Eigen::Vector3d axis(0.0, -std::sin(25 * kDeg), std::cos(25 * kDeg));
  const Eigen::Vector3d tip(10.0, 5.0, 0.0);
  for (double c_seed : {80.0, -80.0}) {
    Joints seed = Joints::Zero(5);
    seed(4) = c_seed * kDeg;
    IkResult r = inverse(m, tip, axis, 100.0, seed);
    ASSERT_TRUE(r.status == IkStatus::Ok || r.status == IkStatus::NearSingular);
    const double c = r.q(4) / kDeg, b = r.q(3) / kDeg;
    EXPECT_NEAR(c, c_seed > 0 ? 90.0 : -90.0, 1e-6) << "seed C " << c_seed;
    EXPECT_NEAR(std::abs(b), 25.0, 1e-6);
    const ToolPose p = tool_pose(m, r.q, 100.0);
    EXPECT_LT((p.tip - tip).norm(), 1e-9);
    EXPECT_LT((p.axis - axis).norm(), 1e-9);
  }
}

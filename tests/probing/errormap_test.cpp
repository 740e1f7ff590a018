// The probe-log form and the map reduction's refusals (the reduction itself
// is checked end to end against SCIENCE.md in tests/app/errormap_test.cpp).

#include <gtest/gtest.h>

#include "pivot/kinematics/kinematics.hpp"
#include "pivot/probing/errormap.hpp"

using namespace pivot;

namespace {

kin::MachineModel bc() {
  kin::MachineModel m;
  m.kind = kin::MachineKind::TableTable;
  for (const char* n : {"X", "Y", "Z"}) {
    kin::Axis a;
    a.name = n;
    a.direction = n[0] == 'X'   ? Eigen::Vector3d::UnitX()
                  : n[0] == 'Y' ? Eigen::Vector3d::UnitY()
                                : Eigen::Vector3d::UnitZ();
    m.axes.push_back(a);
    m.tool_chain.push_back(static_cast<int>(m.axes.size()) - 1);
  }
  kin::Axis b;
  b.name = "B";
  b.type = kin::AxisType::Rotary;
  b.direction = Eigen::Vector3d::UnitY();
  kin::Axis c = b;
  c.name = "C";
  c.direction = Eigen::Vector3d::UnitZ();
  m.axes.push_back(b);
  m.axes.push_back(c);
  m.table_chain = {3, 4};
  return m;
}

probe::ProbeCycle cyc(double b, double c) { return {b, c, Eigen::Vector3d::Zero(), 0, 0, 0}; }

}  // namespace

TEST(ProbeLog, ParsesSixOrSevenFieldsAndSkipsComments) {
  std::vector<probe::ProbeCycle> c;
  std::vector<Diagnostic> d;
  ASSERT_TRUE(probe::parse_probe_log(
      {"# reference", "0,0,1,2,3,15.69", "", "0,15, 1.5 ,2,3,15.69,12.5", "0,30,1,2,3,15.69", "0,45,1,2,3,15.69"},
      "l.log", c, d));
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[1].line, 4);
  EXPECT_DOUBLE_EQ(c[1].centre_mm.x(), 1.5);
  EXPECT_DOUBLE_EQ(c[1].t_s, 12.5);
}

TEST(ProbeLog, BadLinesAreReportedAtFileLineColumn) {
  std::vector<probe::ProbeCycle> c;
  std::vector<Diagnostic> d;
  EXPECT_FALSE(probe::parse_probe_log({"0,0,1,2,3"}, "l.log", c, d));
  EXPECT_EQ(format(d.at(0)),
            "l.log:1:1: error: 5 fields, expected 6 or 7 (b_deg,c_deg,x_mm,y_mm,z_mm,radius_mm[,t_s])");
  d.clear();
  EXPECT_FALSE(probe::parse_probe_log({"0,0,1,2,3,4", "0,15,1,nan,3,4"}, "l.log", c, d));
  EXPECT_EQ(format(d.at(0)),
            "l.log:2:8: error: field 4 'nan' is not a number (probe log: b_deg,c_deg,x_mm,y_mm,z_mm,radius_mm[,t_s])");
  d.clear();
  EXPECT_FALSE(probe::parse_probe_log({"0,0,1,2,3,4", "0,15,1,2,3,4"}, "l.log", c, d));
  EXPECT_NE(format(d.at(0)).find("2 probing cycles"), std::string::npos);
}

TEST(ReduceMap, RefusesAMapThatMovesBothOrNeitherAxis) {
  const kin::MachineModel m = bc();
  std::vector<probe::ProbeCycle> both = {cyc(0, 0), cyc(0, 0), cyc(15, 15), cyc(30, 30)};
  probe::MapReduction r;
  std::string error;
  EXPECT_FALSE(probe::reduce_map(both, probe::ReportFrame::MachineParallel, m, m, Eigen::Vector3d::Zero(),
                                 Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), r, error));
  EXPECT_EQ(error, "a map moves exactly one rotary axis (here both B and C)");
  std::vector<probe::ProbeCycle> neither = {cyc(0, 0), cyc(0, 0), cyc(0, 0), cyc(0, 0)};
  EXPECT_FALSE(probe::reduce_map(neither, probe::ReportFrame::Table, m, m, Eigen::Vector3d::Zero(),
                                 Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), r, error));
  EXPECT_EQ(error, "a map moves exactly one rotary axis (here neither)");
}

// A perfect machine and belief: every measured centre is where the mode
// expects the reference, in its own frame; the error vectors vanish in all
// three report frames.
TEST(ReduceMap, NoMismatchGivesZeroErrorsInEveryFrame) {
  const kin::MachineModel m = bc();
  const Eigen::Vector3d S0(0.5, -0.3, 100.0);
  for (const probe::ReportFrame f :
       {probe::ReportFrame::MachineParallel, probe::ReportFrame::Table, probe::ReportFrame::Feature}) {
    std::vector<probe::ProbeCycle> cycles = {{0, 0, S0, 0, 0, 1}};
    for (int c = 0; c < 360; c += 30) {
      kin::Joints q = kin::Joints::Zero(5);
      q(3) = 90 * std::acos(-1.0) / 180;
      q(4) = c * std::acos(-1.0) / 180;
      const Eigen::Matrix3d R = kin::machine_table<double>(m, q).linear();
      const Eigen::Matrix3d F = kin::tool_axis_frame(R.transpose() * Eigen::Vector3d::UnitZ());
      const Eigen::Vector3d prog = f == probe::ReportFrame::Table     ? S0
                                   : f == probe::ReportFrame::Feature ? Eigen::Vector3d(F.transpose() * S0)
                                                                      : Eigen::Vector3d(R * S0);
      cycles.push_back({90, static_cast<double>(c), prog, 0, 0, 0});
    }
    probe::MapReduction r;
    std::string error;
    ASSERT_TRUE(probe::reduce_map(cycles, f, m, m, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d::Zero(), r, error))
        << error;
    EXPECT_EQ(r.moving_axis, 'C');
    for (const Eigen::Vector3d& e : r.error_mm) EXPECT_LT(e.norm(), 1e-12);
  }
}

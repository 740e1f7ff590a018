// robot-lt v1 CSV and the abb-irb120-lt importer: round trip, bad input ->
// file:line:col errors or counted skips, the real folder's figures.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pivot/calibration/robot_data.hpp"

using namespace pivot;
namespace fs = std::filesystem;

namespace {

std::string header() {
  return "# format: robot-lt v1\n# machine: abb-irb120\n"
         "seq,q1_cmd_deg,q2_cmd_deg,q3_cmd_deg,q4_cmd_deg,q5_cmd_deg,q6_cmd_deg,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,"
         "q6_deg,r1_x_mm,r1_y_mm,r1_z_mm,r2_x_mm,r2_y_mm,r2_z_mm,r3_x_mm,r3_y_mm,r3_z_mm,f1_x_mm,f1_y_mm,f1_z_mm,"
         "f2_x_mm,f2_y_mm,f2_z_mm,f3_x_mm,f3_y_mm,f3_z_mm\n";
}
const std::string kJoints = "1,2,3,4,5,6,1.01,2,3,4,5,6";
const std::string kTools = "2600,160,-8,2600,130,-150,2630,270,-100";
const std::string kFixed = "2478,547,-561,2910,825,-557,2778,-5,-562";

std::string all(const std::vector<Diagnostic>& ds) {
  std::string s;
  for (const auto& d : ds) s += format(d) + "\n";
  return s;
}

fs::path tmpdir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("pivot_robot_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(RobotCsv, RoundTrip) {
  const std::string text = header() + "1," + kJoints + "," + kTools + "," + kFixed + "\n" + "2," + kJoints + "," +
                           kTools + ",,,," + "2910,825,-557,2778,-5,-562\n";
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(calib::read_robot_csv_text(text, "a.csv", d, diags)) << all(diags);
  ASSERT_EQ(d.poses.size(), 2u);
  EXPECT_EQ(d.machine, "abb-irb120");
  EXPECT_DOUBLE_EQ(d.poses[0].q_deg[0], 1.01);
  EXPECT_DOUBLE_EQ(d.poses[0].q_cmd_deg[0], 1.0);
  EXPECT_DOUBLE_EQ(d.poses[0].tool_mm[2].y(), 270.0);
  EXPECT_FALSE(d.poses[1].fixed_ok[0]);
  EXPECT_TRUE(d.poses[1].fixed_ok[1]);
  calib::RobotData back;
  ASSERT_TRUE(calib::read_robot_csv_text(calib::robot_csv_text(d), "b.csv", back, diags)) << all(diags);
  ASSERT_EQ(back.poses.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.poses[i].seq, d.poses[i].seq);
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(back.poses[i].fixed_ok[k], d.poses[i].fixed_ok[k]);
      EXPECT_NEAR((back.poses[i].tool_mm[k] - d.poses[i].tool_mm[k]).norm(), 0, 1e-6);
    }
  }
}

TEST(RobotCsv, NanIsAnErrorAtLineAndColumn) {
  const std::string text = header() + "1," + kJoints + ",2600,nan,-8,2600,130,-150,2630,270,-100," + kFixed + "\n";
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(calib::read_robot_csv_text(text, "n.csv", d, diags));
  const std::string s = all(diags);
  // line 4; field 15 ("nan") starts after "1," + joints + ",2600,".
  const int col = static_cast<int>(std::string("1," + kJoints + ",2600,").size()) + 1;
  EXPECT_NE(s.find("n.csv:4:" + std::to_string(col) + ": error: field 15: 'nan' is not a finite number"),
            std::string::npos)
      << s;
}

TEST(RobotCsv, ZeroReadingsAreMissingAndCounted) {
  const std::string text = header() + "1," + kJoints + ",0,0,0,2600,130,-150,2630,270,-100," + kFixed + "\n" + "2," +
                           kJoints + ",0,0,0,0,0,0,0,0,0," + kFixed + "\n" + "3," + kJoints + "," + kTools +
                           ",0,0,0,2910,825,-557,2778,-5,-562\n";
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(calib::read_robot_csv_text(text, "z.csv", d, diags)) << all(diags);
  EXPECT_EQ(d.poses.size(), 2u);  // pose 2 has no tool reflector: skipped
  EXPECT_EQ(d.skipped_poses, 1);
  EXPECT_EQ(d.zero_readings, 5);
  EXPECT_FALSE(d.poses[0].tool_ok[0]);
  EXPECT_FALSE(d.poses[1].fixed_ok[0]);
  const std::string s = all(diags);
  EXPECT_NE(s.find("5 reflector reading(s) of (0, 0, 0) read as missing"), std::string::npos) << s;
  EXPECT_NE(s.find("1 pose(s) without a tool reflector skipped"), std::string::npos) << s;
}

TEST(RobotCsv, MalformedLines) {
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  // too few fields, a half-given triple, a seq that goes back, no format line
  const std::string text = header() + "1," + kJoints + "\n" + "2," + kJoints +
                           ",2600,,-8,2600,130,-150,2630,270,-100," + kFixed + "\n" + "5," + kJoints + "," + kTools +
                           "," + kFixed + "\n" + "4," + kJoints + "," + kTools + "," + kFixed + "\n";
  EXPECT_FALSE(calib::read_robot_csv_text(text, "m.csv", d, diags));
  const std::string s = all(diags);
  EXPECT_NE(s.find("m.csv:4:1: error: expected 31 comma-separated fields, got 13"), std::string::npos) << s;
  EXPECT_NE(s.find("m.csv:5:"), std::string::npos) << s;
  EXPECT_NE(s.find("m.csv:7:1: error: seq 4 does not increase (previous 5)"), std::string::npos) << s;
  diags.clear();
  EXPECT_FALSE(calib::read_robot_csv_text("1," + kJoints + "," + kTools + "," + kFixed + "\n", "h.csv", d, diags));
  EXPECT_NE(all(diags).find("missing '# format: robot-lt v1'"), std::string::npos);
}

TEST(AbbLtImport, MismatchedRowCountsNameTheFile) {
  const fs::path dir = tmpdir("mismatch");
  auto write = [&](const std::string& name, int rows, int cols) {
    std::ofstream o(dir / name);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) o << (c ? " " : "") << (r + 1) * 10 + c;
      o << "\n";
    }
  };
  write("measured_joints.txt", 4, 6);
  write("commanded_joints.txt", 4, 6);
  write("measured_SMR_1.txt", 4, 3);
  write("measured_SMR_2.txt", 3, 3);
  write("measured_SMR_3.txt", 4, 3);
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(calib::import_abb_lt(dir, 1, d, diags));
  const std::string s = all(diags);
  EXPECT_NE(s.find("measured_SMR_2.txt:3: error: 3 rows, but measured_joints.txt has 4"), std::string::npos) << s;
  // NaN in a table: file:line:col
  write("measured_SMR_2.txt", 4, 3);
  {
    std::ofstream o(dir / "measured_SMR_3.txt");
    o << "1 2 3\n4 nan 6\n7 8 9\n1 1 1\n";
  }
  diags.clear();
  EXPECT_FALSE(calib::import_abb_lt(dir, 1, d, diags));
  EXPECT_NE(all(diags).find("measured_SMR_3.txt:2:3: error: 'nan' is not a finite number"), std::string::npos)
      << all(diags);
  {
    std::ofstream o(dir / "measured_SMR_3.txt");
    o << "1 2 3\n0 0 0\n7 8 9\n1 1 1\n";
  }
  diags.clear();
  ASSERT_TRUE(calib::import_abb_lt(dir, 701, d, diags)) << all(diags);
  EXPECT_EQ(d.poses.size(), 4u);
  EXPECT_EQ(d.poses[0].seq, 701);
  EXPECT_EQ(d.zero_readings, 1);
  EXPECT_FALSE(d.poses[1].tool_ok[2]);
  fs::remove_all(dir);
}

TEST(AbbLtImport, TheSharedFolder) {
  const fs::path dir = fs::path(PIVOT_SHARED_DIR) / "data/abb-irb120-lt/full_run";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " absent";
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(calib::import_abb_lt(dir, 1, d, diags)) << all(diags);
  ASSERT_EQ(d.poses.size(), 700u);
  EXPECT_EQ(d.poses.back().seq, 700);
  EXPECT_EQ(d.skipped_poses, 0);
  // The first row, as printed in the files (PROVENANCE: mm, deg).
  EXPECT_NEAR(d.poses[0].q_deg[0], -10.04397201538085938, 1e-12);
  EXPECT_NEAR(d.poses[0].q_cmd_deg[0], -10.04240807592361229, 1e-12);
  EXPECT_NEAR(d.poses[0].tool_mm[0].x(), 2641.549557, 1e-9);
  EXPECT_NEAR(d.poses[0].fixed_mm[2].z(), -562.9091971, 1e-9);
  int fixed_missing[3] = {0, 0, 0};
  for (const auto& p : d.poses)
    for (int j = 0; j < 3; ++j) fixed_missing[j] += p.fixed_ok[static_cast<size_t>(j)] ? 0 : 1;
  EXPECT_EQ(fixed_missing[0], 0);
  EXPECT_EQ(fixed_missing[0] + fixed_missing[1] + fixed_missing[2], d.zero_readings);
}

// probe-sphere v1 reader/writer (calibration/probe_csv.hpp): round trip,
// header keys, ignored columns with a note, and bad input with exact
// file:line:column messages.

#include "pivot/calibration/probe_csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace pivot::calib {
namespace {

const std::string kGood =
    "# format: probe-sphere v1\n"
    "# machine: bc-trunnion\n"
    "# nominal_b_pivot_mm: -300, -200, -450\n"
    "# nominal_c_pivot_mm: [-300, -200, 0]\n"
    "# sphere_nominal_mm: -180 -200 -350\n"
    "# probe_sigma_um: 0.5\n"
    "seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm\n"
    "1,0,0,0,-180.001,-200.002,-350.003\n"
    "2,20,0,90,-300.004,-80.005,-350.006\n";

std::vector<std::string> errors_of(const std::string& text) {
  ProbeData d;
  std::vector<Diagnostic> diags;
  parse_probe_csv(text, "d.csv", d, diags);
  std::vector<std::string> out;
  for (const Diagnostic& x : diags)
    if (x.severity == Severity::Error) out.push_back(format(x));
  return out;
}

TEST(ProbeCsv, ReadsHeaderAndRows) {
  ProbeData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(parse_probe_csv(kGood, "d.csv", d, diags));
  EXPECT_TRUE(diags.empty());
  EXPECT_EQ(d.header.machine, "bc-trunnion");
  ASSERT_TRUE(d.header.nominal_b_pivot_mm && d.header.nominal_c_pivot_mm && d.header.sphere_nominal_mm);
  EXPECT_EQ(*d.header.nominal_b_pivot_mm, Eigen::Vector3d(-300, -200, -450));
  EXPECT_EQ(*d.header.nominal_c_pivot_mm, Eigen::Vector3d(-300, -200, 0));
  EXPECT_EQ(*d.header.sphere_nominal_mm, Eigen::Vector3d(-180, -200, -350));
  EXPECT_EQ(*d.header.probe_sigma_um, 0.5);
  ASSERT_EQ(d.points.size(), 2u);
  EXPECT_EQ(d.points[1].seq, 2);
  EXPECT_EQ(d.points[1].t_s, 20.0);
  EXPECT_DOUBLE_EQ(d.points[1].c_rad, std::numbers::pi / 2);
  EXPECT_EQ(d.points[1].measured_mm, Eigen::Vector3d(-300.004, -80.005, -350.006));
  EXPECT_EQ(d.points[1].line, 9);
}

TEST(ProbeCsv, WriteReadRoundTrip) {
  ProbeData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(parse_probe_csv(kGood, "d.csv", d, diags));
  ProbeData e;
  ASSERT_TRUE(parse_probe_csv(write_probe_csv(d), "e.csv", e, diags));
  ASSERT_EQ(e.points.size(), d.points.size());
  for (size_t i = 0; i < d.points.size(); ++i) {
    EXPECT_EQ(e.points[i].seq, d.points[i].seq);
    EXPECT_NEAR((e.points[i].measured_mm - d.points[i].measured_mm).norm(), 0.0, 1e-9);
    EXPECT_NEAR(e.points[i].c_rad, d.points[i].c_rad, 1e-12);
  }
  EXPECT_EQ(*e.header.sphere_nominal_mm, *d.header.sphere_nominal_mm);
}

TEST(ProbeCsv, ExtraColumnsAndKeysAreNotes) {
  ProbeData d;
  std::vector<Diagnostic> diags;
  const std::string text =
      "# operator: A. N. Other\n"
      "seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm,temp_c\n"
      "1,0,0,0,1,2,3,20.5\n";
  ASSERT_TRUE(parse_probe_csv(text, "d.csv", d, diags));
  ASSERT_EQ(diags.size(), 2u);
  EXPECT_EQ(format(diags[0]), "d.csv:1:3: note: header key 'operator' is not used by probe-sphere v1; ignored");
  EXPECT_EQ(format(diags[1]), "d.csv:2:36: note: column 'temp_c' is not used; ignored");
  EXPECT_EQ(d.points.size(), 1u);
}

TEST(ProbeCsv, ColumnsInAnyOrder) {
  ProbeData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(parse_probe_csv("z_mm,y_mm,x_mm,c_deg,b_deg,t_s,seq\n3,2,1,0,0,0,7\n", "d.csv", d, diags));
  EXPECT_EQ(d.points[0].measured_mm, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(d.points[0].seq, 7);
}

TEST(ProbeCsv, BadInputIsReportedAtFileLineColumn) {
  const std::string cols = "seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm\n";
  EXPECT_EQ(errors_of(cols + "1,0,0,0,1,nan,3\n"),
            std::vector<std::string>{"d.csv:2:11: error: y_mm: 'nan' is not a finite number"});
  EXPECT_EQ(errors_of(cols + "1,0,0,0,1,abc,3\n"),
            std::vector<std::string>{"d.csv:2:11: error: y_mm: 'abc' is not a number"});
  EXPECT_EQ(errors_of(cols + "1,0,0,0,1,2\n"), std::vector<std::string>{"d.csv:2:1: error: expected 7 fields, got 6"});
  EXPECT_EQ(errors_of(cols + "1,0,0,0,1,2,\n"),
            std::vector<std::string>{"d.csv:2:13: error: z_mm: empty is not a number"});
  EXPECT_EQ(errors_of(cols + "2,0,0,0,1,2,3\n1,5,0,0,1,2,3\n"),
            std::vector<std::string>{
                "d.csv:3:1: error: seq 1 does not follow seq 2 (line 2): rows must be in measurement order"});
  EXPECT_EQ(errors_of(cols + "1,9,0,0,1,2,3\n2,5,0,0,1,2,3\n"),
            std::vector<std::string>{"d.csv:3:3: error: t_s decreases (line 2 has a later time)"});
  EXPECT_EQ(errors_of(cols + "1.5,0,0,0,1,2,3\n"),
            std::vector<std::string>{"d.csv:2:1: error: seq: '1.5' is not an integer"});
  EXPECT_EQ(errors_of("seq,t_s,b_rad,c_deg,x_mm,y_mm,z_mm\n1,0,0,0,1,2,3\n"),
            std::vector<std::string>{"d.csv:1:9: error: column 'b_rad': unit 'rad' not supported; expected b_deg"});
  EXPECT_EQ(errors_of("seq,t_s,b_deg,c_deg,x_in,y_mm,z_mm\n"),
            std::vector<std::string>{"d.csv:1:21: error: column 'x_in': unit 'in' not supported; expected x_mm"});
  EXPECT_EQ(
      errors_of("seq,t_s,b_deg,x_mm,y_mm,z_mm\n"),
      std::vector<std::string>{"d.csv:1:1: error: missing column 'c_deg' (need seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm)"});
  EXPECT_EQ(errors_of("# probe_sigma_um: -1\n" + cols + "1,0,0,0,1,2,3\n"),
            std::vector<std::string>{
                "d.csv:1:19: error: header 'probe_sigma_um': expected a positive number (um), got '-1'"});
  EXPECT_EQ(errors_of("# sphere_nominal_mm: 1, 2\n" + cols + "1,0,0,0,1,2,3\n"),
            std::vector<std::string>{
                "d.csv:1:22: error: header 'sphere_nominal_mm': expected 3 numbers x, y, z (mm), got '1, 2'"});
  EXPECT_EQ(errors_of("# probe_sigma_mm: 0.001\n" + cols + "1,0,0,0,1,2,3\n"),
            std::vector<std::string>{
                "d.csv:1:3: error: header key 'probe_sigma_mm': unit not supported (use probe_sigma_um)"});
  EXPECT_EQ(errors_of("# format: probe-sphere v2\n" + cols + "1,0,0,0,1,2,3\n"),
            std::vector<std::string>{
                "d.csv:1:11: error: format 'probe-sphere v2' is not supported; expected 'probe-sphere v1'"});
  EXPECT_EQ(errors_of(cols), std::vector<std::string>{"d.csv:2: error: no measurements"});
  EXPECT_EQ(errors_of("# only a header\n"),
            std::vector<std::string>{"d.csv:2: error: no column line (seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm) found"});
}

TEST(ProbeCsv, UnreadableFile) {
  ProbeData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(read_probe_csv("/nonexistent/x.csv", d, diags));
  ASSERT_EQ(diags.size(), 1u);
  EXPECT_EQ(format(diags[0]), "/nonexistent/x.csv: error: cannot open the file");
}

}  // namespace
}  // namespace pivot::calib

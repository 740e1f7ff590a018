// Tests for pivot/calibration/axis_track.hpp and `pivot calibrate --axis-track`
// (pivot/app/axis_track_cli.hpp).
//
// Oracles are independent of the code under test: synthetic tracks are made
// here with Rodrigues' formula written out (not Eigen::AngleAxis), a known
// axis line, known SMR positions and a known angular error of the joint; the
// real fanuc-lt-cpa file is checked against facts of the data (its row
// groups, J4/J6 axes collinear at J5 = 0, the angle error common to SMRs).

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <functional>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "pivot/app/axis_track_cli.hpp"
#include "pivot/calibration/axis_track.hpp"

namespace {

using pivot::calib::EffectFamily;
using pivot::calib::JointReport;
using pivot::calib::JointTrack;

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d rodrigues(const Eigen::Vector3d& v, const Eigen::Vector3d& u, double a) {
  return v * std::cos(a) + u.cross(v) * std::sin(a) + u * u.dot(v) * (1 - std::cos(a));
}

struct Synth {
  Eigen::Vector3d point{120.0, -2300.0, 450.0};
  Eigen::Vector3d dir = Eigen::Vector3d(0.3, -0.2, 0.93).normalized();
  std::vector<Eigen::Vector3d> smr0;  // SMR positions at theta = 0, relative to point
  std::vector<double> angle_deg{-75, -49, -23, 3, 29, 55};
  double noise_mm = 0.005;
  unsigned seed = 12345;
  std::function<double(double)> angle_error_rad = [](double) { return 0.0; };

  Synth() {
    // Three SMRs on a nest 400-520 mm from the axis, one of them off-plane.
    const Eigen::Vector3d a = dir.unitOrthogonal(), b = dir.cross(a);
    smr0 = {480 * a + 60 * b + 65 * dir, 420 * a - 110 * b + 17 * dir, 520 * a + 150 * b - 82 * dir};
  }
  JointTrack make(int joint = 5) const {
    std::mt19937 gen(seed);
    std::normal_distribution<double> n(0.0, noise_mm);
    JointTrack t;
    t.joint = joint;
    for (size_t i = 0; i < angle_deg.size(); ++i) {
      const double th = angle_deg[i] * kPi / 180;
      t.lines.push_back(static_cast<int>(i) + 1);
      t.angle_rad.push_back(th);
      std::vector<Eigen::Vector3d> pose;
      for (const Eigen::Vector3d& s : smr0)
        pose.push_back(point + rodrigues(s, dir, th + angle_error_rad(th)) + Eigen::Vector3d(n(gen), n(gen), n(gen)));
      t.smr_mm.push_back(pose);
    }
    return t;
  }
};

double line_distance_mm(const Eigen::Vector3d& p, const Eigen::Vector3d& u, const Eigen::Vector3d& q) {
  const Eigen::Vector3d d = q - p;
  return (d - d.dot(u) * u).norm();
}

TEST(AxisTrack, RecoversAxisLineWithoutNoise) {
  Synth s;
  s.noise_mm = 0;
  JointReport r = pivot::calib::analyse_joint(s.make());
  ASSERT_TRUE(r.before.converged);
  EXPECT_GT(r.before.line.direction.dot(s.dir), 1 - 1e-12);  // sense: positive angle right-handed
  EXPECT_LT(line_distance_mm(r.before.line.point_mm, r.before.line.direction, s.point), 1e-6);
  for (size_t k = 0; k < s.smr0.size(); ++k) {
    const Eigen::Vector3d v = s.smr0[k];
    EXPECT_NEAR(r.before.circles[k].radius_mm, (v - v.dot(s.dir) * s.dir).norm(), 1e-6);
  }
  EXPECT_LT(r.before.in_sample.rms_3d_um, 1e-3);
  EXPECT_TRUE(r.after.effects.empty());
}

TEST(AxisTrack, NoEffectAddsNothing) {
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u}) {
    Synth s;
    s.seed = seed;
    JointReport r = pivot::calib::analyse_joint(s.make());
    EXPECT_TRUE(r.after.effects.empty()) << "seed " << seed << ": added " << r.after.effects.front().name;
    EXPECT_FALSE(r.unexplained) << "seed " << seed << ": " << r.unexplained_where;
    // 5 um noise per coordinate: a 3-D residual of about sqrt(3) * 5 um less the fitted dof.
    EXPECT_LT(r.before.in_sample.rms_3d_um, 9.0);
    EXPECT_LT(line_distance_mm(r.before.line.point_mm, r.before.line.direction, s.point), 0.05);
  }
}

TEST(AxisTrack, RecoversAngleScaleWithinUncertainty) {
  Synth s;
  const double a = 800e-6;  // 800 urad/rad transmission error
  s.angle_error_rad = [a](double th) { return a * th; };
  s.angle_deg = {-360, -216, -72, 72, 216, 360};  // a J4-like sweep: the scale shows between -360 and +360
  JointReport r = pivot::calib::analyse_joint(s.make(4));
  ASSERT_EQ(r.after.effects.size(), 1u);
  EXPECT_EQ(r.after.effects[0].name, "angle.scale");
  EXPECT_EQ(r.after.effects[0].unit, "urad/rad");
  EXPECT_NEAR(r.after.effects[0].value, 800.0, 3 * r.after.effects[0].sigma);
  EXPECT_LT(r.after.effects[0].sigma, 20.0);
  EXPECT_LT(r.after.lopo.rms_tangential_um, r.before.lopo.rms_tangential_um / 5);
  EXPECT_LE(r.after.in_sample.rms_3d_um, r.before.in_sample.rms_3d_um);
  EXPECT_GT(r.smr_angle_correlation, 0.9);
  EXPECT_FALSE(r.unexplained);
}

TEST(AxisTrack, RecoversHarmonicAngleErrorWithinUncertainty) {
  Synth s;
  const double c = 300e-6, d = -900e-6;
  s.angle_error_rad = [=](double th) { return c * std::sin(th) + d * std::cos(th); };
  s.angle_deg = {-150, -90, -30, 30, 90, 150};
  JointReport r = pivot::calib::analyse_joint(s.make());
  ASSERT_EQ(r.after.effects.size(), 2u);
  EXPECT_EQ(r.after.effects[0].name, "angle.harmonic1.sin");
  EXPECT_EQ(r.after.effects[1].name, "angle.harmonic1.cos");
  EXPECT_NEAR(r.after.effects[0].value, 300.0, 3 * r.after.effects[0].sigma + 1);
  EXPECT_NEAR(r.after.effects[1].value, -900.0, 3 * r.after.effects[1].sigma + 1);
  EXPECT_LT(r.after.lopo.rms_3d_um, r.before.lopo.rms_3d_um / 3);
}

TEST(AxisTrack, AnEffectOutsideEveryFamilyIsUnexplained) {
  Synth s;
  // A spike at one pose (e.g. lost motion on one approach): no smooth family fits it.
  s.angle_error_rad = [](double th) { return std::abs(th - 3 * kPi / 180) < 1e-6 ? 1500e-6 : 0.0; };
  JointReport r = pivot::calib::analyse_joint(s.make());
  EXPECT_TRUE(r.unexplained);
  EXPECT_NE(r.unexplained_where.find("tangential"), std::string::npos) << r.unexplained_where;
  EXPECT_NE(r.unexplained_where.find("at line 4"), std::string::npos) << r.unexplained_where;
}

TEST(AxisTrack, LowLeverageSmrIsLeftOutOfTheAngle) {
  Synth s;
  s.smr0[0] = 1.7 * s.dir.unitOrthogonal() - 90 * s.dir;  // like N1 on J4/J6
  s.angle_deg = {-360, -216, -72, 72, 216, 360};
  JointReport r = pivot::calib::analyse_joint(s.make(6));
  EXPECT_TRUE(r.before.circles[0].low_leverage);
  EXPECT_FALSE(r.before.circles[1].low_leverage);
  EXPECT_NEAR(r.before.circles[0].radius_mm, 1.7, 0.05);
  // With N1's 5 um noise over 1.7 mm (3000 urad) in the estimate the angle
  // RMS would be ~1000 urad; without it it is a few tens.
  EXPECT_LT(r.before.in_sample.rms_angle_urad, 60.0);
}

// --- input ------------------------------------------------------------------

std::string row(const std::array<double, 9>& xyz, const std::array<double, 6>& j) {
  std::ostringstream o;
  for (double v : xyz) o << v << ' ';
  for (int k = 0; k < 6; ++k) o << "0 ";
  for (double v : j) o << v << ' ';
  return o.str();
}

TEST(AxisTrackInput, BadFieldsHaveExactMessages) {
  {
    auto r = pivot::calib::parse_track("1 2 3\n", "f.csv");
    ASSERT_EQ(r.diagnostics.size(), 1u);
    EXPECT_EQ(pivot::format(r.diagnostics[0]),
              "f.csv:1:6: error: expected 21 numbers (x y z of 3 SMRs, 6 controller values, J1..J6), got 3");
    EXPECT_FALSE(r.data);
  }
  {
    std::string line = row({1, 2, 3, 4, 5, 6, 7, 8, 9}, {0, 0, 0, 0, 0, 0});
    auto r = pivot::calib::parse_track(line + "\n" + "1 2 x3 " + line.substr(6) + "\n", "f.csv");
    ASSERT_EQ(r.diagnostics.size(), 1u);
    EXPECT_EQ(pivot::format(r.diagnostics[0]), "f.csv:2:5: error: 'x3' is not a number");
  }
  {
    std::string line = row({1, 2, 3, 4, 5, 6, 7, 8, 9}, {0, 0, 0, 0, 0, 0});
    auto r = pivot::calib::parse_track("# comment\n\nnan" + line.substr(1) + "\n", "f.csv");
    ASSERT_EQ(r.diagnostics.size(), 1u);
    EXPECT_EQ(pivot::format(r.diagnostics[0]), "f.csv:3:1: error: 'nan' is not a finite number");
  }
  {
    auto r = pivot::calib::parse_track("", "f.csv");
    ASSERT_EQ(r.diagnostics.size(), 1u);
    EXPECT_EQ(pivot::format(r.diagnostics[0]), "f.csv:1:1: error: no data rows (empty file?)");
  }
  {
    std::string line = row({1, 2, 3, 4, 5, 6, 7, 8, 9}, {0, 0, 0, 0, 0, 0});
    auto r = pivot::calib::parse_track(line + " 7\n", "f.csv");
    ASSERT_EQ(r.diagnostics.size(), 1u);
    // The column is that of the first extra field ("line" ends with a space).
    EXPECT_EQ(pivot::format(r.diagnostics[0]),
              "f.csv:1:" + std::to_string(line.size() + 2) +
                  ": error: expected 21 numbers (x y z of 3 SMRs, 6 controller values, J1..J6), got 22");
  }
}

TEST(AxisTrackInput, GroupsAreDetectedFromTheJointValues) {
  std::string text;
  const std::array<double, 9> p{1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (double j1 : {-9, 3, 15, 27}) text += row(p, {j1, 0, 0, 0, 0, 0}) + "\n";
  for (double j2 : {-30, -14, 2, 18}) text += row(p, {47, j2, -j2, 0, 0, 0}) + "\n";  // FANUC J2/J3 coupling
  for (double j3 : {-55, -40, -25, -10}) text += row(p, {47, 0, j3, 0, 0, 0}) + "\n";
  auto r = pivot::calib::parse_track(text, "g.csv");
  ASSERT_TRUE(r.data);
  std::vector<pivot::Diagnostic> d;
  auto groups = pivot::calib::split_by_joint(*r.data, {}, d);
  EXPECT_TRUE(d.empty());
  ASSERT_EQ(groups.size(), 3u);
  EXPECT_EQ(groups[0].joint, 1);
  EXPECT_EQ(groups[1].joint, 2);
  EXPECT_EQ(groups[2].joint, 3);
  EXPECT_EQ(groups[1].lines.front(), 5);
  EXPECT_NEAR(groups[1].angle_rad.back(), 18 * kPi / 180, 1e-15);

  pivot::calib::SplitOptions no_coupling;
  no_coupling.fanuc_j2_j3_coupling = false;
  d.clear();
  pivot::calib::split_by_joint(*r.data, no_coupling, d);
  ASSERT_FALSE(d.empty());
  EXPECT_EQ(pivot::format(d[0]),
            "g.csv:6:1: error: J2 and J3 change at once (from line 5); expected one joint to move per group "
            "(FANUC J2/J3 coupling is off)");
}

TEST(AxisTrackInput, ShortGroupIsAnError) {
  std::string text;
  const std::array<double, 9> p{1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (double j1 : {-9, 3, 15, 27}) text += row(p, {j1, 0, 0, 0, 0, 0}) + "\n";
  for (double j5 : {-75, -49, -23}) text += row(p, {47, 0, 0, 0, j5, 0}) + "\n";
  auto r = pivot::calib::parse_track(text, "s.csv");
  ASSERT_TRUE(r.data);
  std::vector<pivot::Diagnostic> d;
  auto groups = pivot::calib::split_by_joint(*r.data, {}, d);
  EXPECT_EQ(groups.size(), 1u);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(pivot::format(d[0]),
            "s.csv:5:1: error: joint J5 group (lines 5-7) has 3 poses; at least 4 needed for a leave-one-pose-out fit");
}

// --- the real fanuc-lt-cpa data --------------------------------------------

std::string cpa_file() { return std::string(PIVOT_SHARED_DIR) + "/data/fanuc-lt-cpa/N1N2N3Jval.csv"; }

TEST(AxisTrackCpa, RealDataGivesPhysicallySensibleResults) {
  if (!std::filesystem::exists(cpa_file())) GTEST_SKIP() << "no " << cpa_file() << " (shared data absent)";
  auto rr = pivot::calib::read_track_file(cpa_file());
  ASSERT_TRUE(rr.data);
  ASSERT_EQ(rr.data->rows.size(), 36u);
  std::vector<pivot::Diagnostic> d;
  auto groups = pivot::calib::split_by_joint(*rr.data, {}, d);
  ASSERT_TRUE(d.empty());
  ASSERT_EQ(groups.size(), 6u);
  std::vector<JointReport> reps;
  for (size_t g = 0; g < groups.size(); ++g) {
    EXPECT_EQ(groups[g].joint, static_cast<int>(g) + 1);  // PROVENANCE.md: rows 0-5 J1, 6-11 J2, ...
    EXPECT_EQ(groups[g].lines.size(), 6u);
    reps.push_back(pivot::calib::analyse_joint(groups[g]));
  }
  for (const JointReport& r : reps) {
    SCOPED_TRACE("J" + std::to_string(r.joint));
    EXPECT_TRUE(r.before.converged);
    EXPECT_TRUE(std::isfinite(r.before.lopo.rms_3d_um));
    EXPECT_TRUE(std::isfinite(r.after.lopo.rms_3d_um));
    EXPECT_LE(r.after.in_sample.rms_3d_um, r.before.in_sample.rms_3d_um + 1e-9);
    EXPECT_LE(r.after.lopo.rms_3d_um, r.before.lopo.rms_3d_um + 1e-9);
    // The tangential residual dominates and is one rigid angle error: the
    // pattern is common to the high-leverage SMRs.
    EXPECT_GT(r.before.in_sample.rms_tangential_um, r.before.in_sample.rms_radial_um);
    EXPECT_GT(r.smr_angle_correlation, 0.7);
    EXPECT_LE(static_cast<int>(r.after.effects.size()), 2);
  }
  // J1 of a floor robot is vertical in a levelled tracker frame.
  EXPECT_GT(std::abs(reps[0].before.line.direction.z()), 0.999);
  // J2, J3, J5 parallel; J4 and J6 collinear at J5 = 0.
  EXPECT_GT(std::abs(reps[1].before.line.direction.dot(reps[2].before.line.direction)), 0.9999);
  EXPECT_GT(std::abs(reps[1].before.line.direction.dot(reps[4].before.line.direction)), 0.9999);
  EXPECT_GT(std::abs(reps[3].before.line.direction.dot(reps[5].before.line.direction)), 0.9999);
  EXPECT_LT(line_distance_mm(reps[3].before.line.point_mm, reps[3].before.line.direction, reps[5].before.line.point_mm),
            0.5);
  // N1 sits ~1.7 mm from the J4/J6 axes: low leverage there, not elsewhere.
  EXPECT_TRUE(reps[3].before.circles[0].low_leverage);
  EXPECT_TRUE(reps[5].before.circles[0].low_leverage);
  EXPECT_NEAR(reps[3].before.circles[0].radius_mm, 1.7, 0.2);
  EXPECT_FALSE(reps[0].before.circles[0].low_leverage);
  // J4 and J6 turn the same nest about the same line: whatever angle effect
  // is found, the two sweeps must agree on it.
  ASSERT_FALSE(reps[3].after.effects.empty());
  ASSERT_FALSE(reps[5].after.effects.empty());
  EXPECT_EQ(reps[3].after.effects[0].name, reps[5].after.effects[0].name);
  const double a4 = reps[3].after.effects[0].value, a6 = reps[5].after.effects[0].value;
  const double s46 = std::hypot(reps[3].after.effects[0].sigma, reps[5].after.effects[0].sigma);
  EXPECT_LT(std::abs(a4 - a6), 3 * s46);
  // Return to the same pose (J4/J6 = -360 vs +360) differs by 44-94 um (PROVENANCE.md).
  EXPECT_GT(reps[3].same_pose_repeatability_um, 30.0);
  EXPECT_LT(reps[3].same_pose_repeatability_um, 100.0);
}

TEST(AxisTrackCli, WritesJsonAndPlots) {
  if (!std::filesystem::exists(cpa_file())) GTEST_SKIP() << "no " << cpa_file() << " (shared data absent)";
  const std::filesystem::path dir = std::filesystem::path(PIVOT_BINARY_DIR) / "axis_track_cli_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ostringstream out, err;
  pivot::app::AxisTrackRequest rq{cpa_file(), (dir / "report.json").string(), (dir / "plots").string()};
  EXPECT_EQ(pivot::app::run_axis_track(rq, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("J4"), std::string::npos);
  std::ifstream in(dir / "report.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string json = ss.str();
  EXPECT_NE(json.find("\"format\": \"pivot-axis-track-report v1\""), std::string::npos);
  EXPECT_NE(json.find("\"effects_added\""), std::string::npos);
  EXPECT_NE(json.find("\"unexplained\""), std::string::npos);
  for (int j = 1; j <= 6; ++j)
    EXPECT_TRUE(std::filesystem::exists(dir / "plots" / ("axis_track_J" + std::to_string(j) + ".svg")));
}

TEST(AxisTrackCli, BadInputIsExitOne) {
  const std::filesystem::path dir = std::filesystem::path(PIVOT_BINARY_DIR) / "axis_track_cli_test_bad";
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "bad.csv");
    f << "1 2 3\n";
  }
  std::ostringstream out, err;
  pivot::app::AxisTrackRequest rq{(dir / "bad.csv").string(), (dir / "r.json").string(), ""};
  EXPECT_EQ(pivot::app::run_axis_track(rq, out, err), 1);
  EXPECT_EQ(err.str(), (dir / "bad.csv").string() +
                           ":1:6: error: expected 21 numbers (x y z of 3 SMRs, 6 controller values, J1..J6), got 3\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "r.json"));
  std::ostringstream out2, err2;
  EXPECT_EQ(pivot::app::run_axis_track({"", "", ""}, out2, err2), 2);
  std::ostringstream out3, err3;
  EXPECT_EQ(pivot::app::run_axis_track({(dir / "missing.csv").string(), "", ""}, out3, err3), 1);
  EXPECT_EQ(err3.str(), (dir / "missing.csv").string() + ": error: cannot open file\n");
}

}  // namespace

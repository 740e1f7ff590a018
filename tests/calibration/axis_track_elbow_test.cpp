// The axis track's two-axis (elbow.*) families, analyse_tracks and the
// not-testable notes (pivot/calibration/axis_track.hpp), on a synthetic J2
// sweep whose forearm also turns about the elbow (Rodrigues' formula written
// out here, not Eigen::AngleAxis), and the finding on the real fanuc-lt-cpa
// J1-J3 tracks (docs/robot.md "FANUC J1-J3").
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <random>

#include "pivot/calibration/axis_track.hpp"

namespace {

using pivot::calib::JointReport;
using pivot::calib::JointTrack;

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d rodrigues(const Eigen::Vector3d& v, const Eigen::Vector3d& u, double a) {
  return v * std::cos(a) + u.cross(v) * std::sin(a) + u * u.dot(v) * (1 - std::cos(a));
}

// A J2-like sweep whose forearm turns kappa * theta more about a parallel
// elbow axis 600 mm out on the upper arm (the elbow axis turns with J2).
JointTrack elbow_track(double kappa, const Eigen::Vector3d& point, const Eigen::Vector3d& dir,
                       const Eigen::Vector3d& elbow0) {
  std::mt19937 gen(777);
  std::normal_distribution<double> n(0.0, 0.005);
  const Eigen::Vector3d a = (elbow0 - point).normalized(), b = dir.cross(a);
  const std::vector<Eigen::Vector3d> smr = {elbow0 + 420 * a + 60 * b + 65 * dir, elbow0 + 380 * a - 110 * b + 17 * dir,
                                            elbow0 + 450 * a + 150 * b - 82 * dir};
  JointTrack t;
  t.joint = 2;
  for (double deg : {-30.0, -14.0, 2.0, 18.0, 34.0, 50.0}) {
    const double th = deg * kPi / 180;
    t.lines.push_back(static_cast<int>(t.lines.size()) + 1);
    t.angle_rad.push_back(th);
    const Eigen::Vector3d pe = point + rodrigues(elbow0 - point, dir, th);
    std::vector<Eigen::Vector3d> pose;
    for (const Eigen::Vector3d& s : smr) {
      const Eigen::Vector3d x = point + rodrigues(s - point, dir, th);
      pose.push_back(pe + rodrigues(x - pe, dir, kappa * th) + Eigen::Vector3d(n(gen), n(gen), n(gen)));
    }
    t.smr_mm.push_back(pose);
  }
  return t;
}

}  // namespace

TEST(AxisTrackElbow, CouplingIsRecoveredWhenTheElbowAxisIsKnown) {
  const Eigen::Vector3d point(120.0, -2300.0, 450.0), dir = Eigen::Vector3d(0.02, 0.999, -0.03).normalized();
  const Eigen::Vector3d elbow0 = point + 600 * dir.unitOrthogonal();
  const double kappa = 1500e-6;
  const JointTrack t = elbow_track(kappa, point, dir, elbow0);
  pivot::calib::AxisTrackOptions o;
  o.elbow_point_mm = elbow0 + 37.0 * dir;  // any point of the axis
  const JointReport r = pivot::calib::analyse_joint(t, o);
  ASSERT_FALSE(r.after.effects.empty());
  EXPECT_EQ(r.after.effects[0].family, "elbow.scale");
  EXPECT_NEAR(r.after.effects[0].value, kappa * 1e6, 3 * r.after.effects[0].sigma + 1e-9);
  EXPECT_LT(r.after.lopo.rms_3d_um, 0.3 * r.before.lopo.rms_3d_um);
  EXPECT_FALSE(r.unexplained) << r.unexplained_where;
  // Without the elbow axis the two-axis families are not tried.
  const JointReport n = pivot::calib::analyse_joint(t);
  for (const auto& tr : n.trials) EXPECT_EQ(tr.family.rfind("elbow.", 0), std::string::npos) << tr.family;
  // A monotonic sweep cannot test the approach direction; a tilted axis can test gravity.
  ASSERT_FALSE(r.not_testable.empty());
  EXPECT_EQ(r.not_testable[0].rfind("approach direction", 0), 0u) << r.not_testable[0];
  for (const std::string& s : r.not_testable) EXPECT_EQ(s.rfind("gravity", 0), std::string::npos) << s;
}

TEST(AxisTrackElbow, FanucJ1ToJ3FindingIsPinned) {
  // docs/robot.md "FANUC J1-J3": J2 tried with the elbow axis from the J3
  // sweep; neither elbow family pays out of sample (LOPO 3-D 882.4 / 702.8 um
  // vs 631.7 um for angle.quadratic alone, 634.5 um for elbow.gravity on top),
  // J1 can test neither gravity (vertical axis) nor approach (monotonic sweep).
  const std::string file = std::string(PIVOT_SHARED_DIR) + "/data/fanuc-lt-cpa/N1N2N3Jval.csv";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << file << " absent";
  auto rr = pivot::calib::read_track_file(file);
  ASSERT_TRUE(rr.data);
  std::vector<pivot::Diagnostic> d;
  const auto tracks = pivot::calib::split_by_joint(*rr.data, {}, d);
  ASSERT_EQ(tracks.size(), 6u);
  const std::vector<JointReport> reps = pivot::calib::analyse_tracks(tracks);
  const JointReport& j1 = reps[0];
  const JointReport& j2 = reps[1];
  ASSERT_EQ(j2.joint, 2);
  int elbow_trials = 0;
  for (const auto& t : j2.trials)
    if (t.family.rfind("elbow.", 0) == 0) {
      ++elbow_trials;
      EXPECT_FALSE(t.accepted) << t.family;
      EXPECT_GT(t.lopo_rms_3d_um, j2.after.lopo.rms_3d_um) << t.family;
    }
  EXPECT_EQ(elbow_trials, 4);  // both families, steps 1 and 2
  ASSERT_EQ(j2.after.effects.size(), 1u);
  EXPECT_EQ(j2.after.effects[0].family, "angle.quadratic");
  EXPECT_NEAR(j2.after.lopo.rms_3d_um, 631.7, 0.5);
  EXPECT_TRUE(j2.unexplained);
  ASSERT_EQ(j1.not_testable.size(), 2u);
  EXPECT_EQ(j1.not_testable[0].rfind("approach direction", 0), 0u);
  EXPECT_EQ(j1.not_testable[1].rfind("gravity: the axis is 0.45 deg", 0), 0u) << j1.not_testable[1];
  EXPECT_TRUE(j1.after.effects.empty());
}

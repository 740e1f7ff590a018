// eq. (3)-(11) of the seed against pivot's kinematics core on
// machines/sencer-ac.yaml, round trips and finite differences.
#include "pivot/servo/sencer_ac.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>
#include <random>

#include "pivot/kinematics/kinematics.hpp"
#include "pivot/machines/config.hpp"

namespace pivot::servo {
namespace {

constexpr double kPi = std::numbers::pi;

Vec5 random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> lin(-150, 150), ang(-1.2, 1.2), c(-4, 4);
  Vec5 q;
  q << lin(rng), lin(rng), lin(rng), ang(rng), c(rng);
  return q;
}

machines::MachineConfig load_sencer() {
  machines::LoadResult r = machines::load(PIVOT_SOURCE_DIR "/machines/sencer-ac.yaml");
  for (const auto& d : r.diagnostics) ADD_FAILURE() << format(d);
  EXPECT_TRUE(r.config.has_value());
  return *r.config;
}

// P-system = pivot table frame turned by pi about Z, origin at the A point (0,0,-a2).
Eigen::Vector3d table_to_p(const Eigen::Vector3d& v_table, bool is_point, double a2) {
  const Eigen::Matrix3d rz_pi = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d shifted = is_point ? Eigen::Vector3d(v_table - Eigen::Vector3d(0, 0, -a2)) : v_table;
  return rz_pi.transpose() * shifted;
}

TEST(SencerAc, PivotKinematicsCoreAgreesWithEq6OnTheYamlMachine) {
  const machines::MachineConfig cfg = load_sencer();
  const AcGeometry g;
  std::mt19937 rng(11);
  for (int i = 0; i < 200; ++i) {
    const Vec5 q = random_q(rng);
    kin::Joints j(5);
    for (int k = 0; k < 5; ++k) j(k) = q(k);
    const kin::ToolPose pose = kin::tool_pose(cfg.nominal, j, 0.0);
    const Eigen::Vector3d tip_p = table_to_p(pose.tip, true, g.a2_mm);
    const Eigen::Vector3d axis_p = table_to_p(pose.axis, false, g.a2_mm);
    EXPECT_LT((tip_p - tip_from_drives(g, q)).norm(), 1e-9) << "seed 11 sample " << i;
    EXPECT_LT((axis_p - tool_axis(q(3), q(4))).norm(), 1e-12) << "seed 11 sample " << i;
  }
}

TEST(SencerAc, Eq6CompletedIsARotationAndFkInvertsIt) {
  const AcGeometry g{70.0, 12.0};  // d4 != 0 exercises the rotating offset too
  std::mt19937 rng(12);
  for (int i = 0; i < 100; ++i) {
    const Vec5 q = random_q(rng);
    const Eigen::Matrix3d A = rotation_mp(q(3), q(4));
    EXPECT_LT((A * A.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(A.determinant(), 1.0, 1e-14);
    const Eigen::Vector3d P = tip_from_drives(g, q);
    EXPECT_LT((drives_from_tip(g, P, q(3), q(4)) - q.head<3>()).norm(), 1e-10);
    // The first two rows are eq. (6) as printed.
    const double sa = std::sin(q(3)), ca = std::cos(q(3)), sc = std::sin(q(4)), cc = std::cos(q(4));
    EXPECT_NEAR(A(0, 0), -cc, 1e-15);
    EXPECT_NEAR(A(0, 1), sc, 1e-15);
    EXPECT_NEAR(A(1, 0), -ca * sc, 1e-15);
    EXPECT_NEAR(A(1, 1), -ca * cc, 1e-15);
    EXPECT_NEAR(A(1, 2), sa, 1e-15);
  }
}

TEST(SencerAc, PrintedEq7DiffersFromTheInverseOfEq6ExactlyByTwiceTheA2Term) {
  const AcGeometry g;
  std::mt19937 rng(13);
  for (int i = 0; i < 50; ++i) {
    const Vec5 q = random_q(rng);
    const Eigen::Vector3d d = tip_eq7_printed(g, q) - tip_from_drives(g, q);
    // eq. (7)'s a2 column is -A^T e_z a2; the inverse of eq. (6) needs +A^T e_z a2.
    const Eigen::Vector3d expect = -2.0 * g.a2_mm * rotation_mp(q(3), q(4)).transpose() * Eigen::Vector3d::UnitZ();
    EXPECT_LT((d - expect).norm(), 1e-10);
  }
  // With a2 = 0 the printed eq. (7) is the inverse.
  const AcGeometry g0{0.0, 0.0};
  const Vec5 q = random_q(rng);
  EXPECT_LT((tip_eq7_printed(g0, q) - tip_from_drives(g0, q)).norm(), 1e-12);
}

TEST(SencerAc, Eq3InvertsEq4) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> a(-1.5, 1.5), c(-kPi, kPi);
  for (int i = 0; i < 100; ++i) {
    const double aa = a(rng), cc = c(rng);
    const Eigen::Vector2d back = rotary_from_axis(tool_axis(aa, cc), cc + 0.1);
    EXPECT_NEAR(back(0), aa, 1e-12);
    EXPECT_NEAR(back(1), cc, 1e-12);
  }
  // c is taken nearest the seed, mod 2 pi
  EXPECT_NEAR(rotary_from_axis(tool_axis(0.2, 0.3), 0.3 + 4 * kPi)(1), 0.3 + 4 * kPi, 1e-12);
}

TEST(SencerAc, JacobiansMatchCentralDifferences) {
  const AcGeometry g{70.0, 9.0};
  std::mt19937 rng(15);
  const double h = 1e-6;
  for (int i = 0; i < 50; ++i) {
    const Vec5 q = random_q(rng);
    const Mat5 J = pose_jacobian(g, q);
    for (int k = 0; k < 5; ++k) {
      Vec5 qp = q, qm = q;
      qp(k) += h;
      qm(k) -= h;
      const Eigen::Vector3d col = (tip_from_drives(g, qp) - tip_from_drives(g, qm)) / (2 * h);
      EXPECT_LT((J.block<3, 1>(0, k) - col).norm(), 1e-6) << "column " << k;
    }
    EXPECT_EQ(J.row(3), (Eigen::Matrix<double, 1, 5>() << 0, 0, 0, 1, 0).finished());
    EXPECT_EQ(J.row(4), (Eigen::Matrix<double, 1, 5>() << 0, 0, 0, 0, 1).finished());
    const Eigen::Matrix<double, 3, 2> JO = orientation_jacobian(q(3), q(4));
    const Eigen::Vector3d da = (tool_axis(q(3) + h, q(4)) - tool_axis(q(3) - h, q(4))) / (2 * h);
    const Eigen::Vector3d dc = (tool_axis(q(3), q(4) + h) - tool_axis(q(3), q(4) - h)) / (2 * h);
    EXPECT_LT((JO.col(0) - da).norm(), 1e-8);
    EXPECT_LT((JO.col(1) - dc).norm(), 1e-8);
  }
}

TEST(SencerAc, JointDerivativesAreExactTimeDerivativesOfEq6) {
  // A pose trajectory P(t), a(t), c(t) in closed form; q(t) by eq. (6);
  // compare joints_from_pose's qd, qdd with central differences of q(t).
  const AcGeometry g{70.0, 5.0};
  auto pose = [](double t, Eigen::Vector3d& P, Eigen::Vector3d& Pd, Eigen::Vector3d& Pdd, Eigen::Vector3d& a,
                 Eigen::Vector3d& c) {
    P = {10 * std::sin(t), 3 * t * t, std::cos(2 * t)};
    Pd = {10 * std::cos(t), 6 * t, -2 * std::sin(2 * t)};
    Pdd = {-10 * std::sin(t), 6, -4 * std::cos(2 * t)};
    a = {0.3 * std::sin(3 * t), 0.9 * std::cos(3 * t), -2.7 * std::sin(3 * t)};
    c = {t * t, 2 * t, 2};
  };
  const double t = 0.7, h = 1e-4;
  Eigen::Vector3d P, Pd, Pdd, a, c;
  auto q_at = [&](double tt) {
    pose(tt, P, Pd, Pdd, a, c);
    return joints_from_pose(g, P, Pd, Pdd, a, c).q;
  };
  const Vec5 qp = q_at(t + h), qm = q_at(t - h), q0 = q_at(t);
  const JointKinematics k = joints_from_pose(g, P, Pd, Pdd, a, c);
  EXPECT_LT((k.qd - (qp - qm) / (2 * h)).norm(), 1e-6);
  EXPECT_LT((k.qdd - (qp - 2 * q0 + qm) / (h * h)).norm(), 1e-4);
  // and eq. (11): Pd = J qd
  const Mat5 J = pose_jacobian(g, k.q);
  EXPECT_LT(((J * k.qd).head<3>() - Pd).norm(), 1e-9);
}

}  // namespace
}  // namespace pivot::servo

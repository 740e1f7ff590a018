// Kinematics of the Exechon-type hybrid machine (kinematics/hybrid.hpp):
// round trips on perturbed geometry, an independent check of the closure
// (built with Eigen::AngleAxis, not the code's rotation helpers), closed
// forms at home, finite-difference Jacobians and the status enum.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pivot/kinematics/hybrid.hpp"

namespace hyb = pivot::kin::hybrid;
using Eigen::Vector3d;

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr std::uint64_t kSeed = 20261216;

double uni(std::mt19937_64& g, double a, double b) {
  return a + (b - a) * (static_cast<double>(g() >> 11) * (1.0 / 9007199254740992.0));
}

hyb::HybridModel perturbed(std::mt19937_64& g) {
  hyb::Params p = hyb::nominal_params();
  for (int i = 0; i < hyb::kParams; ++i) {
    const double amp = hyb::param_unit(i) == hyb::Unit::Deg   ? 0.1 * kDeg
                       : hyb::param_unit(i) == hyb::Unit::Ppm ? 2e-4
                                                              : 1.0;
    p(i) += uni(g, -amp, amp);
  }
  return hyb::make_model(p);
}

hyb::HybridJoints random_q(std::mt19937_64& g) {
  hyb::HybridJoints q;
  q << uni(g, 600, 830), uni(g, 600, 830), uni(g, 600, 830), uni(g, 2, 100) * kDeg, uni(g, -300, 300) * kDeg;
  return q;
}

Eigen::Matrix3d R(const Vector3d& axis, double a) { return Eigen::AngleAxisd(a, axis).toRotationMatrix(); }

}  // namespace

TEST(HybridKinematics, HomeOfTheNominalMachineIsTheClosedForm) {
  const hyb::HybridModel m = hyb::make_model(hyb::nominal_params());
  // SCIENCE.md §3.1: platform level 700 mm down, L1 = L3 = 713.9, L2 = 733.7.
  EXPECT_NEAR(m.home(0), std::hypot(140.0, 700.0), 1e-12);
  EXPECT_NEAR(m.home(1), std::hypot(220.0, 700.0), 1e-12);
  EXPECT_NEAR(m.home(2), std::hypot(140.0, 700.0), 1e-12);
  const hyb::HybridFk f = hyb::forward(m, m.home);
  ASSERT_EQ(f.status, hyb::HybridStatus::Ok);
  // O_M = (0, 45, -700); A origin 150 below, tool 150 further: (0, 45, -1000).
  EXPECT_NEAR((f.tip - Vector3d(0, 45, -1000)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((f.axis - Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(f.passive(0), 0.0, 1e-12);
  EXPECT_NEAR(f.passive(1), 0.0, 1e-12);
}

TEST(HybridKinematics, ClosureHoldsByAnIndependentConstruction) {
  std::mt19937_64 g(kSeed);
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const hyb::HybridModel m = perturbed(g);
    const hyb::HybridJoints q = random_q(g);
    const hyb::HybridFk f = hyb::forward_unchecked(m, q, m.home_passive);
    if (f.status != hyb::HybridStatus::Ok) continue;
    ++checked;
    const hyb::Params& p = m.p;
    const hyb::Passive& s = f.passive;
    const Eigen::Matrix3d Rp = R(Vector3d::UnitX(), s(0));
    const Eigen::Matrix3d RM = Rp * R(Vector3d::UnitY(), s(1));
    const double yh = 0.5 * (p(hyb::kB1Y) + p(hyb::kB3Y));
    const Vector3d OM = Rp * Vector3d(s(2), -yh, s(3));
    const Vector3d yM = RM.col(1);
    const Vector3d B1 = OM + RM * Vector3d(p(hyb::kB1X), yh, p(hyb::kB1Z));
    const Vector3d B3 = OM + RM * Vector3d(p(hyb::kB3X), yh, p(hyb::kB3Z));
    const Vector3d B2 = OM + RM * Vector3d(p(hyb::kB2X), p(hyb::kB2Y), p(hyb::kB2Z));
    const Vector3d Rj(-p(hyb::kLam1), 0, 0), Tj(p(hyb::kLam2), 0, 0), Sj(0, p(hyb::kLam3) + p(hyb::kLam4), 0);
    const double l1 = q(0) * (1 + p(hyb::kScale1)) + p(hyb::kB1);
    const double l2 = q(1) * (1 + p(hyb::kScale2)) + p(hyb::kB2);
    const double l3 = q(2) * (1 + p(hyb::kScale3)) + p(hyb::kB3);
    EXPECT_NEAR((B1 - Rj).norm(), l1, 1e-9);
    EXPECT_NEAR((B3 - Tj).norm(), l3, 1e-9);
    // Legs 1 and 3 lie in the plane through the base X line normal to y_M.
    EXPECT_NEAR(yM.dot(Vector3d::UnitX()), 0.0, 1e-12);
    EXPECT_NEAR(yM.dot(B1), 0.0, 1e-9);
    EXPECT_NEAR(yM.dot(B3), 0.0, 1e-9);
    // Leg 2: B2 - S = Rc (f, e, -l2): its length and its component along d.
    const Eigen::Matrix3d Rc = R(Vector3d::UnitX(), s(4)) * R(Vector3d::UnitY(), s(5));
    const Vector3d d = -Rc.col(2);
    const double f2 = p(hyb::kF) * p(hyb::kF) + p(hyb::kE) * p(hyb::kE);
    EXPECT_NEAR((B2 - Sj).squaredNorm(), l2 * l2 + f2, 1e-6);
    EXPECT_NEAR((B2 - Sj).dot(d), l2, 1e-9);
    // Revolute at B2 normal to the leg.
    const Vector3d w2 =
        RM * R(Vector3d::UnitZ(), p(hyb::kW2z)) * R(Vector3d::UnitY(), p(hyb::kW2y)) * Vector3d::UnitX();
    EXPECT_NEAR(w2.dot(d), 0.0, 1e-12);
    // Wrist by AngleAxis.
    const Eigen::Matrix3d W = RM * R(Vector3d::UnitX(), p(hyb::kRx)) * R(Vector3d::UnitY(), p(hyb::kRy));
    const Eigen::Matrix3d WC = W * R(Vector3d::UnitZ(), q(4) + p(hyb::kC0));
    const Vector3d tip = OM + WC * (Vector3d(0, p(hyb::kC), -150) +
                                    R(Vector3d::UnitX(), q(3)) * Vector3d(p(hyb::kXa), p(hyb::kYa), p(hyb::kZa)));
    EXPECT_NEAR((tip - f.tip).norm(), 0.0, 1e-9);
    EXPECT_NEAR((-(WC * R(Vector3d::UnitX(), q(3))).col(2) - f.axis).norm(), 0.0, 1e-12);
  }
  EXPECT_GE(checked, 30);
}

TEST(HybridKinematics, RoundTripsOnPerturbedGeometry) {
  std::mt19937_64 g(kSeed + 1);
  SCOPED_TRACE("seed " + std::to_string(kSeed + 1));
  int checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const hyb::HybridModel m = perturbed(g);
    const hyb::HybridJoints q = random_q(g);
    const hyb::HybridFk f = hyb::forward(m, q);
    if (f.status != hyb::HybridStatus::Ok) continue;
    ++checked;
    // IK(FK(q)) = q from the home seed.
    const hyb::HybridIk ik = hyb::inverse(m, f.tip, q(3), q(4), m.home);
    ASSERT_EQ(ik.status, hyb::HybridStatus::Ok) << "trial " << trial;
    EXPECT_NEAR((ik.q - q).head<3>().cwiseAbs().maxCoeff(), 0.0, 1e-9) << "trial " << trial;
    // FK(IK(x)) = x.
    const hyb::HybridFk back = hyb::forward(m, ik.q);
    ASSERT_EQ(back.status, hyb::HybridStatus::Ok);
    EXPECT_NEAR((back.tip - f.tip).norm(), 0.0, 1e-9);
    // From the tool axis: A and C too.
    hyb::HybridJoints seed = m.home;
    seed(4) = q(4) + 0.2;  // on C's turn, not at the answer
    const hyb::HybridIk ika = hyb::inverse_axis(m, f.tip, f.axis, seed);
    ASSERT_EQ(ika.status, hyb::HybridStatus::Ok)
        << "trial " << trial << " q " << q.transpose() << " got " << ika.q.transpose() << " res " << ika.residual_mm;
    EXPECT_NEAR((ika.q.head<3>() - q.head<3>()).cwiseAbs().maxCoeff(), 0.0, 1e-9);
    EXPECT_NEAR(ika.q(3), q(3), 1e-11);
    EXPECT_NEAR(ika.q(4), q(4), 1e-11);
  }
  EXPECT_GE(checked, 40);
}

TEST(HybridKinematics, JacobiansMatchFiniteDifferences) {
  std::mt19937_64 g(kSeed + 2);
  for (int trial = 0; trial < 10; ++trial) {
    const hyb::HybridModel m = perturbed(g);
    const hyb::HybridJoints q = random_q(g);
    const hyb::HybridFk f = hyb::forward_unchecked(m, q, m.home_passive);
    if (f.status != hyb::HybridStatus::Ok) continue;
    const Vector3d legs = q.head<3>();
    const Eigen::Matrix<double, 6, 6> J = hyb::closure_jacobian(m.p, f.passive, legs);
    const double h = 1e-6;
    for (int j = 0; j < 6; ++j) {
      hyb::Passive sp = f.passive, sm = f.passive;
      sp(j) += h;
      sm(j) -= h;
      const Eigen::Matrix<double, 6, 1> col =
          (hyb::closure_residual<double>(m.p, sp, legs) - hyb::closure_residual<double>(m.p, sm, legs)) / (2 * h);
      EXPECT_NEAR((col - J.col(j)).norm(), 0.0, 1e-5 * std::max(1.0, col.norm()));
    }
    const Eigen::Matrix<double, 3, 5> T = hyb::tip_jacobian(m, q, f.passive);
    for (int j = 0; j < 5; ++j) {
      const double hj = j < 3 ? 1e-4 : 1e-6;
      hyb::HybridJoints qp = q, qm = q;
      qp(j) += hj;
      qm(j) -= hj;
      const hyb::HybridFk fp = hyb::forward_unchecked(m, qp, f.passive);
      const hyb::HybridFk fm = hyb::forward_unchecked(m, qm, f.passive);
      ASSERT_EQ(fp.status, hyb::HybridStatus::Ok);
      ASSERT_EQ(fm.status, hyb::HybridStatus::Ok);
      const Vector3d col = (fp.tip - fm.tip) / (2 * hj);
      EXPECT_NEAR((col - T.col(j)).norm(), 0.0, 1e-5 * std::max(1.0, col.norm())) << "joint " << j;
    }
  }
}

TEST(HybridKinematics, SymmetricLegsGiveNoParasiticShiftOnTheNominalMachine) {
  const hyb::HybridModel m = hyb::make_model(hyb::nominal_params());
  for (double L2 : {650.0, 733.0, 800.0}) {
    hyb::HybridJoints q;
    q << 700.0, L2, 700.0, 0.0, 0.0;
    const hyb::Parasitic pm = hyb::parasitic_motion(m, q);
    ASSERT_EQ(pm.status, hyb::HybridStatus::Ok);
    EXPECT_NEAR(pm.x_mm, 0.0, 1e-9);  // mirror symmetry about base YZ
    EXPECT_NEAR(pm.gamma_rad, 0.0, 1e-12);
    EXPECT_NEAR(pm.beta_rad, 0.0, 1e-12);
  }
  // Unequal legs 1 and 3 tilt the platform (beta) and shift it sideways: the
  // parasitic x is then not zero.
  hyb::HybridJoints q;
  q << 650.0, 733.0, 780.0, 0.0, 0.0;
  const hyb::Parasitic pm = hyb::parasitic_motion(m, q);
  ASSERT_EQ(pm.status, hyb::HybridStatus::Ok);
  EXPECT_GT(std::abs(pm.beta_rad), 1e-3);
  EXPECT_GT(std::abs(pm.x_mm), 1.0);
}

TEST(HybridKinematics, OutOfWorkspaceIsAStatusNotAnAnswer) {
  const hyb::HybridModel m = hyb::make_model(hyb::nominal_params());
  hyb::HybridJoints q = m.home;
  q(0) = 900.0;  // beyond the 864 mm stroke
  EXPECT_EQ(hyb::forward(m, q).status, hyb::HybridStatus::JointLimit);
  q = m.home;
  q(3) = 120.0 * kDeg;  // A beyond 115 deg
  EXPECT_EQ(hyb::forward(m, q).status, hyb::HybridStatus::JointLimit);
  // Legs that cannot close (R-T 500 mm apart, legs 1 and 3 differ by more):
  // the unchecked closure reports NotConverged.
  q = m.home;
  q(0) = 563.0;
  q(2) = 1400.0;
  EXPECT_EQ(hyb::forward_unchecked(m, q, m.home_passive).status, hyb::HybridStatus::NotConverged);
  q = m.home;
  q(1) = std::nan("");
  EXPECT_NE(hyb::forward(m, q).status, hyb::HybridStatus::Ok);
  // A target 2 m away: no leg lengths reach it.
  const hyb::HybridIk ik = hyb::inverse(m, Vector3d(0, 45, -3000), 0.0, 0.0, m.home);
  EXPECT_NE(ik.status, hyb::HybridStatus::Ok);
  // A target reachable only with legs longer than the stroke.
  const hyb::HybridIk ik2 = hyb::inverse(m, Vector3d(0, 45, -1200), 0.0, 0.0, m.home);
  EXPECT_EQ(ik2.status, hyb::HybridStatus::JointLimit);
}

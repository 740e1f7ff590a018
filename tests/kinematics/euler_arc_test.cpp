// kin::euler_zxz_* and kin::arc_centre_from_radius. Oracles: the Z-X-Z
// product written out by hand, round trips over seeded random angles, and
// hand-worked arcs (chord 10 mm, radius 5 and 5*sqrt(2)).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "pivot/kinematics/arc.hpp"
#include "pivot/kinematics/euler.hpp"

using namespace pivot::kin;

namespace {
constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d by_hand(double a, double b, double c) {
  const double ca = std::cos(a), sa = std::sin(a), cb = std::cos(b), sb = std::sin(b), cc = std::cos(c),
               sc = std::sin(c);
  Eigen::Matrix3d R;
  R << ca * cc - sa * cb * sc, -ca * sc - sa * cb * cc, sa * sb,  //
      sa * cc + ca * cb * sc, -sa * sc + ca * cb * cc, -ca * sb,  //
      sb * sc, sb * cc, cb;
  return R;
}
}  // namespace

TEST(EulerZxz, MatrixIsRzRxRz) {
  EXPECT_TRUE(euler_zxz_matrix(0.3, -1.1, 2.5).isApprox(by_hand(0.3, -1.1, 2.5), 1e-14));
  // Rz(90 deg): X -> Y.
  EXPECT_TRUE((euler_zxz_matrix(kPi / 2, 0, 0) * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-15));
}

TEST(EulerZxz, AnglesRoundTripIncludingSingularities) {
  const unsigned seed = 20261216;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-kPi, kPi), v(0.0, kPi);
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Matrix3d R = by_hand(u(rng), v(rng), u(rng));
    const Eigen::Vector3d abc = euler_zxz_angles(R);
    EXPECT_TRUE(euler_zxz_matrix(abc).isApprox(R, 1e-12)) << "seed " << seed << " k " << k;
    EXPECT_GE(abc(1), 0.0);
    EXPECT_LE(abc(1), kPi);
  }
  for (double b : {0.0, kPi}) {
    const Eigen::Matrix3d R = by_hand(0.7, b, 0.4);
    const Eigen::Vector3d abc = euler_zxz_angles(R);
    EXPECT_EQ(abc(0), 0.0);
    EXPECT_NEAR(abc(1), b, 1e-15);
    EXPECT_TRUE(euler_zxz_matrix(abc).isApprox(R, 1e-12));
  }
}

TEST(ArcCentre, HandWorkedCentres) {
  const Eigen::Vector2d s(0, 0), e(10, 0);
  const double r = 5 * std::sqrt(2.0);
  // G03 short arc: the centre is left of the chord (+b side); G02 right.
  ArcCentre ccw = arc_centre_from_radius(s, e, r, ArcDirection::Ccw, 0.0);
  ASSERT_EQ(ccw.status, ArcStatus::Ok);
  EXPECT_TRUE(ccw.centre.isApprox(Eigen::Vector2d(5, 5), 1e-12));
  EXPECT_NEAR(ccw.chord_mm, 10.0, 1e-15);
  EXPECT_TRUE(arc_centre_from_radius(s, e, r, ArcDirection::Cw, 0.0).centre.isApprox(Eigen::Vector2d(5, -5), 1e-12));
  // A negative R takes the long arc: the other side.
  EXPECT_TRUE(arc_centre_from_radius(s, e, -r, ArcDirection::Ccw, 0.0).centre.isApprox(Eigen::Vector2d(5, -5), 1e-12));
  // R = half the chord: the midpoint.
  EXPECT_TRUE(arc_centre_from_radius(s, e, 5.0, ArcDirection::Cw, 0.0).centre.isApprox(Eigen::Vector2d(5, 0), 1e-12));
}

TEST(ArcCentre, CentreIsEquidistantAndOnTheRightSide) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-100, 100);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector2d s(u(rng), u(rng)), e(u(rng), u(rng));
    const double r = (0.5 + std::abs(u(rng)) / 50.0) * (e - s).norm() * (k % 2 ? 1 : -1);
    for (ArcDirection dir : {ArcDirection::Cw, ArcDirection::Ccw}) {
      const ArcCentre c = arc_centre_from_radius(s, e, r, dir, 0.0);
      ASSERT_EQ(c.status, ArcStatus::Ok);
      EXPECT_NEAR((s - c.centre).norm(), std::abs(r), 1e-9 * std::abs(r));
      EXPECT_NEAR((e - c.centre).norm(), std::abs(r), 1e-9 * std::abs(r));
      // The sweep in the arc's own direction is <= 180 deg for r > 0.
      const Eigen::Vector2d a = s - c.centre, b = e - c.centre;
      double sweep = std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));  // CCW angle a -> b in (-pi, pi]
      if (dir == ArcDirection::Cw) sweep = -sweep;
      if (sweep < 0) sweep += 2 * kPi;
      if (r > 0)
        EXPECT_LE(sweep, kPi + 1e-9);
      else
        EXPECT_GE(sweep, kPi - 1e-9);
    }
  }
}

TEST(ArcCentre, SamePointAndTooSmallRadius) {
  EXPECT_EQ(arc_centre_from_radius({1, 1}, {1, 1}, 5, ArcDirection::Cw, 0.02).status, ArcStatus::SamePoint);
  // Chord 10: r = 4.99 is short by 0.01 mm: r^2 - 25 = -0.0999 < -0.02 * 4.99.
  EXPECT_EQ(arc_centre_from_radius({0, 0}, {10, 0}, 4.99, ArcDirection::Cw, 0.02).status, ArcStatus::RadiusTooSmall);
  // r = 4.999: r^2 - 25 = -0.009999 >= -0.02 * 4.999 -> accepted, centre at the midpoint.
  const ArcCentre c = arc_centre_from_radius({0, 0}, {10, 0}, 4.999, ArcDirection::Cw, 0.02);
  ASSERT_EQ(c.status, ArcStatus::Ok);
  EXPECT_TRUE(c.centre.isApprox(Eigen::Vector2d(5, 0), 1e-12));
}

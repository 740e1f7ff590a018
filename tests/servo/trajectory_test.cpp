// eq. (35) helix and the feed plans.
#include "pivot/servo/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace pivot::servo {
namespace {

TEST(Helix, DerivativesAreExactAndTheAnglesAreEq3OfTheToolAxis) {
  const HelixPath h;
  const double d = 1e-5;
  for (double l = 0.05; l < h.l_end; l += 0.37) {
    const PathPoint p = h.at(l), pp = h.at(l + d), pm = h.at(l - d);
    EXPECT_LT((p.P_l - (pp.P - pm.P) / (2 * d)).norm(), 1e-7);
    EXPECT_LT((p.P_ll - (pp.P_l - pm.P_l) / (2 * d)).norm(), 1e-7);
    EXPECT_NEAR(p.a_l, (pp.a - pm.a) / (2 * d), 1e-8);
    EXPECT_NEAR(p.a_ll, (pp.a_l - pm.a_l) / (2 * d), 1e-8);
    EXPECT_NEAR(p.c_l, (pp.c - pm.c) / (2 * d), 1e-8);
    EXPECT_NEAR(p.c_ll, (pp.c_l - pm.c_l) / (2 * d), 1e-8);
    EXPECT_NEAR(p.P_l.norm(), std::sqrt(475.0), 1e-12);
    EXPECT_NEAR(p.O.norm(), 1.0, 1e-15);
    EXPECT_NEAR(p.a, -std::asin(std::sin(l) / std::sqrt(5.0)), 1e-15);  // printed eq. (35)
    EXPECT_LT((tool_axis(p.a, p.c) - p.O).norm(), 1e-14);               // eq. (4)
  }
  EXPECT_NEAR(h.length_mm(), 273.87, 0.01);  // "about 273.87 mm" (4 pi sqrt 475 = 273.878)
}

TEST(FeedPlan, CubicPeaksAtTheGivenAccelerationAndCoversTheLength) {
  const double L = 273.87, V = 50, A = 1500;
  const FeedPlan f(L, V, A, machines::FeedProfile::Cubic, 0);
  EXPECT_NEAR(f.transition_s(), 1.5 * V / A, 1e-15);
  EXPECT_NEAR(f.duration_s(), L / V + f.transition_s(), 1e-12);
  double amax = 0, vmax = 0;
  FeedState prev = f.at(0);
  for (double t = 1e-5; t <= f.duration_s(); t += 1e-5) {
    const FeedState s = f.at(t);
    amax = std::max(amax, std::abs(s.sdd));
    vmax = std::max(vmax, s.sd);
    ASSERT_NEAR(s.s - prev.s, 0.5 * (s.sd + prev.sd) * 1e-5, 1e-9) << t;  // sd is ds/dt
    ASSERT_NEAR(s.sd - prev.sd, 0.5 * (s.sdd + prev.sdd) * 1e-5, 1e-6) << t;
    prev = s;
  }
  EXPECT_NEAR(amax, A, 1e-3);
  EXPECT_NEAR(vmax, V, 1e-9);
  EXPECT_NEAR(f.at(f.duration_s()).s, L, 1e-12);
}

TEST(FeedPlan, SCurveRespectsJerkAndAcceleration) {
  const double L = 100, V = 80, A = 1000, J = 20000;
  const FeedPlan f(L, V, A, machines::FeedProfile::SCurve, J);
  // trapezoid: ta = V/A + A/J
  EXPECT_NEAR(f.transition_s(), V / A + A / J, 1e-15);
  double amax = 0, jmax = 0;
  FeedState prev = f.at(0);
  const double dt = 1e-5;
  for (double t = dt; t <= f.duration_s(); t += dt) {
    const FeedState s = f.at(t);
    amax = std::max(amax, std::abs(s.sdd));
    jmax = std::max(jmax, std::abs(s.sdd - prev.sdd) / dt);
    ASSERT_NEAR(s.sd - prev.sd, 0.5 * (s.sdd + prev.sdd) * dt, 1e-7) << t;
    prev = s;
  }
  EXPECT_LE(amax, A * (1 + 1e-12));
  EXPECT_LE(jmax, J * (1 + 1e-6));
  EXPECT_NEAR(f.at(f.duration_s()).s, L, 1e-12);
}

TEST(FeedPlan, ShortPathLowersTheCruiseFeed) {
  const FeedPlan f(1.0, 50, 1500, machines::FeedProfile::Cubic, 0);
  // accelerate + decelerate must fit: V * 1.5 V / A = L
  EXPECT_NEAR(f.cruise_mm_per_s(), std::sqrt(1.0 * 1500 / 1.5), 1e-9);
  EXPECT_NEAR(f.at(f.duration_s()).s, 1.0, 1e-9);
}

TEST(Reference, JointReferenceIsDifferentiallyConsistent) {
  const HelixPath h;
  const FeedPlan f(h.length_mm(), 50, 1500, machines::FeedProfile::Cubic, 0);
  const AcGeometry g;
  const double d = 1e-5;
  for (double t = 0.01; t < f.duration_s(); t += 0.27) {
    const RefSample r = reference_at(h, f, g, t), rp = reference_at(h, f, g, t + d), rm = reference_at(h, f, g, t - d);
    EXPECT_LT((r.qd - (rp.q - rm.q) / (2 * d)).norm(), 1e-5);
    EXPECT_LT((r.qdd - (rp.qd - rm.qd) / (2 * d)).norm(), 1e-4);
    EXPECT_LT((tip_from_drives(g, r.q) - r.P).norm(), 1e-10);
  }
}

}  // namespace
}  // namespace pivot::servo

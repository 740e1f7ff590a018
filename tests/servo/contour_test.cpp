// Frenet identities, the closest-point search and the estimators' O(e^2)
// behaviour on synthetic offsets; the numerical check of eq. (27)-(34).
#include "pivot/servo/contour.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

namespace pivot::servo {
namespace {

const double kR = std::sqrt(250.0);  // helix radius of eq. (35)

TEST(Frenet, HelixFrameIdentities) {
  const HelixPath h;
  for (double l = 0.1; l < h.l_end; l += 0.5) {
    const PathPoint p = h.at(l);
    const Eigen::Matrix3d F = frenet_frame(p.P_l, p.P_ll);
    EXPECT_LT((F.transpose() * F - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(F.determinant(), 1.0, 1e-14);
    // principal normal points at the helix axis (horizontally)
    const Eigen::Vector3d to_axis = -Eigen::Vector3d(p.P.x(), p.P.y(), 0) / kR;
    EXPECT_LT((F.col(1) - to_axis).norm(), 1e-13);
    // binormal: constant rise R / sqrt(R^2 + h^2), h = 15
    EXPECT_NEAR(F.col(2).z(), kR / std::sqrt(475.0), 1e-14);
    // curvature R/(R^2+h^2) = |P_l x P_ll| / |P_l|^3
    EXPECT_NEAR(p.P_l.cross(p.P_ll).norm() / std::pow(p.P_l.norm(), 3), kR / 475.0, 1e-15);
  }
  // With tangential acceleration the printed normal (Pdd/|Pdd|) is not normal to t.
  const Eigen::Vector3d Pd(1, 0, 0), Pdd(0.5, 1, 0);
  EXPECT_GT(std::abs(frenet_frame(Pd, Pdd, true).col(0).dot(frenet_frame(Pd, Pdd, true).col(1))), 0.4);
  EXPECT_NEAR(frenet_frame(Pd, Pdd).col(0).dot(frenet_frame(Pd, Pdd).col(1)), 0.0, 1e-15);
}

TEST(ClosestPoint, NormalOffsetsAreFoundToBelowANanometre) {
  const HelixPath h;
  for (double l0 = 0.3; l0 < h.l_end - 0.3; l0 += 0.9) {
    const PathPoint p = h.at(l0);
    const Eigen::Matrix3d F = frenet_frame(p.P_l, p.P_ll);
    for (double delta : {1e-4, 0.01, 0.3}) {
      // any offset in the normal plane, smaller than the radius of curvature: its foot is l0
      const Eigen::Vector3d tip = p.P + delta * (0.6 * F.col(1) + 0.8 * F.col(2));
      const double l = closest_parameter(h, tip, l0 + 0.02);  // seeded off the answer
      EXPECT_NEAR(l, l0, 1e-12);
      EXPECT_NEAR((h.at(l).P - tip).norm(), delta, 1e-12);  // 1e-9 um
    }
  }
}

// A reference at cruise with a lag dl along the path and a normal offset
// eps: the estimators' errors against the true distance.
struct Synthetic {
  double basic, shifted, compensated, truth;
};
Synthetic synthetic(double scale) {
  const HelixPath h;
  const FeedPlan f(h.length_mm(), 50, 1500, machines::FeedProfile::Cubic, 0);
  const AcGeometry g;
  const double t = 2.0;
  const RefSample r = reference_at(h, f, g, t);
  const double lag_s = 0.004 * scale;  // the tool tip is where the reference was lag_s ago
  const RefSample behind = reference_at(h, f, g, t - lag_s);
  const Eigen::Matrix3d Fb = frenet_frame(behind.Pd, behind.Pdd);
  const Eigen::Vector3d tip = behind.P + 0.05 * scale * (0.8 * Fb.col(1) - 0.6 * Fb.col(2));
  EstimateInput in{&r, tip, Eigen::Vector2d(r.q(3), r.q(4))};
  const double td = tangential_delay(r, tip);
  const Estimates e = estimate(in, reference_at(h, f, g, t - td));
  const double l = closest_parameter(h, tip, r.l);
  return {e.basic, e.shifted, e.compensated, (h.at(l).P - tip).norm()};
}

TEST(Estimators, ErrorsShrinkLikeTheSquareOfTheOffset) {
  const Synthetic a = synthetic(1.0), b = synthetic(0.1);
  // basic frame: exactly second order (the lag's chord leaves the normal plane by kappa V^2 lag^2 / 2)
  const double rb = std::abs(b.basic - b.truth) / std::abs(a.basic - a.truth);
  EXPECT_GT(rb, 0.1 * 0.1 / 3);
  EXPECT_LT(rb, 0.1 * 0.1 * 3);
  // shifted and compensated: at least second order
  EXPECT_LT(std::abs(b.shifted - b.truth) / std::abs(a.shifted - a.truth), 0.1 * 0.1 * 3);
  EXPECT_LT(std::abs(b.compensated - b.truth) / std::abs(a.compensated - a.truth), 0.1 * 0.1 * 3);
  // compensated beats basic and shifted under a pure lag
  EXPECT_LT(std::abs(a.compensated - a.truth), std::abs(a.basic - a.truth));
  EXPECT_LT(std::abs(a.compensated - a.truth), std::abs(a.shifted - a.truth));
}

TEST(Orientation, Eq32HoldsOnlyWhereTheMetricIsIsotropic) {
  // eq. (32): k^2 v^T J_O^T J_O = v^T for the unit v with |J_O v| k = 1.
  for (double a : {0.0, 0.3, 0.46}) {
    const Eigen::Matrix<double, 3, 2> J = orientation_jacobian(a, 0.7);
    const Eigen::Matrix2d G = J.transpose() * J;
    EXPECT_NEAR(G(0, 0), 1.0, 1e-15);
    EXPECT_NEAR(G(1, 1), std::cos(a) * std::cos(a), 1e-15);
    EXPECT_NEAR(G(0, 1), 0.0, 1e-15);
    const Eigen::Vector2d v = Eigen::Vector2d(0.6, 0.8);
    const double k2 = 1.0 / (v.dot(G * v));
    const double defect = (k2 * v.transpose() * G - v.transpose()).norm();
    if (a == 0.0)
      EXPECT_LT(defect, 1e-15);
    else
      EXPECT_GT(defect, 0.01);
  }
}

TEST(Orientation, MetricEstimateIsSecondOrderExactAndEq34IsNotAwayFromAZero) {
  const HelixPath h;
  const double l0 = 0.9;  // a = -0.36 rad here
  const PathPoint p = h.at(l0);
  const Eigen::Vector2d v(p.a_l, p.c_l);  // reference rotary velocity direction
  const Eigen::Vector2d perp = Eigen::Vector2d(-v.y() * std::cos(p.a) * std::cos(p.a), v.x());  // G-orthogonal to v
  auto devs = [&](double s) {
    const Eigen::Vector2d eR = s * (perp.normalized() * 40e-6 + v.normalized() * 30e-6);  // ref - actual
    const Eigen::Vector2d act = Eigen::Vector2d(p.a, p.c) - eR;
    const Eigen::Vector2d truth = true_orientation_error(h, act, l0);
    return std::pair{(orientation_estimate(eR, v) - truth).norm(),
                     (orientation_estimate_metric(eR, v, p.a, p.c) - truth).norm()};
  };
  const auto [e34_1, met_1] = devs(1.0);
  const auto [e34_01, met_01] = devs(0.1);
  EXPECT_LT(met_01 / met_1, 0.03);  // O(e^2)
  EXPECT_GT(e34_01 / e34_1, 0.05);  // eq. (34): first order away from a = 0
  EXPECT_LT(met_1, e34_1);
}

}  // namespace
}  // namespace pivot::servo

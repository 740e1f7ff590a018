#pragma once
// Contour errors of the tool tip and of the tool axis (seed section 3):
// the true ones (closest point / orientation on the reference path, by
// Newton iteration on the path parameter) and the real-time estimates:
// basic Frenet frame (eq. 17-20), time-shifted frame (eq. 21-22),
// compensated frame (eq. 23-26) and the orientation estimate (eq. 27-34),
// plus a metric-corrected orientation estimate where eq. (32) fails.

#include <Eigen/Core>

#include "pivot/servo/trajectory.hpp"

namespace pivot::servo {

/// Frenet frame from reference velocity and acceleration: t = Pd/|Pd|;
/// n = the part of Pdd normal to t, normalised (eq. 17 writes Pdd/|Pdd|,
/// which is not normal to t while the feed changes: `printed_normal`
/// keeps that); b = t x n. Columns t n b.
Eigen::Matrix3d frenet_frame(const Eigen::Vector3d& Pd, const Eigen::Vector3d& Pdd, bool printed_normal = false);

/// Closest point of the path to `tip`: Newton on (P(l) - tip) . P_l(l) = 0
/// from `l_seed`, kept in [0, l_end]. Returns l*.
double closest_parameter(const HelixPath& path, const Eigen::Vector3d& tip, double l_seed);
/// Closest reference orientation to `axis` (maximum O(l) . axis) from `l_seed`.
double closest_orientation_parameter(const HelixPath& path, const Eigen::Vector3d& axis, double l_seed);

/// Every estimate at one sample (lengths mm, angles rad).
struct Estimates {
  double e_t = 0;                                             // tangential tracking error (basic frame)
  double t_d = 0;                                             // eq. (21), s
  double basic = 0;                                           // |e_n n + e_b b|, eq. (20)
  double shifted = 0;                                         // eq. (22)
  double compensated = 0;                                     // eq. (26)
  Eigen::Vector3d compensated_vec = Eigen::Vector3d::Zero();  // P-system vector of eq. (26)'s n,b part
  Eigen::Vector2d orient = Eigen::Vector2d::Zero();           // eq. (34): [eps_a, eps_c]
  Eigen::Vector2d orient_metric = Eigen::Vector2d::Zero();    // eq. (34) with the metric J_O^T J_O
};

/// Estimates for actual tip / angles against the reference sample `r`;
/// `shifted_ref` is the reference at r.t - t_d (callers evaluate it from
/// the analytic trajectory; reference_at).
struct EstimateInput {
  const RefSample* ref = nullptr;
  Eigen::Vector3d tip;  // actual tool tip (P-system)
  Eigen::Vector2d ac;   // actual a, c
};
double tangential_delay(const RefSample& ref, const Eigen::Vector3d& tip);
Estimates estimate(const EstimateInput& in, const RefSample& shifted_ref, bool printed_normal = false);

/// eq. (34): eps_R = e_R - v (v . e_R), v = unit rotary reference velocity.
Eigen::Vector2d orientation_estimate(const Eigen::Vector2d& e_R, const Eigen::Vector2d& v_ref);
/// The estimate without eq. (32)'s step: the projection orthogonal to v in
/// the metric G = J_O^T J_O of the sphere, eps_R = e_R - v (v^T G e_R) / (v^T G v).
Eigen::Vector2d orientation_estimate_metric(const Eigen::Vector2d& e_R, const Eigen::Vector2d& v_ref, double a,
                                            double c);
/// The true orientation contour error mapped to the drives, eq. (36) read
/// as eps_AC = J_O^+ (O_closest - O_actual) at the actual angles.
Eigen::Vector2d true_orientation_error(const HelixPath& path, const Eigen::Vector2d& ac, double l_seed);

}  // namespace pivot::servo

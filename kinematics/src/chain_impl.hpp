#pragma once
// Private: template definitions of the kinematic chain (link_transform,
// machine_spindle, machine_table). kinematics.cpp instantiates them for
// double; a translation unit that needs another scalar (an autodiff type
// such as ceres::Jet) includes this header and instantiates them itself.
// Only generic Eigen operations are applied to S: the model's constants
// (directions, points, location errors) are built in double and cast.

#include <cassert>
#include <cmath>

#include "pivot/kinematics/kinematics.hpp"

namespace pivot::kin::detail {

/// Exact rotation for the small rotation vector `epsilon_rad` (rad): angle
/// |epsilon| about epsilon/|epsilon|, identity for a zero vector.
inline Eigen::Matrix3d error_rotation(const Eigen::Vector3d& epsilon_rad) {
  const double angle = epsilon_rad.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, epsilon_rad / angle).toRotationMatrix();
}

/// Location-error transform E of one axis (parent frame, at the axis
/// point): rotation error_rotation(epsilon) followed by translation delta.
/// ISO 230-7 writes E as the small-angle matrix
///   [1 -ez ey dx; ez 1 -ex dy; -ey ex 1 dz; 0 0 0 1],
/// which is not orthonormal; the rotation built here from the same vector
/// is equal to it to first order in epsilon and keeps the result a rigid
/// transform (Isometry).
inline Eigen::Isometry3d error_transform(const LocationErrors& e) {
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.linear() = error_rotation(e.epsilon_rad);
  E.translation() = e.delta_mm;
  return E;
}

/// Unit direction of travel of a linear axis in the parent frame: the
/// nominal direction tilted by its squareness / parallelism errors
/// (epsilon); delta is a constant shift and is ignored.
inline Eigen::Vector3d linear_direction(const Axis& a) {
  return error_rotation(a.errors.epsilon_rad) * a.direction.normalized();
}

template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> link_transform_impl(const Axis& a, const S& q) {
  using Iso = Eigen::Transform<S, 3, Eigen::Isometry>;
  Iso T = Iso::Identity();
  if (a.type == AxisType::Linear) {
    const Eigen::Vector3d step = linear_direction(a) * a.sense;
    T.translation() = step.cast<S>() * q;
    return T;
  }
  // Rotary: Trans(p) * E * Rot(d, sense*q) * Trans(-p).
  const Eigen::Isometry3d E = error_transform(a.errors);
  const Eigen::Matrix<S, 3, 3> R =
      Eigen::AngleAxis<S>(S(a.sense) * q, a.direction.normalized().cast<S>())
          .toRotationMatrix();
  T.linear() = E.linear().cast<S>() * R;
  const Eigen::Vector3d fixed = a.point + E.translation();
  T.translation() = fixed.cast<S>() - T.linear() * a.point.cast<S>();
  return T;
}

template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> chain_product(
    const MachineModel& m, const std::vector<int>& chain,
    const Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxAxes, 1>& q) {
  assert(q.size() == m.axis_count());
  using Iso = Eigen::Transform<S, 3, Eigen::Isometry>;
  Iso T = Iso::Identity();
  for (const int i : chain) {
    assert(i >= 0 && i < m.axis_count());
    T = T * link_transform_impl<S>(m.axes[static_cast<size_t>(i)], q(i));
  }
  return T;
}

}  // namespace pivot::kin::detail

namespace pivot::kin {

template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> link_transform(const Axis& a, const S& q) {
  return detail::link_transform_impl<S>(a, q);
}

template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> machine_spindle(
    const MachineModel& m, const Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxAxes, 1>& q) {
  return detail::chain_product<S>(m, m.tool_chain, q);
}

template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> machine_table(
    const MachineModel& m, const Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxAxes, 1>& q) {
  return detail::chain_product<S>(m, m.table_chain, q);
}

}  // namespace pivot::kin

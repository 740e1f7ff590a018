#include "pivot/kinematics/pivot.hpp"

#include <Eigen/Geometry>

namespace pivot::kin {

bool table_table_rotaries(const MachineModel& m, int& first, int& second) {
  int rotaries = 0;
  for (const Axis& a : m.axes)
    if (a.type == AxisType::Rotary) ++rotaries;
  if (rotaries != 2) return false;
  for (const int i : m.tool_chain)
    if (m.axes[static_cast<size_t>(i)].type == AxisType::Rotary) return false;
  int found = 0;
  for (const int i : m.table_chain) {
    if (m.axes[static_cast<size_t>(i)].type != AxisType::Rotary) continue;
    (found == 0 ? first : second) = i;
    ++found;
  }
  return found == 2;
}

std::optional<SinglePivot> single_point_pivot(const MachineModel& m) {
  int rot[2] = {-1, -1};
  int n = 0;
  for (const int i : m.table_chain)
    if (m.axes[static_cast<size_t>(i)].type == AxisType::Rotary && n < 2) rot[n++] = i;
  if (n == 0) return std::nullopt;
  if (n == 1) return SinglePivot{m.axes[static_cast<size_t>(rot[0])].point, 0.0};
  const Axis& a1 = m.axes[static_cast<size_t>(rot[0])];
  const Axis& a2 = m.axes[static_cast<size_t>(rot[1])];
  const Eigen::Vector3d d1 = a1.direction.normalized(), d2 = a2.direction.normalized();
  const double b = d1.dot(d2), den = 1.0 - b * b;
  if (den < 1e-12) return std::nullopt;
  // Closest points of line 2 (p2 + s d2) and line 1 (p1 + t d1).
  const Eigen::Vector3d w = a2.point - a1.point;
  const double s = (b * d1.dot(w) - d2.dot(w)) / den;
  const Eigen::Vector3d on2 = a2.point + s * d2;
  const Eigen::Vector3d on1 = a1.point + d1 * d1.dot(on2 - a1.point);
  return SinglePivot{on2, (on2 - on1).norm()};
}

MachineModel pivot_model(const MachineModel& m, const Eigen::Vector3d& pivot) {
  MachineModel p = m.without_errors();
  for (const int i : p.table_chain)
    if (p.axes[static_cast<size_t>(i)].type == AxisType::Rotary) p.axes[static_cast<size_t>(i)].point = pivot;
  return p;
}

}  // namespace pivot::kin

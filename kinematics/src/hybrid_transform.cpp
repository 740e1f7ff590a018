// The hybrid machine's kinematic transformation (hybrid_transform.hpp).
#include "pivot/kinematics/hybrid_transform.hpp"

#include <cmath>
#include <limits>

namespace pivot::kin::hybrid {

using Vec3 = Eigen::Vector3d;

TransformResult transform(const HybridModel& control, const HybridModel& geometry, const Vec3& point, double A,
                          double C, const HybridJoints& seed) {
  TransformResult out;
  out.ik = inverse(control, point, A, C, seed);
  out.status = out.ik.status;
  if (out.status != HybridStatus::Ok) return out;
  out.fk = forward_unchecked(geometry, out.ik.q, out.ik.passive);
  if (out.fk.status != HybridStatus::Ok) out.status = out.fk.status;
  return out;
}

TransformResult transform(const Transform& t, const Vec3& point, double A, double C, const HybridJoints& seed) {
  return transform(t.control, t.geometry, point, A, C, seed);
}

namespace {
ToolPose tool_pose(const HybridModel& control, const HybridModel& geometry, const Joints& q, double tool_length_mm) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  if (q.size() != kCartesianAxes) return ToolPose{Vec3::Constant(nan), Vec3::Constant(nan)};
  const TransformResult r = transform(control, geometry, q.head<3>(), q(3), q(4), control.home);
  if (r.status != HybridStatus::Ok) return ToolPose{Vec3::Constant(nan), Vec3::Constant(nan)};
  return ToolPose{r.fk.tip + tool_length_mm * r.fk.axis, -r.fk.axis};
}

// The Cartesian joints of a placement solved on the model with the tool length.
TipPlacement finish_placement(const HybridModel& m, const HybridIk& ik, const Vec3& tip, double tool_length_mm) {
  TipPlacement out;
  out.ik = ik;
  out.status = ik.status;
  if (out.status != HybridStatus::Ok) return out;
  const HybridFk f = forward_unchecked(m, ik.q, ik.passive);
  if (f.status != HybridStatus::Ok) {
    out.status = f.status;
    return out;
  }
  out.cartesian.resize(kCartesianAxes);
  out.cartesian << tip - tool_length_mm * f.axis, ik.q(3), ik.q(4);
  return out;
}
}  // namespace

ToolPose tool_pose(const Transform& t, const Joints& q, double tool_length_mm) {
  return tool_pose(t.control, t.geometry, q, tool_length_mm);
}

ToolPose tool_pose(const HybridModel& m, const Joints& q, double tool_length_mm) {
  return tool_pose(m, m, q, tool_length_mm);
}

HybridModel with_tool_length(const HybridModel& m, double tool_length_mm) {
  HybridModel t = m;
  t.p(kZa) -= tool_length_mm;
  return t;
}

TipPlacement place_tip(const HybridModel& m, const Vec3& tip, double A, double C, double tool_length_mm,
                       const HybridJoints& seed) {
  const HybridIk ik = inverse(with_tool_length(m, tool_length_mm), tip, A, C, seed);
  return finish_placement(m, ik, tip, tool_length_mm);
}

TipPlacement place_tip_axis(const HybridModel& m, const Vec3& tip, const Vec3& axis_to_holder, double tool_length_mm,
                            const HybridJoints& seed) {
  const HybridIk ik = inverse_axis(with_tool_length(m, tool_length_mm), tip, -axis_to_holder, seed);
  return finish_placement(m, ik, tip, tool_length_mm);
}

HybridIk drives(const HybridModel& m, const Joints& q, const HybridJoints& seed) {
  if (q.size() != kCartesianAxes) return HybridIk{};
  return inverse(m, q.head<3>(), q(3), q(4), seed);
}

MachineModel cartesian_model(const std::string& name, const HybridModel& control) {
  MachineModel m;
  m.name = name;
  m.kind = MachineKind::HeadHead;
  const HybridFk h = forward(control, control.home);
  const char* names[] = {"X", "Y", "Z", "A", "C"};
  for (int i = 0; i < kCartesianAxes; ++i) {
    Axis a;
    a.name = names[i];
    a.type = i < 3 ? AxisType::Linear : AxisType::Rotary;
    a.direction = i == 3 ? Vec3::UnitX() : i == 4 ? Vec3::UnitZ() : Vec3::Unit(i);
    if (i < 3) a.home = h.status == HybridStatus::Ok ? h.tip(i) : 0.0;
    if (i == 3) {
      a.min = control.limits.a_min_rad;
      a.max = control.limits.a_max_rad;
    } else if (i == 4) {
      a.min = control.limits.c_min_rad;
      a.max = control.limits.c_max_rad;
    }
    if (i >= 3) a.rapid_per_s = 90.0 * M_PI / 180.0;
    m.axes.push_back(a);
  }
  m.tool_chain = {0, 1, 2, 4, 3};
  return m;
}

}  // namespace pivot::kin::hybrid

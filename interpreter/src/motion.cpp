#include "pivot/interp/motion.hpp"

#include <algorithm>
#include <cmath>

#include "pivot/kinematics/kinematics.hpp"

namespace pivot::interp {

const char* motion_kind_name(MotionKind k) {
  switch (k) {
    case MotionKind::Rapid:
      return "G00";
    case MotionKind::Linear:
      return "G01";
    case MotionKind::ArcCw:
      return "G02";
    case MotionKind::ArcCcw:
      return "G03";
    case MotionKind::Dwell:
      return "G04";
  }
  return "?";
}

Eigen::Vector3d fixture_origin(const Motion& m, const kin::Joints& q) {
  const Eigen::Isometry3d T_ref = kin::machine_table<double>(*m.belief, m.fixture_ref);
  const Eigen::Isometry3d T_now = kin::machine_table<double>(*m.belief, q);
  return T_now * (T_ref.inverse() * m.fixture_point);
}

void interpolate(const Motion& m, double u, kin::Joints& q) {
  q = m.start + u * (m.end - m.start);
  if (u >= 1.0) {
    q = m.end;
    return;
  }
  switch (m.path) {
    case PathMode::Joint:
      break;
    case PathMode::TipLinear: {
      const Eigen::Vector3d tip = m.tip_start + u * (m.tip_end - m.tip_start);
      kin::place_tip(*m.belief, tip, m.tool_length_mm, q);
      return;
    }
    case PathMode::TipArc: {
      const double a = m.start_angle + u * m.sweep;
      const double r = m.radius_start + u * (m.radius_end - m.radius_start);
      const Eigen::Vector3d tip =
          m.arc_center + r * (std::cos(a) * m.arc_e1 + std::sin(a) * m.arc_e2) + (u * m.rise) * m.arc_e3;
      kin::place_tip(*m.belief, tip, m.tool_length_mm, q);
      return;
    }
    case PathMode::MachineLinear: {
      const Eigen::Vector3d p = m.prog_start + u * (m.prog_end - m.prog_start) + m.fixture_point;
      const Eigen::Vector3d tip_table = kin::machine_table<double>(*m.belief, q).inverse() * p;
      kin::place_tip(*m.belief, tip_table, m.tool_length_mm, q);
      return;
    }
    case PathMode::FixtureOffset: {
      const Eigen::Vector3d p = m.prog_start + u * (m.prog_end - m.prog_start) + fixture_origin(m, q);
      const Eigen::Vector3d tip_table = kin::machine_table<double>(*m.belief, q).inverse() * p;
      kin::place_tip(*m.belief, tip_table, m.tool_length_mm, q);
      return;
    }
  }
  if ((m.kind == MotionKind::ArcCw || m.kind == MotionKind::ArcCcw) && m.plane_a >= 0 && m.path == PathMode::Joint) {
    double ang = m.start_angle + u * m.sweep;
    double r = m.radius_start + u * (m.radius_end - m.radius_start);
    if (u >= 1.0) {
      q(m.plane_a) = m.end(m.plane_a);
      q(m.plane_b) = m.end(m.plane_b);
    } else {
      q(m.plane_a) = m.center_a + r * std::cos(ang);
      q(m.plane_b) = m.center_b + r * std::sin(ang);
    }
  }
}

int subdivisions(const Motion& m, const kin::MachineModel& model, double step_mm, double step_rad) {
  if (m.kind == MotionKind::Dwell) return 1;
  double lin2 = 0.0, rot = 0.0;
  for (int i = 0; i < model.axis_count(); ++i) {
    double d = m.end(i) - m.start(i);
    if (model.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) {
      rot = std::max(rot, std::abs(d));
    } else if (i != m.plane_a && i != m.plane_b) {
      lin2 += d * d;
    }
  }
  double lin = std::sqrt(lin2);
  if (m.path == PathMode::TipLinear || m.path == PathMode::FixtureOffset || m.path == PathMode::MachineLinear) {
    lin =
        std::max(lin, (m.path == PathMode::TipLinear ? (m.tip_end - m.tip_start) : (m.prog_end - m.prog_start)).norm());
  } else if (m.path == PathMode::TipArc) {
    lin = std::hypot(std::max(m.radius_start, m.radius_end) * std::abs(m.sweep), m.rise);
  } else if (m.plane_a >= 0) {
    double r = std::max(m.radius_start, m.radius_end);
    lin = std::hypot(lin, r * std::abs(m.sweep));
  } else {
    // plane axes were skipped only for arcs; a line has plane_a = -1
  }
  double n = 1.0;
  if (step_mm > 0) n = std::max(n, std::ceil(lin / step_mm - 1e-9));
  if (step_rad > 0) n = std::max(n, std::ceil(rot / step_rad - 1e-9));
  return static_cast<int>(std::min(n, 1e7));
}

}  // namespace pivot::interp

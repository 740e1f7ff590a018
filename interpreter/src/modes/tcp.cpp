// Mode RTCP: tool centre point control G43.4 (type 1) / G43.5 (type 2).

#include "../controller_impl.hpp"

namespace pivot::interp {

bool Controller::Impl::plan_tcp(BlockPlan& p, const ResolvedWord* const* axis_word, const ResolvedWord* iw,
                                const ResolvedWord* jw, const ResolvedWord* kw, int column) {
  ModalState& m = p.modal;
  const kin::MachineModel& bel = p1970x();
  if (m.motion == g::kG02 || m.motion == g::kG03)
    return alarm(column, alarm::kImproperGCode, "G02/G03 under G43.4/G43.5 is not simulated");
  Eigen::Vector3d prog = m.prog_tip;
  const bool inc = m.distance == g::kG91;
  kin::Joints target = p.q;
  bool rotary_words = false;
  for (int i = 0; i < machine.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    const double v = axis_value(i, *axis_word[i], m);
    if (i == ax || i == ay || i == az) {
      int k = i == ax ? 0 : i == ay ? 1 : 2;
      prog(k) = inc ? prog(k) + v : v;
    } else if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) {
      rotary_words = true;
      target(i) = inc ? p.q(i) + v : to_machine(i, v, m, p.frame);
    }
  }
  const Eigen::Vector3d tip_end = m.tcp_origin + prog;
  if (m.tcp == g::kG43_5) {
    if (rotary_words)
      return alarm(column, alarm::kFiveAxisConflict,
                   "G43.5 (type 2) takes the tool axis as I J K, not rotary axis words");
    if (iw || jw || kw) {
      Eigen::Vector3d v(iw ? iw->value : 0.0, jw ? jw->value : 0.0, kw ? kw->value : 0.0);
      if (v.norm() < 1e-12) return alarm(column, alarm::kFiveAxisConflict, "I J K is the zero vector");
      m.tool_vector = v.normalized();
    }
    kin::IkResult r = kin::inverse(bel, tip_end, m.tool_vector, m.tcp_length_mm, p.q);
    if (r.status == kin::IkStatus::Unreachable)
      return alarm(column, alarm::kUnreachable, "the tool axis I J K cannot be reached by this machine's rotary axes");
    for (int i = 0; i < machine.axis_count(); ++i)
      if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) target(i) = r.q(i);
  }
  const bool wkp = five.params->bit(19696, 5);
  // WKP = 1: X Y Z are the tip after the table has turned, in the
  // non-rotating work frame (machine-parallel, origin at the work offset).
  const Eigen::Vector3d tip_end_table =
      wkp ? Eigen::Vector3d(kin::machine_table<double>(bel, target).inverse() * tip_end) : tip_end;
  if (kin::place_tip(bel, tip_end_table, m.tcp_length_mm, target) > 1e-6)
    return alarm(column, alarm::kUnreachable, "the tool tip cannot be placed there with these rotary angles");
  const Eigen::Vector3d tip_start = kin::tool_pose(bel, p.q, m.tcp_length_mm).tip;
  if (!finish_tip_motion(p, m.motion == g::kG00 ? MotionKind::Rapid : MotionKind::Linear, target, tip_start,
                         tip_end_table, wkp ? PathMode::MachineLinear : PathMode::TipLinear, column))
    return false;
  if (wkp) {
    Motion& mo = p.motions[static_cast<size_t>(p.motion_count - 1)];
    mo.prog_start = m.prog_tip;
    mo.prog_end = prog;
    mo.fixture_point = m.tcp_origin;
    if (mo.kind != MotionKind::Rapid) {
      const double rot_deg = max_rotary_travel_deg(mo);
      double d = (prog - m.prog_tip).norm();
      mo.duration_s = (d > 1e-9 ? d : rot_deg) / mo.feed_mm_per_min * 60.0;
    }
  }
  m.prog_tip = prog;
  check_mode_mix(m, column);
  return true;
}

}  // namespace pivot::interp

// Mode RTCP: tool centre point control G43.4 (type 1) / G43.5 (type 2).
// Belief: the P1970x page. Programmed point: the tip in the programming
// frame (origin five_axis::Tcp::origin in the table frame; with No.
// 19696#5 WKP = 1 the frame does not turn with the table). Refuses work
// coordinate changes, G68 / G68.2 / G69, G54.2, G52, G92, G10, G28 and
// G53.1 / G53.6 while on (PS5421). On a hybrid machine the tip and the
// G43.5 tool axis go through its transformation (modes/hybrid.cpp).

#include "../controller_impl.hpp"

namespace pivot::interp {

five_axis::Tcp Controller::Impl::start_tcp(const BlockPlan& p, int code, const ModalState& m) const {
  five_axis::Tcp t;
  t.code = code;
  t.length_mm = tcp_length(m);
  t.origin = work_origin(m, p.frame);
  const kin::ToolPose tp = tip_pose(p1970x(), p.q, t.length_mm);
  t.prog_tip = tp.tip - t.origin;
  if (five.params->bit(19696, 5) && !hybrid())  // WKP = 1: the work frame does not turn with the table
    t.prog_tip = kin::machine_table<double>(p1970x(), p.q) * tp.tip - t.origin;
  t.tool_vector = tp.axis;
  return t;
}

const char* Controller::Impl::refused_code(const five_axis::Tcp&, const Decoded& d, int& column) const {
  // Codes a conservative TCP control refuses while G43.4/G43.5 is on [U];
  // the last one in this order is reported.
  const char* what = nullptr;
  if (d.group_code[14] >= 0) column = d.group_col[14], what = "a work coordinate change";
  if (d.group_code[16] >= 0) column = d.group_col[16], what = "G68 / G68.2 / G69";
  if (d.group_code[23] >= 0) column = d.group_col[23], what = "G54.2";
  switch (d.g0) {
    case g::kG52:
      column = d.g0_col, what = "G52";
      break;
    case g::kG92:
      column = d.g0_col, what = "G92";
      break;
    case g::kG10:
      column = d.g0_col, what = "G10";
      break;
    case g::kG28:
    case g::kG30:
      column = d.g0_col, what = d.g0 == g::kG28 ? "G28" : "G30";
      break;
    case g::kG53_1:
    case g::kG53_6:
      column = d.g0_col, what = "G53.1 / G53.6";
      break;
    default:
      break;
  }
  return what;
}

bool Controller::Impl::plan_in_mode(BlockPlan& p, five_axis::Tcp& t, const ModeWords& w) {
  ModalState& m = p.modal;
  const kin::MachineModel& bel = p1970x();
  if (m.motion == g::kG02 || m.motion == g::kG03)
    return alarm(w.column, alarm::kImproperGCode, "G02/G03 under G43.4/G43.5 is not simulated");
  Eigen::Vector3d prog = t.prog_tip;
  kin::Joints target = p.q;
  const bool rotary_words = tip_words(p, w.axis_word, prog, target);
  const Eigen::Vector3d tip_end = t.origin + prog;
  if (t.code == g::kG43_5) {
    if (rotary_words)
      return alarm(w.column, alarm::kFiveAxisConflict,
                   "G43.5 (type 2) takes the tool axis as I J K, not rotary axis words");
    if (w.i || w.j || w.k) {
      Eigen::Vector3d v(w.i ? w.i->value : 0.0, w.j ? w.j->value : 0.0, w.k ? w.k->value : 0.0);
      if (v.norm() < 1e-12) return alarm(w.column, alarm::kFiveAxisConflict, "I J K is the zero vector");
      t.tool_vector = v.normalized();
    }
  }
  const MotionKind kind = m.motion == g::kG00 ? MotionKind::Rapid : MotionKind::Linear;
  if (hybrid()) {  // the tip through the transformation; G43.5: A, C by the wrist's inverse (modes/hybrid.cpp)
    const Eigen::Vector3d tip_start = tip_pose(bel, p.q, t.length_mm).tip;
    if (!hybrid_place(tip_end, t.length_mm, t.code == g::kG43_5 ? &t.tool_vector : nullptr, target, w.column) ||
        !finish_tip_motion(p, kind, target, (tip_end - tip_start).norm(), path::TipLinear{tip_start, tip_end},
                           w.column))
      return false;
    t.prog_tip = prog;
    return true;
  }
  if (t.code == g::kG43_5) {
    kin::IkResult r = kin::inverse(bel, tip_end, t.tool_vector, t.length_mm, p.q);
    if (r.status == kin::IkStatus::Unreachable)
      return alarm(w.column, alarm::kUnreachable,
                   "the tool axis I J K cannot be reached by this machine's rotary axes");
    for (int i = 0; i < machine.axis_count(); ++i)
      if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) target(i) = r.q(i);
  }
  const bool wkp = five.params->bit(19696, 5);
  // WKP = 1: X Y Z are the tip after the table has turned, in the
  // non-rotating work frame (machine-parallel, origin at the work offset).
  const Eigen::Vector3d tip_end_table =
      wkp ? Eigen::Vector3d(kin::machine_table<double>(bel, target).inverse() * tip_end) : tip_end;
  if (kin::place_tip(bel, tip_end_table, t.length_mm, target) > 1e-6)
    return alarm(w.column, alarm::kUnreachable, "the tool tip cannot be placed there with these rotary angles");
  const Eigen::Vector3d tip_start = kin::tool_pose(bel, p.q, t.length_mm).tip;
  const bool ok = wkp ? finish_tip_motion(p, kind, target, (prog - t.prog_tip).norm(),
                                          path::MachineLinear{t.prog_tip, prog, t.origin}, w.column)
                      : finish_tip_motion(p, kind, target, (tip_end_table - tip_start).norm(),
                                          path::TipLinear{tip_start, tip_end_table}, w.column);
  if (!ok) return false;
  t.prog_tip = prog;
  check_mode_mix(m, w.column);
  return true;
}

}  // namespace pivot::interp

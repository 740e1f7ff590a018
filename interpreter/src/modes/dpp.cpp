// Mode DPP (and the G54 pivot RTDFO shares): the CAM system computes the
// joints; the control's belief is the nominal machine with every table
// rotary line through the active work offset point (SCIENCE.md eq. 10,
// kin::pivot_model). Also the one check that a program which mixes a
// G54-pivot mode with a P1970x mode (RTCP, TW) sees the same pivot in both.

#include "../controller_impl.hpp"

namespace pivot::interp {

void Controller::Impl::refresh_g54_model(const ModalState& m) {
  const Eigen::Vector3d p = active_pivot(m);
  if (p == five.g54_point) return;
  five.g54_point = p;
  before_belief_change();  // motions passed so far refer to the model rewritten here
  five.g54_model = kin::pivot_model(machine, p);
  five.g54_pose = kin::PoseCache(five.g54_model);
}

void Controller::Impl::note_dpp_motion(const BlockPlan& p, const kin::Joints& target, int column) {
  // A DPP five-axis move: the linear axes position the tool with the table
  // turned, so the G54 pivot is in use (a rotary-only indexing move is not);
  // checked only until the first one is seen.
  if (five.used_g54_mode || !has_table_rotaries()) return;
  if (kin::traits(programming_mode(p.modal)).belief == kin::BeliefModel::P1970x) return;
  bool linear_moves = false;
  for (int i = 0; i < machine.axis_count() && !linear_moves; ++i)
    linear_moves =
        machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Linear && std::abs(target(i) - p.q(i)) > 1e-9;
  if (!linear_moves) return;
  for (int i : machine.table_chain)
    if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary && std::abs(target(i)) > 1e-12) {
      five.used_g54_mode = true;
      check_mode_mix(p.modal, column);
      return;
    }
}

void Controller::Impl::check_mode_mix(const ModalState& m, int column) {
  if (five.warned_mismatch || !five.used_g54_mode || !five.used_p1970x_mode) return;
  five.warned_mismatch = true;
  // The single point the P1970x page implies both table rotary lines pass
  // through (eq. 10, defined once in kinematics).
  const std::optional<kin::SinglePivot> pv = kin::single_point_pivot(p1970x());
  if (!pv) return;  // no table rotary, or parallel lines: no single pivot to compare
  const Eigen::Vector3d d = active_pivot(m) - pv->point;
  if (d.norm() <= options.pivot_mismatch_tol_mm) return;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "G54-pivot and P1970x modes on one machine, but the stored pivots differ: %s - P1970x = "
                "(%.1f, %.1f, %.1f) um (tolerance %.1f um; pivot params check-pivots)",
                offsets::Store::work_name(m.work_index).c_str(), d.x() * 1000, d.y() * 1000, d.z() * 1000,
                options.pivot_mismatch_tol_mm * 1000);
  warn(column, buf);
}

}  // namespace pivot::interp

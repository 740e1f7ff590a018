// Five-axis modes, shared: a tool-tip motion (TCP, TW, G53.1/G53.6).

#include "../controller_impl.hpp"

namespace pivot::interp {

// ------------------------------------------------------------------------
// Five-axis modes

bool Controller::Impl::finish_tip_motion(BlockPlan& p, MotionKind kind, const kin::Joints& target,
                                         const Eigen::Vector3d& tip_start, const Eigen::Vector3d& tip_end,
                                         PathMode path, int column) {
  if (!check_limits(target, column)) return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count)];
  fill_motion(mo, kind, p.q, target, p);
  mo.path = path;
  mo.tip_start = tip_start;
  mo.tip_end = tip_end;
  double rot_deg = 0.0;
  for (int i = 0; i < target.size(); ++i)
    if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
      rot_deg = std::max(rot_deg, std::abs(target(i) - p.q(i)) / kDeg);
  double dist = (tip_end - tip_start).norm();
  if (kind == MotionKind::Rapid) {
    mo.duration_s = rapid_time(p.q, target);
  } else {
    double f = p.modal.feed_mode == g::kG95 ? p.modal.feed * p.modal.spindle_rpm : p.modal.feed;
    if (f <= 0) return alarm(column, alarm::kNoFeedrate, "cutting feed is zero: program F before G01");
    // TCP: F is the tool-tip feed in the workpiece; a rotary-only move runs
    // its degrees at F (No. 19696#6 RFC = 1 behaviour).
    mo.feed_mm_per_min = f;
    mo.duration_s = (dist > 1e-9 ? dist : rot_deg) / f * 60.0;
  }
  p.q = target;
  ++p.motion_count;
  return true;
}

}  // namespace pivot::interp

// Five-axis modes, shared: the modes' mutual exclusion (the one place), the
// axis words of a tool-tip mode and a tool-tip motion (TCP, TW, G54.2,
// G53.1 / G53.6).

#include "../controller_impl.hpp"

namespace pivot::interp {

const char* five_axis::start_conflict(const Mode& active, kin::ProgrammingMode want) {
  using PM = kin::ProgrammingMode;
  const PM on = kind(active);
  if (on == PM::Dpp || on == want || want == PM::Dpp) return nullptr;
  switch (want) {
    case PM::Rtcp:
      return on == PM::Tw ? "G43.4/G43.5 cannot start while a tilted working plane (G68.2) is on"
                          : "G43.4/G43.5 cannot start while G54.2 is on; cancel it with G54.2 P0";
    case PM::Rtdfo:
      return on == PM::Tw ? "G54.2 cannot be used while G68.2 is on"
                          : "G54.2 cannot be used while G43.4/G43.5 is on; cancel it with G49";
    case PM::Tw:
      return on == PM::Rtcp ? "G68.2 cannot start while G43.4/G43.5 is on" : "G68.2 cannot start while G54.2 is on";
    case PM::Dpp:
      break;
  }
  return nullptr;
}

bool Controller::Impl::tip_words(const BlockPlan& p, const ResolvedWord* const* axis_word, Eigen::Vector3d& prog,
                                 kin::Joints& target) const {
  const ModalState& m = p.modal;
  const bool inc = m.distance == g::kG91;
  bool rotary = false;
  for (int i = 0; i < machine.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    const double v = axis_value(i, *axis_word[i], m);
    if (i == ax || i == ay || i == az) {
      const int k = i == ax ? 0 : i == ay ? 1 : 2;
      prog(k) = inc ? prog(k) + v : v;
    } else {
      rotary = rotary || machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary;
      target(i) = inc ? p.q(i) + v : to_machine(i, v, m, p.frame);
    }
  }
  return rotary;
}

bool Controller::Impl::finish_tip_motion(BlockPlan& p, MotionKind kind, const kin::Joints& target, double tip_dist,
                                         Path path, int column) {
  if (!check_limits(target, column)) return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count)];
  fill_motion(mo, kind, p.q, target, p);
  mo.path = std::move(path);
  if (!check_path_limits(mo, column)) return false;  // stored stroke check along the path, not only its ends
  if (kind == MotionKind::Rapid) {
    mo.duration_s = rapid_time(p.q, target);
  } else {
    double f = p.modal.feed_mode == g::kG95 ? p.modal.feed * p.modal.spindle_rpm : p.modal.feed;
    if (f <= 0) return alarm(column, alarm::kNoFeedrate, "cutting feed is zero: program F before G01");
    // TCP: F is the tool-tip feed in the workpiece; a rotary-only move runs
    // its degrees at F (No. 19696#6 RFC = 1 behaviour).
    mo.feed_mm_per_min = f;
    mo.duration_s = (tip_dist > 1e-9 ? tip_dist : max_rotary_travel_deg(mo)) / f * 60.0;
  }
  if (!check_workspace(mo, column)) return false;  // a hybrid machine: the legs (modes/hybrid.cpp)
  p.q = target;
  ++p.motion_count;
  return true;
}

}  // namespace pivot::interp

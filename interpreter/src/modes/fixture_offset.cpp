// Mode RTDFO: rotary table dynamic fixture offset G54.2.

#include "../controller_impl.hpp"

namespace pivot::interp {

bool Controller::Impl::plan_fixture(BlockPlan& p, const ResolvedWord* const* axis_word, int column) {
  ModalState& m = p.modal;
  if (m.motion == g::kG02 || m.motion == g::kG03)
    return alarm(column, alarm::kImproperGCode, "G02/G03 under G54.2 is not simulated");
  const bool inc = m.distance == g::kG91;
  Eigen::Vector3d prog = m.prog_tip;
  kin::Joints target = p.q;
  for (int i = 0; i < machine.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    const double v = axis_value(i, *axis_word[i], m);
    if (i == ax || i == ay || i == az) {
      int k = i == ax ? 0 : i == ay ? 1 : 2;
      prog(k) = inc ? prog(k) + v : v;
    } else {
      target(i) = inc ? p.q(i) + v : to_machine(i, v, m, p.frame);
    }
  }
  const double L = length_for(m);
  Motion probe;
  fill_motion(probe, MotionKind::Rapid, p.q, p.q, p);
  probe.belief = &five.g54_model;
  const offsets::AxisValues& fx = store.work(offsets::fixture(m.fixture));
  probe.fixture_ref = kin::Joints::Zero(machine.axis_count());
  for (int i = 0; i < machine.axis_count(); ++i)
    if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
      probe.fixture_ref(i) = fx[static_cast<size_t>(i)];
  probe.fixture_point =
      active_pivot(m) + xyz(kin::Joints(Eigen::Map<const Eigen::VectorXd>(fx.data(), machine.axis_count())));
  const Eigen::Vector3d tip_machine_end = prog + fixture_origin(probe, target);
  const Eigen::Vector3d tip_end = kin::machine_table<double>(five.g54_model, target).inverse() * tip_machine_end;
  if (kin::place_tip(five.g54_model, tip_end, L, target) > 1e-6)
    return alarm(column, alarm::kUnreachable, "the tool tip cannot be placed there");
  const Eigen::Vector3d tip_start = kin::tool_pose(five.g54_model, p.q, L).tip;
  if (!finish_tip_motion(p, m.motion == g::kG00 ? MotionKind::Rapid : MotionKind::Linear, target, tip_start, tip_end,
                         PathMode::FixtureOffset, column))
    return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count - 1)];
  mo.prog_start = m.prog_tip;
  mo.prog_end = prog;
  mo.fixture_point = probe.fixture_point;
  mo.fixture_ref = probe.fixture_ref;
  if (mo.kind != MotionKind::Rapid) {
    const double rot_deg = max_rotary_travel_deg(mo);
    double d = (prog - m.prog_tip).norm();
    mo.duration_s = std::sqrt(d * d + rot_deg * rot_deg) / mo.feed_mm_per_min * 60.0;
  }
  m.prog_tip = prog;
  check_mode_mix(m, column);
  return true;
}

}  // namespace pivot::interp

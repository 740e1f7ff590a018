// Motion planning: the target of G00/G01/G02/G03 in machine axes, arcs, soft
// limits, feed and time; commit() applies a BlockPlan.

#include "controller_impl.hpp"

#include <array>

namespace pivot::interp {

// The alarm of check_limits() for a q outside the stroke (within_stroke()
// inline is the check): the first axis beyond its limit.
bool Controller::Impl::stroke_alarm(const kin::Joints& q, int column, const std::string& where) {
  for (int i = 0; i < q.size(); ++i) {
    const kin::Axis& a = machine.axes[static_cast<size_t>(i)];
    if (a.continuous) continue;
    bool rot = a.type == kin::AxisType::Rotary;
    double s = rot ? 1.0 / kDeg : 1.0;
    const char* unit = rot ? " deg" : " mm";
    if (q(i) > a.max + 1e-9)
      return alarm(column, alarm::kOvertravelPlus,
                   "+ overtravel: " + a.name + " " + std::to_string(q(i) * s) + unit + " beyond limit " +
                       std::to_string(a.max * s) + unit + where + newcomer_hint(!rot));
    if (q(i) < a.min - 1e-9)
      return alarm(column, alarm::kOvertravelMinus,
                   "- overtravel: " + a.name + " " + std::to_string(q(i) * s) + unit + " beyond limit " +
                       std::to_string(a.min * s) + unit + where + newcomer_hint(!rot));
  }
  return true;
}

// Stored stroke check 1 along an arc in the machine plane: besides its end
// points (check_limits of the target), an arc reaches the extreme of each
// plane axis where its angle passes 0, 90, 180 or 270 degrees. The radius
// there is the interpolated one (linear in the angle, as interpolate()
// moves a spiral), so the check is exact for circles; for a spiral the
// per-axis extreme lies within (re - rs)^2 / r of that point (below 1e-6 mm
// for the 0.02 mm arc tolerance). The other axes move linearly, so their end
// points bound them. No sampling.
bool Controller::Impl::check_arc_limits(const kin::Joints& target, int pa, int pb, double ca, double cb, double rs,
                                        double re, double a0, double sweep, int column) {
  kin::Joints q = target;
  for (int k = 0; k < 4; ++k) {
    const double phi = k * (kPi / 2);
    // First crossing of phi (mod 2 pi) after a0 in the direction of the sweep.
    double d = std::fmod(sweep > 0 ? phi - a0 : a0 - phi, 2 * kPi);
    if (d < 0) d += 2 * kPi;
    for (; d < std::abs(sweep); d += 2 * kPi) {
      const double theta = sweep > 0 ? a0 + d : a0 - d;
      const double r = rs + (re - rs) * (d / std::abs(sweep));
      q(pa) = ca + r * std::cos(theta);
      q(pb) = cb + r * std::sin(theta);
      if (!within_stroke(q) && !check_limits(q, column, " (on the arc, at " + std::to_string(k * 90) + " deg)"))
        return false;
    }
  }
  return true;
}

// Stored stroke check 1 along a tool-tip path (G43.4 / G43.5 lines, G68.2
// arcs, G53.6, G54.2): the linear axes are solved point by point, so their
// path is not straight and its extremes can lie between end points that are
// inside. The axes are evaluated with interpolate(), the interpolation the
// trace and the virtual machine follow, at kPathCheckStepMm of tip travel
// and kPathCheckStepDeg of rotary travel (at most kPathCheckSamples
// intervals); then around the largest and the smallest interior sample of
// each axis the extreme is found by golden-section search over the two
// neighbouring intervals. A path whose axis has one extreme per interval is
// so checked at its extreme (to 1e-10 of the motion), not at a sample near it.
bool Controller::Impl::check_path_limits(const Motion& mo, int column) {
  if (std::holds_alternative<path::Joint>(mo.path) || std::holds_alternative<path::Arc>(mo.path))
    return true;  // end points (check_limits) and arc extremes (check_arc_limits) bound these exactly
  constexpr double kPathCheckStepMm = 1.0, kPathCheckStepDeg = 1.0;
  constexpr int kPathCheckSamples = 4096;
  const int n = std::min(kPathCheckSamples, subdivisions(mo, machine, kPathCheckStepMm, kPathCheckStepDeg * kDeg));
  const int axes = machine.axis_count();
  kin::Joints q = mo.start;
  std::array<double, 8> hi, lo;
  std::array<int, 8> hi_at{}, lo_at{};
  hi.fill(-std::numeric_limits<double>::infinity());
  lo.fill(std::numeric_limits<double>::infinity());
  for (int k = 0; k <= n; ++k) {
    interpolate(mo, static_cast<double>(k) / n, q);
    for (int i = 0; i < axes; ++i) {
      if (q(i) > hi[static_cast<size_t>(i)]) hi[static_cast<size_t>(i)] = q(i), hi_at[static_cast<size_t>(i)] = k;
      if (q(i) < lo[static_cast<size_t>(i)]) lo[static_cast<size_t>(i)] = q(i), lo_at[static_cast<size_t>(i)] = k;
    }
  }
  // Golden-section search for the extreme of axis i (sign +1: maximum) in [a, b].
  auto extreme = [&](int i, double sign, double a, double b) {
    constexpr double kInvPhi = 0.6180339887498949;
    auto f = [&](double u) {
      interpolate(mo, u, q);
      return sign * q(i);
    };
    double x1 = b - kInvPhi * (b - a), x2 = a + kInvPhi * (b - a);
    double f1 = f(x1), f2 = f(x2);
    for (int it = 0; it < 60 && b - a > 1e-10; ++it) {
      if (f1 > f2) {
        b = x2, x2 = x1, f2 = f1;
        x1 = b - kInvPhi * (b - a), f1 = f(x1);
      } else {
        a = x1, x1 = x2, f1 = f2;
        x2 = a + kInvPhi * (b - a), f2 = f(x2);
      }
    }
    return f1 > f2 ? x1 : x2;
  };
  for (int i = 0; i < axes; ++i) {
    if (machine.axes[static_cast<size_t>(i)].continuous) continue;
    for (const double sign : {1.0, -1.0}) {
      const int k = sign > 0 ? hi_at[static_cast<size_t>(i)] : lo_at[static_cast<size_t>(i)];
      if (k == 0 || k == n) continue;  // an end point: checked as the target or the previous block's
      const double u = extreme(i, sign, static_cast<double>(k - 1) / n, static_cast<double>(k + 1) / n);
      interpolate(mo, u, q);
      if (!within_stroke(q) &&
          !check_limits(q, column, " (on the tool-tip path, " + std::to_string(std::lround(u * 100.0)) + "% along)"))
        return false;
    }
  }
  return true;
}

bool Controller::Impl::plan_motion(BlockPlan& p, int kind, const kin::Joints& target, const ResolvedWord* i_w,
                                   const ResolvedWord* j_w, const ResolvedWord* k_w, const ResolvedWord* r_w,
                                   int column) {
  if (!check_limits(target, column)) return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count)];
  const kin::Joints& from = p.q;  // p.q changes only at the end, to the target
  note_dpp_motion(p, target, column);
  MotionKind mk = kind == g::kG00   ? MotionKind::Rapid
                  : kind == g::kG01 ? MotionKind::Linear
                  : kind == g::kG02 ? MotionKind::ArcCw
                                    : MotionKind::ArcCcw;
  fill_motion(mo, mk, from, target, p);
  double lin2 = 0, rot2 = 0;
  if (mk == MotionKind::ArcCw || mk == MotionKind::ArcCcw) {
    int pa = p.modal.plane == g::kG17 ? ax : p.modal.plane == g::kG18 ? az : ay;
    int pb = p.modal.plane == g::kG17 ? ay : p.modal.plane == g::kG18 ? ax : az;
    if (pa < 0 || pb < 0)
      return alarm(column, alarm::kIllegalPlaneAxis, "the selected plane's axes are not on this machine");
    if (std::abs(std::abs(axis_factor(p.modal, pa)) - std::abs(axis_factor(p.modal, pb))) > 1e-12)
      return alarm(column, alarm::kTransformFormat,
                   "an arc under scaling (G51) needs the same magnification on both axes of its plane (" +
                       machine.axes[static_cast<size_t>(pa)].name + " x" + format_value(axis_factor(p.modal, pa)) +
                       ", " + machine.axes[static_cast<size_t>(pb)].name + " x" +
                       format_value(axis_factor(p.modal, pb)) + "): an ellipse is not an arc");
    double sa = from(pa), sb = from(pb), ea = target(pa), eb = target(pb);
    double ca, cb;
    if (r_w) {
      const double r = length_mm(*r_w, p.modal) * std::abs(axis_factor(p.modal, pa));  // G51 scales R
      const kin::ArcCentre ac = kin::arc_centre_from_radius(
          {sa, sb}, {ea, eb}, r, mk == MotionKind::ArcCcw ? kin::ArcDirection::Ccw : kin::ArcDirection::Cw,
          options.arc_tolerance_mm);
      if (ac.status == kin::ArcStatus::SamePoint) return true;  // R arc to its own start point: no motion (Fanuc)
      if (ac.status == kin::ArcStatus::RadiusTooSmall)
        return alarm(r_w->column, alarm::kArcRadiusTolerance,
                     "R" + written(*r_w) + " (" + std::to_string(std::abs(r)) +
                         " mm) is smaller than half the chord (" + std::to_string(ac.chord_mm / 2) + " mm)");
      ca = ac.centre.x();
      cb = ac.centre.y();
    } else {
      auto off = [&](int axis) -> double {
        const ResolvedWord* w = axis == ax ? i_w : axis == ay ? j_w : k_w;
        return w ? length_mm(*w, p.modal) : 0.0;
      };
      auto present = [&](int axis) { return (axis == ax ? i_w : axis == ay ? j_w : k_w) != nullptr; };
      if (!present(pa) && !present(pb)) {
        static constexpr const char* kPlane[] = {"G17", "G18", "G19"};
        static constexpr const char* kLetters[] = {"I/J", "I/K", "J/K"};
        static constexpr const char* kName[] = {"XY", "ZX", "YZ"};
        int k = p.modal.plane == g::kG17 ? 0 : p.modal.plane == g::kG18 ? 1 : 2;
        const ResolvedWord* stray = i_w ? i_w : j_w ? j_w : k_w;
        return alarm(stray ? stray->column : column, alarm::kNoCircleRadius,
                     std::string("G02/G03 in ") + kPlane[k] + " needs " + kLetters[k] + " or R; " +
                         (stray ? std::string(1, stray->letter) + " is not in the " + kName[k] + " plane"
                                : std::string("none given")));
      }
      double oa = off(pa) * axis_factor(p.modal, pa), ob = off(pb) * axis_factor(p.modal, pb);  // G51.1 / G51
      if (p.modal.rotation == g::kG68) {  // offsets are in the rotated program frame
        double cr = std::cos(p.modal.rot_angle), sr = std::sin(p.modal.rot_angle);
        double ra = cr * oa - sr * ob, rb = sr * oa + cr * ob;
        oa = ra;
        ob = rb;
      }
      ca = sa + oa;
      cb = sb + ob;
    }
    double rs = std::hypot(sa - ca, sb - cb), re = std::hypot(ea - ca, eb - cb);
    if (std::abs(rs - re) > options.arc_tolerance_mm)
      return alarm(column, alarm::kArcRadiusTolerance,
                   "arc end point is not on the circle: start radius " + std::to_string(rs) + " mm, end radius " +
                       std::to_string(re) + " mm (tolerance " + std::to_string(options.arc_tolerance_mm) +
                       " mm, No. 3410)" + newcomer_hint(false));
    if (rs < 1e-9) return alarm(column, alarm::kArcRadiusTolerance, "arc radius is zero");
    double a0 = std::atan2(sb - cb, sa - ca), a1 = std::atan2(eb - cb, ea - ca);
    double sweep = a1 - a0;
    bool same = std::hypot(ea - sa, eb - sb) < 1e-9;
    if (mk == MotionKind::ArcCcw) {
      while (sweep <= 1e-12) sweep += 2 * kPi;
      if (same) sweep = 2 * kPi;
    } else {
      while (sweep >= -1e-12) sweep -= 2 * kPi;
      if (same) sweep = -2 * kPi;
    }
    if (!check_arc_limits(target, pa, pb, ca, cb, rs, re, a0, sweep, column)) return false;
    mo.path = path::Arc{pa, pb, ca, cb, rs, re, a0, sweep};
    double arc = 0.5 * (rs + re) * std::abs(sweep);
    lin2 = arc * arc;
    for (int i = 0; i < target.size(); ++i) {
      if (i == pa || i == pb) continue;
      double d = target(i) - from(i);
      if (axis_table.rotary[static_cast<size_t>(i)])
        rot2 += (d / kDeg) * (d / kDeg);
      else
        lin2 += d * d;
    }
  } else {
    for (int i = 0; i < target.size(); ++i) {
      double d = target(i) - from(i);
      if (axis_table.rotary[static_cast<size_t>(i)])
        rot2 += (d / kDeg) * (d / kDeg);
      else
        lin2 += d * d;
    }
  }
  if (mk == MotionKind::Rapid) {
    mo.duration_s = rapid_time(from, target);
  } else {
    // Fanuc composite feed: rotary degrees count like millimetres (G94).
    double dist = std::sqrt(lin2 + rot2);
    double f = p.modal.feed;
    if (p.modal.feed_mode == g::kG93) {
      if (f <= 0 || !feed_in_block)
        return alarm(column, alarm::kNoFeedrate, "G93 inverse-time feed needs F in every motion block");
      mo.duration_s = 60.0 / f;
      mo.feed_mm_per_min = dist * f;
    } else {
      double mm_min = p.modal.feed_mode == g::kG95 ? f * p.modal.spindle_rpm : f;
      if (mm_min <= 0)
        return alarm(column, alarm::kNoFeedrate,
                     p.modal.feed_mode == g::kG95 ? "G95 feed per revolution needs F and S > 0"
                                                  : "cutting feed is zero: program F before G01/G02/G03");
      mo.feed_mm_per_min = mm_min;
      mo.duration_s = dist / mm_min * 60.0;
    }
  }
  if (!std::isfinite(mo.duration_s))
    return alarm(column, alarm::kOverflow, "the motion's time overflows (a value too large for this move)");
  if (!check_workspace(mo, column)) return false;  // a hybrid machine: the legs (modes/hybrid.cpp)
  p.q = target;
  ++p.motion_count;
  return true;
}

bool Controller::Impl::motion_limit_alarm() {
  return alarm(1, alarm::kMotionLimit,
               "motion limit of " + std::to_string(options.max_motions) +
                   " reached (Options::max_motions, pivot run --max-motions)");
}

void Controller::Impl::commit(BlockPlan& p, MotionSink& sink) {
  for (int k = 0; k < p.work_write_count; ++k)
    store.set_work(p.work_writes[static_cast<size_t>(k)].index, p.work_writes[static_cast<size_t>(k)].axis,
                   p.work_writes[static_cast<size_t>(k)].value);
  if (p.has_tool_write) {
    offsets::ToolOffset& t = store.tool(p.tool_write.n);
    double& dst = tool_field(t, p.tool_write.field);
    dst = p.tool_write.value;
  }
  if (p.plain) {  // plain_block() changes these three only (plain_test compares every later motion)
    modal.motion = p.modal.motion;
    modal.feed = p.modal.feed;
    modal.exact_stop_block = p.modal.exact_stop_block;
  } else {
    modal = p.modal;
  }
  q_machine = p.q;
  if (p.skip_set) {
    dev.skip_work = p.skip_work;
    ++summary.skips;
  }
  frame = p.frame;
  const bool comp_routed = p.comp_out.routed;  // G41 / G42: the compensator's motions go out instead
  if (comp_routed) comp = p.comp;
  const int count = comp_routed ? p.comp_out.count : p.motion_count;
  for (int k = 0; k < count; ++k) {
    Motion& mo = comp_routed ? p.comp_out.motions[static_cast<size_t>(k)] : p.motions[static_cast<size_t>(k)];
    mo.start_time_s = time_s;
    time_s += mo.duration_s;
    ++summary.motions;
    sink.on_motion(mo);
  }
  if (p.cycle.active) emit_cycle(p, sink);  // canned cycle motions (cycles.cpp)
  summary.time_s = time_s;
  if (p.m30) ++vars.parts;
  p.state_current = true;
}

}  // namespace pivot::interp

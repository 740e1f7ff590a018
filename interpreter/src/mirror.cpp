// G50.1 / G51.1: programmable mirror image (docs/dialect.md).
//   G51.1 X50.      X mirrored about X = 50 (program coordinates, absolute)
//   G50.1 X0        mirror of X off (the value is ignored); G50.1 alone: all off
// A mirrored point is 2c - p on each mirrored axis. With one axis of the
// plane mirrored, arcs reverse (G02 <-> G03) and G41 / G42 swap; with both,
// neither does (plane_flipped, transforms.cpp).

#include "controller_impl.hpp"

namespace pivot::interp {

void Controller::Impl::mirror(const ModalState& m, kin::Joints& p) const {
  const ProgramTransforms& t = m.transforms;
  if (t.mirror_axes == 0) return;
  for (int i = 0; i < p.size(); ++i)
    if ((t.mirror_axes >> i) & 1u) p(i) = 2.0 * t.mirror_centre[static_cast<size_t>(i)] - p(i);
}

Controller::Impl::Step Controller::Impl::mirror_codes(Decoded& d, BlockPlan& p) {
  const int code = d.group_code[22];
  if (code < 0) return Step::Next;
  ProgramTransforms& t = p.modal.transforms;
  const char* name = code == g::kG51_1 ? "G51.1" : "G50.1";
  bool named = false;
  for (int i = 0; i < machine.axis_count(); ++i) {
    const ResolvedWord* w = d.axis_word[i];
    if (!w) continue;
    const kin::Axis& axis = machine.axes[static_cast<size_t>(i)];
    if (axis.type == kin::AxisType::Rotary)
      return done(alarm(w->column, alarm::kTransformFormat,
                        std::string(name) + " mirrors linear axes only; " + axis.name + " is a rotary axis"));
    named = true;
    if (code == g::kG51_1) {
      t.mirror_axes |= 1u << i;
      t.mirror_centre[static_cast<size_t>(i)] = length_mm(*w, p.modal);
    } else {
      t.mirror_axes &= ~(1u << i);
    }
    d.axis_word[i] = nullptr;  // the mirror axis, not a motion
  }
  if (!named) {
    if (code == g::kG51_1)
      return done(alarm(d.group_col[22], alarm::kTransformFormat,
                        "G51.1 needs the axes to mirror with the position of the mirror axis (G51.1 X50.)"));
    t.mirror_axes = 0;
  }
  return Step::Next;
}

}  // namespace pivot::interp

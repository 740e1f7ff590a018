// G50 / G51: scaling (docs/dialect.md).
//   G51 X Y Z P        every linear axis X Y Z by P, about the centre X Y Z
//   G51 X Y Z I J K    X by I, Y by J, Z by K (a negative factor mirrors)
// An omitted centre coordinate is the current position. A factor with a
// decimal point is the factor itself; without one it counts in units of
// 0.001 (No. 5400#7 SCR = 1) or 0.00001 (SCR = 0) [U]. Omitted I / J / K are
// No. 5421 (1 when 0) and an omitted P is No. 5411 [U]. Scaling does not
// change tool offsets (H, D). An arc needs equal magnitudes on both axes of
// its plane (PV0032; plan.cpp); R is scaled by that magnitude.

#include "controller_impl.hpp"

namespace pivot::interp {

void Controller::Impl::scale(const ModalState& m, kin::Joints& p, bool inverse) const {
  const ProgramTransforms& t = m.transforms;
  if (!t.scaling) return;
  for (int i = 0; i < p.size(); ++i) {
    const size_t a = static_cast<size_t>(i);
    const double c = t.scale_centre[a], s = t.scale[a];
    p(i) = inverse ? c + (p(i) - c) / s : c + s * (p(i) - c);
  }
}

Controller::Impl::Step Controller::Impl::scaling_codes(Decoded& d, BlockPlan& p) {
  const int code = d.group_code[11];
  if (code < 0) return Step::Next;
  ModalState& m = p.modal;
  ProgramTransforms& t = m.transforms;
  if (code == g::kG50) {
    t.scaling = false;
    return Step::Next;
  }
  if (d.g0 >= 0)
    return done(alarm(d.g0_col, alarm::kTransformFormat,
                      "G51 is commanded in a block of its own, not with " + gcode_name(d.g0)));
  const double unit = five.params->bit(5400, 7) ? 0.001 : 0.00001;
  double factor[3] = {1.0, 1.0, 1.0};  // X Y Z
  auto read = [&](const ResolvedWord* w, double& f) {
    f = w->has_decimal ? w->value : w->value * unit;
    if (f == 0.0 || !(std::abs(f) <= 999.999))
      return alarm(
          w->column, alarm::kTransformFormat,
          std::string("G51 magnification ") + w->letter + written(*w) + " must be non-zero and at most 999.999");
    return true;
  };
  const ResolvedWord* pw = d.word('P');
  const ResolvedWord* ijk[3] = {d.word('I'), d.word('J'), d.word('K')};
  const bool any_ijk = ijk[0] || ijk[1] || ijk[2];
  if (pw && any_ijk)
    return done(alarm(pw->column, alarm::kTransformFormat,
                      "G51 takes P (the same magnification on every axis) or I J K (one per axis), not both"));
  if (pw) {
    if (!read(pw, factor[0])) return done(false);
    if (factor[0] < 0)
      return done(alarm(pw->column, alarm::kTransformFormat,
                        "G51 P cannot be negative; a mirror image by scaling needs I J K (I-1. J1.)"));
    factor[1] = factor[2] = factor[0];
  } else if (any_ijk) {
    const double dflt = five.params->value(5421) != 0.0 ? five.params->value(5421) * unit : 1.0;
    for (int k = 0; k < 3; ++k) {
      if (!ijk[k])
        factor[k] = dflt;
      else if (!read(ijk[k], factor[k]))
        return done(false);
    }
  } else if (five.params->value(5411) > 0.0) {
    factor[0] = factor[1] = factor[2] = five.params->value(5411) * unit;
  } else {
    return done(alarm(d.group_col[11], alarm::kTransformFormat,
                      "G51 needs the magnification: P (every axis) or I J K (per axis); No. 5411 is 0"));
  }
  const kin::Joints cur = program_position(m, p.q, p.frame);  // before the new scaling
  t.scale.fill(1.0);
  const int xyz_axis[3] = {ax, ay, az};
  for (int k = 0; k < 3; ++k) {
    const int i = xyz_axis[k];
    if (i < 0) continue;
    const size_t a = static_cast<size_t>(i);
    t.scale[a] = factor[k];
    t.scale_centre[a] = d.axis_word[i] ? length_mm(*d.axis_word[i], m) : cur(i);
    d.axis_word[i] = nullptr;  // the centre, not a motion
  }
  for (int i = 0; i < machine.axis_count(); ++i)
    if (d.axis_word[i])
      return done(
          alarm(d.axis_word[i]->column, alarm::kTransformFormat,
                "G51 scales X Y Z only; " + machine.axes[static_cast<size_t>(i)].name + " cannot be a scaling centre"));
  t.scaling = true;
  return done(true);  // the block only defines the scaling
}

}  // namespace pivot::interp

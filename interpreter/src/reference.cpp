// G28 reference return and G30 P2 / P3 / P4 (2nd-4th reference position),
// both through the intermediate point of the block's axis words
// (docs/dialect.md). STEP 9 of prepare for these two codes.

#include "controller_impl.hpp"

namespace pivot::interp {

Controller::Impl::Step Controller::Impl::reference_return(Decoded& d, BlockPlan& p) {
  ModalState& m = p.modal;
  int which = 1;  // G28: the 1st reference position (the axis home)
  if (d.g0 == g::kG30) {
    which = 2;  // G30 without P is the 2nd reference position
    if (const ResolvedWord* pw = d.word('P')) {
      const double r = round_half_away(pw->value);
      if ((pw->has_decimal && !pw->from_expr) || r != pw->value || r < 2 || r > 4)
        return done(alarm(pw->column, alarm::kReferenceReturn,
                          "G30 P selects the 2nd, 3rd or 4th reference position (P2, P3, P4), not P" + written(*pw)));
      which = static_cast<int>(r);
    }
    d.p_used = true;
  }
  if (!d.any_axis) return done(true);  // no axis named: nothing returns (Fanuc)
  kin::Joints prog = m.distance == g::kG91 ? incremental_base(m, p.q, p.frame) : program_position(m, p.q, p.frame);
  for (int i = 0; i < machine.axis_count(); ++i)
    if (d.axis_word[i]) {
      double v = axis_value(i, *d.axis_word[i], m);
      prog(i) = m.distance == g::kG91 ? prog(i) + v : v;
    }
  program_to_work(m, prog);
  kin::Joints mid = p.q;
  for (int i = 0; i < machine.axis_count(); ++i)
    if (d.axis_word[i]) mid(i) = to_machine(i, prog(i), m, p.frame);
  if (!plan_motion(p, 0, mid, nullptr, nullptr, nullptr, nullptr, d.g0_col)) return done(false);
  kin::Joints ref = mid;
  for (int i = 0; i < machine.axis_count(); ++i)
    if (d.axis_word[i])
      ref(i) = which == 1 ? machine.axes[static_cast<size_t>(i)].home
                          : options.reference_positions[static_cast<size_t>(which - 2)][static_cast<size_t>(i)];
  return done(plan_motion(p, 0, ref, nullptr, nullptr, nullptr, nullptr, d.g0_col));
}

}  // namespace pivot::interp

// prepare()'s short path: a plain positioning block (G00 / G01, axis words,
// F) in the plainest modal state, planned as the general steps plan it.
//
// Most blocks a CAM system writes are "G1 X.. Y.. Z.. B.. C.. F..". For such
// a block in DPP with no cycle, compensation, transform, G91, G93 / G95 or
// hybrid machine, steps 2-9 of prepare() (decode.cpp) only set the motion
// code and the feed, and step 10 only sums the work offsets. This file does
// just that and then calls plan_motion() with the very target, words and
// column the general path would (the same arithmetic in the same order), so
// the motion and any alarm (overtravel, no feed) are the same. A block or a
// state it does not take (any other word, a repeated word, a negative F, an
// arc, a mode) goes the general way untouched, where any alarm is raised.
// Options::plain_fast_path = false turns the short path off; plain_test.cpp
// runs programs both ways and compares every motion and diagnostic.

#include "controller_impl.hpp"

namespace pivot::interp {

Controller::Impl::Step Controller::Impl::plain_block(const Block& b, BlockPlan& p) {
  const ModalState& now = modal;
  if (now.g10_l52 || any_g_call || !std::holds_alternative<five_axis::Dpp>(now.five_axis) || now.canned != g::kG80 ||
      now.cutter != g::kG40 || comp.engaged() || now.transforms.mirror_axes || now.transforms.scaling ||
      now.transforms.polar || now.rotation == g::kG68 || now.feed_mode != g::kG94 || now.distance != g::kG90 ||
      hybrid() || b.words.empty())
    return Step::Next;
  // The words are the block's literals: a word with an expression (its
  // value, or a null that drops it, is resolve_words()'s) declines the block.
  const Word* axis_word[kin::kMaxAxes];  // valid where `axes` has the axis's bit
  unsigned axes = 0;
  const Word* gw = nullptr;
  const Word* fw = nullptr;
  bool plain_length = false;  // what resolve_words() notes for newcomer_hint()
  for (const Word& w : b.words) {
    if (w.expr >= 0) return Step::Next;
    const auto li = static_cast<unsigned>(w.letter - 'A');
    const int kind = li < 26 ? plain_letter[li] : kPlainOther;
    if (kind >= 0) {  // an axis of this machine
      if (axes & (1u << kind)) return Step::Next;
      axes |= 1u << kind;
      axis_word[kind] = &w;
      plain_length |= !w.has_decimal && w.literal != 0.0 && is_axis_letter(w.letter);
    } else if (kind == kPlainG) {
      if (gw || (w.literal != 0.0 && w.literal != 1.0)) return Step::Next;  // one G00 or G01
      gw = &w;
    } else if (kind == kPlainF) {
      if (fw || w.literal < 0) return Step::Next;
      fw = &w;
    } else {
      return Step::Next;
    }
  }
  const int motion = gw ? (gw->literal == 0.0 ? g::kG00 : g::kG01) : now.motion;
  if (motion != g::kG00 && motion != g::kG01) return Step::Next;  // an arc block needs its I J K / R checks
  if (plain_length) saw_plain_length = true;

  // The block is plain: what decode() (STEP 3), modal_groups() (4) and
  // feed_spindle_tool_m() (7) leave for it.
  p.plain = true;
  g_call_program = -1;
  g_call_word = nullptr;
  g_call_by_m = false;
  feed_in_block = fw != nullptr;
  ModalState& m = p.modal;  // commit() takes motion, feed and exact_stop_block (G09, reset by prepare) from it
  m.motion = motion;
  if (fw) m.feed = fw->literal * unit_mm(m);
  p.comp_out.routed = false;         // STEP 11 with compensation off
  if (axes == 0) return Step::Done;  // modal words only

  // STEP 10 as plan_block_motion(): program_position(), the words,
  // to_machine(), each sum as there (the offsets o and the length offset tz
  // taken once).
  const kin::Joints o = origins(m, p.frame);
  const double tz = az >= 0 ? tool_offset(az, m) : 0.0;
  const int n = machine.axis_count();
  kin::Joints target(n);
  for (int i = 0; i < n; ++i) {
    double w;
    if (axes & (1u << i)) {
      const Word& aw = *axis_word[i];
      w = axis_value(i, ResolvedWord{aw.letter, aw.literal, aw.has_decimal, false, aw.column}, m);
    } else {
      w = p.q(i) - o(i);
      if (i == az) w -= tz;
    }
    double t = w + o(i);
    if (i == az) t += tz;
    target(i) = t;
  }
  return done(plan_motion(p, motion, target, nullptr, nullptr, nullptr, nullptr, b.words.front().column));
}

}  // namespace pivot::interp

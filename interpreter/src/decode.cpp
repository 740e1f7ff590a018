// prepare(): one block from its words to a BlockPlan, without changing state:
// decode (modal groups, words) -> check (the block's alarms) -> plan.

#include "controller_impl.hpp"

namespace pivot::interp {

bool Controller::Impl::prepare(const Block& b, BlockPlan& p) {
  // STEP 1: the plan starts from the current state. The short path
  // (plain.cpp) reads a plain block's literal words itself; for any other
  // block resolve_words() evaluates them.
  if (!p.state_current) {  // the plan of the last committed block holds them already
    p.modal = modal;
    p.q = q_machine;
    p.frame = frame;
  }
  p.state_current = false;
  p.modal.exact_stop_block = false;  // G09 is one shot
  p.motion_count = 0;
  p.work_write_count = 0;
  p.has_tool_write = false;
  p.end_program = p.m30 = false;
  p.skip_set = false;
  p.cycle.active = false;
  p.cycle.motions = 0;
  p.plain = false;
  refresh_g54_model(modal);
  if (options.plain_fast_path)  // plain.cpp: literal words only, read from the block
    if (const Step s = plain_block(b, p); s != Step::Next) return s == Step::Done;
  if (!resolve_words(b)) return false;
  Decoded& d = decoded;
  // STEPS 2-9 (decode -> check -> modal state -> one-shot codes); each may
  // end the block (Done) or raise its alarm (Alarm).
  Step s = parameter_input(b, d, p);                      // STEP 2
  if (s == Step::Next) s = decode(b, d, p);               // STEP 3
  if (s == Step::Next) s = modal_groups(b, d, p);         // STEP 4
  if (s == Step::Next) s = check_mode_refusals(b, d, p);  // STEP 5
  if (s == Step::Next) s = five_axis_modes(b, d, p);      // STEP 6
  if (s == Step::Next) s = feed_spindle_tool_m(b, d, p);  // STEP 7
  if (s == Step::Next) s = plane_definitions(b, d, p);    // STEP 8
  if (s == Step::Next) s = transforms(b, d, p);           // STEP 8b (transforms.cpp)
  if (s == Step::Next) s = group0(b, d, p);               // STEP 9
  if (s == Step::Alarm) return false;
  // STEP 10: motion.
  if (s == Step::Next && !plan_block_motion(b, d, p)) return false;
  // STEP 11: cutter radius compensation (cutter_comp.cpp) holds motions back for its look-ahead.
  return cutter_comp(p);
}

// STEP 2: under G10 L52 a block is "N<no> R<value>" parameter input until G11.
Controller::Impl::Step Controller::Impl::parameter_input([[maybe_unused]] const Block& b, [[maybe_unused]] Decoded& d,
                                                         BlockPlan& p) {
  if (modal.g10_l52) {
    // Programmable parameter input: "N<no> R<value>" (a bit parameter takes
    // Q<bit> R0/1, or R<byte>) until G11.
    for (const ResolvedWord& w : words)
      if (w.letter == 'G' && std::lround(w.value * 10) == g::kG11) {
        p.modal.g10_l52 = 0;
        return done(true);
      }
    const ResolvedWord* rw = nullptr;
    const ResolvedWord* qw = nullptr;
    for (const ResolvedWord& w : words) {
      if (w.letter == 'R')
        rw = &w;
      else if (w.letter == 'Q')
        qw = &w;
      else if (w.letter != 'P')
        return done(alarm(w.column, alarm::kIllegalG10,
                          std::string("parameter input (G10 L52) takes N, R, Q, P; not ") + w.letter));
    }
    if (b.n_number < 0 || !rw)
      return done(alarm(b.n_column > 0 ? b.n_column : 1, alarm::kIllegalG10,
                        "parameter input needs N<number> R<value> (end with G11)"));
    std::string src = (current_file ? *current_file : std::string()) + ":" + std::to_string(current_line);
    int bitno = qw ? static_cast<int>(std::lround(qw->value)) : -1;
    before_belief_change();  // a P1970x write rebuilds the model motions passed so far refer to
    std::string err = five.params->write(static_cast<int>(b.n_number), rw->value, bitno, src);
    if (!err.empty()) return done(alarm(b.n_column > 0 ? b.n_column : 1, alarm::kParameterInput, err));
    refresh_g_calls();
    return done(true);
  }

  return Step::Next;
}

// STEP 3: decode the words: G codes by modal group (unknown / unsupported / two of
// group 00 are alarms), up to three M codes, each address once, axes of this machine.
// A G65 block stops here: its words are arguments.
Controller::Impl::Step Controller::Impl::decode([[maybe_unused]] const Block& b, Decoded& d,
                                                [[maybe_unused]] BlockPlan& p) {
  std::fill(std::begin(d.by_letter), std::end(d.by_letter), nullptr);
  std::fill(std::begin(d.axis_word), std::end(d.axis_word), nullptr);
  std::fill(std::begin(d.group_code), std::end(d.group_code), -1);
  std::fill(std::begin(d.group_col), std::end(d.group_col), 0);
  d.g0 = -1;
  d.g0_col = d.m_count = 0;
  d.is_g65 = d.p_used = d.any_axis = false;
  g_call_program = -1;
  g_call_word = nullptr;
  g_call_by_m = false;
  for (const ResolvedWord& w : words)
    if (w.letter == 'G' && std::abs(w.value - 65.0) < 1e-9) {
      d.is_g65 = true;
    } else if (w.letter == 'G' && !g_call_word) {
      if (const long prog = g_code_call(w.value); prog >= 0) {  // G-code macro call: a G65 of O9010-O9019
        d.is_g65 = true;
        g_call_program = prog;
        g_call_word = &w;
      }
    }
  if (!d.is_g65 && any_m_call)  // M-code macro call (m_code_calls.cpp): a G65 of O9020-O9029
    for (const ResolvedWord& w : words)
      if (const long prog = w.letter == 'M' ? m_code_call(w.value) : -1; prog >= 0) {
        d.is_g65 = g_call_by_m = true;
        g_call_program = prog;
        g_call_word = &w;
        break;
      }
  if (g_call_program >= 0)  // the code of the call and G65 cannot share a block
    for (const ResolvedWord& w : words)
      if (w.letter == 'G' && &w != g_call_word)
        return done(alarm(w.column, alarm::kIllegalArgument,
                          g_call_by_m ? "G cannot be an argument of the M-code macro call M" +
                                            format_value(g_call_word->value) + " (No. " +
                                            std::to_string(6080 + g_call_program - 9020) + ")"
                                      : "G cannot be an argument of the G-code macro call " +
                                            gcode_name(static_cast<int>(std::lround(g_call_word->value * 10))) +
                                            " (No. " + std::to_string(6050 + g_call_program - 9010) + ")"));

  for (const ResolvedWord& w : words) {
    if (&w == g_call_word) continue;  // the calling G code (No. 6050-6059) or M code (No. 6080-6089)
    if (d.is_g65 && (w.letter == 'N' || w.letter == 'O' || (w.letter == 'G' && std::abs(w.value - 65.0) > 1e-9)))
      return done(alarm(w.column, alarm::kIllegalArgument, std::string(1, w.letter) + " cannot be a G65 argument"));
    if (w.letter == 'G') {
      // The rule pivot check shares (dialect.cpp, g_code_problem), tested
      // here without building its message; the message only for a bad code.
      const double tenth = w.value * 10.0;
      const int code10 = static_cast<int>(std::lround(tenth));
      const GInfo* g = w.value < 0 || std::abs(tenth - code10) > 1e-6 ? nullptr : find_g(code10);
      if (!g || !g->supported) {
        const char* gcode_alarm = nullptr;
        std::string msg = g_code_problem(w.value, gcode_alarm);
        return done(alarm(w.column, gcode_alarm, std::move(msg)));
      }
      if (g->group == 0) {
        if (d.g0 >= 0 && d.g0 != code10)
          return done(alarm(w.column, alarm::kImproperGCode,
                            gcode_name(d.g0) + " and " + gcode_name(code10) + " cannot share a block"));
        d.g0 = code10;
        d.g0_col = w.column;
      } else {
        d.group_code[g->group] = code10;  // last one of a group is valid (Fanuc)
        d.group_col[g->group] = w.column;
      }
      continue;
    }
    if (w.letter == 'M' && !d.is_g65) {  // in a G65 block M is argument #13 (decimals allowed)
      if (w.has_decimal && !w.from_expr)
        return done(alarm(w.column, alarm::kIllegalDecimal, "M code takes no decimal point"));
      if (w.value < 0) return done(alarm(w.column, alarm::kIllegalNegative, "M code cannot be negative"));
      if (d.m_count == 3) return done(alarm(w.column, alarm::kTooManyMCodes, "more than three M codes in one block"));
      d.m_cols[d.m_count] = w.column;
      d.m_codes[d.m_count++] = static_cast<int>(std::lround(w.value));
      continue;
    }
    if (!is_known_letter(w.letter))
      return done(alarm(w.column, alarm::kImproperAddress, std::string("address ") + w.letter + " is not allowed"));
    // E has no function on this mill control (no G33 lead, no G05.1 E):
    // Fanuc reads `X1e308` as X1 and an address E308, never an exponent.
    if (w.letter == 'E' && !d.is_g65)
      return done(alarm(w.column, alarm::kImproperAddress,
                        "address E is not allowed in this block (E is an address, not an exponent: X1E3 is X1 "
                        "followed by E3; write X1000.)"));
    if (is_axis_letter(w.letter)) {
      int axis = axis_of_letter[static_cast<size_t>(w.letter - 'A')];
      if (axis >= 0) {
        if (d.axis_word[axis] && !d.is_g65)
          return done(alarm(w.column, alarm::kDuplicateAddress,
                            std::string("address ") + w.letter + " appears twice in one block"));
        d.axis_word[axis] = &w;
      } else if (!d.is_g65 && w.letter != 'A' && w.letter != 'B' && w.letter != 'C') {
        return done(alarm(w.column, alarm::kImproperAddress,
                          std::string("axis ") + w.letter + " is not on machine " + machine.name));
      }
    }
    int li = w.letter - 'A';
    if (d.by_letter[li] && !d.is_g65)
      return done(alarm(w.column, alarm::kDuplicateAddress,
                        std::string("address ") + w.letter + " appears twice in one block"));
    d.by_letter[li] = &w;
  }
  for (int k = 0; k < d.m_count; ++k)  // the machine's M-code list (machine key m_codes)
    if (std::string msg = m_code_problem(d.m_codes[k], options.m_codes, machine.name); !msg.empty()) {
      if (options.m_codes.unknown == UnknownMCode::Alarm) return done(alarm(d.m_cols[k], alarm::kUnknownMCode, msg));
      if (std::find(flow.warned_m_codes.begin(), flow.warned_m_codes.end(), d.m_codes[k]) ==
          flow.warned_m_codes.end()) {
        flow.warned_m_codes.push_back(d.m_codes[k]);
        warn(d.m_cols[k], msg + "; passed on without effect (warned once per code)");
      }
    }
  feed_in_block = d.word('F') != nullptr;
  // A B C on a machine without that rotary: improper address (G65 args excepted).
  if (!d.is_g65)
    for (char l : {'A', 'B', 'C'})
      if (d.word(l) && axis_of_letter[static_cast<size_t>(l - 'A')] < 0)
        return done(alarm(d.word(l)->column, alarm::kImproperAddress,
                          std::string("axis ") + l + " is not on machine " + machine.name));
  if (d.is_g65) return done(true);  // arguments only; the flow layer performs the call
  return Step::Next;
}

// STEP 4: the modal groups of the block, the work coordinate system, H and D.
Controller::Impl::Step Controller::Impl::modal_groups([[maybe_unused]] const Block& b, Decoded& d, BlockPlan& p) {
  ModalState& m = p.modal;
  if (d.group_code[6] >= 0) m.units = d.group_code[6];
  if (d.group_code[3] >= 0) m.distance = d.group_code[3];
  if (d.group_code[2] >= 0) m.plane = d.group_code[2];
  if (d.group_code[5] >= 0) m.feed_mode = d.group_code[5];
  if (d.group_code[7] >= 0) m.cutter = d.group_code[7];
  if (d.group_code[9] >= 0) m.canned = d.group_code[9];
  if (d.group_code[10] >= 0) m.retract = d.group_code[10];
  if (d.group_code[15] >= 0) m.path_mode = d.group_code[15];
  if (d.group_code[1] >= 0) m.motion = d.group_code[1];
  if (!cycle_modal(d, m)) return done(false);  // canned cycles: cancel, G80, M29 (cycles.cpp)

  d.p_used = false;
  if (d.group_code[14] >= 0) {
    int code = d.group_code[14];
    const ResolvedWord* pw = d.word('P');
    if (code == g::kG54 && pw && d.g0 != g::kG10 && d.g0 != g::kG04) code = g::kG54_1;  // G54 Pn alias of G54.1 Pn
    if (code == g::kG54_1) {
      long pn = 1;
      if (pw && d.g0 != g::kG10 && d.g0 != g::kG04) {
        if (!g54_1_number(pw, "G54.1 P", pn)) return done(false);
        d.p_used = true;
      }
      m.work_index = offsets::g54_1(static_cast<int>(pn));
    } else {
      m.work_index = offsets::kG54 + (code - 540) / 10;
    }
    m.work = code;
  }
  if (const ResolvedWord* hw = d.word('H')) {
    long h = 0;
    if (!int_word(hw, "H", 0, offsets::kMaxTools, h)) return done(false);
    m.h = static_cast<int>(h);
  }
  if (const ResolvedWord* dw = d.word('D')) {
    long d = 0;
    if (!int_word(dw, "D", 0, offsets::kMaxTools, d)) return done(false);
    m.d = static_cast<int>(d);
  }
  return Step::Next;
}

// STEP 5: the block's checks against the active five-axis mode: the codes
// the mode refuses while it is on (modes/<mode>.cpp, refused_code).
Controller::Impl::Step Controller::Impl::check_mode_refusals([[maybe_unused]] const Block& b, Decoded& d,
                                                             [[maybe_unused]] BlockPlan& p) {
  const five_axis::Tcp* t = std::get_if<five_axis::Tcp>(&modal.five_axis);
  if (!t || d.group_code[8] == g::kG49) return Step::Next;
  int bad_col = 0;
  if (const char* what = refused_code(*t, d, bad_col))
    return done(
        alarm(bad_col, alarm::kFiveAxisConflict,
              std::string(what) +
                  " is not allowed while tool centre point control (G43.4/G43.5) is on; cancel with G49 first"));
  return Step::Next;
}

// STEP 6: five-axis mode changes: G43/G44/G49/G43.4/G43.5 (group 08) and G54.2.
// Mutual exclusion of the modes is decided by five_axis::start_conflict
// (modes/five_axis.cpp), here and in setup_tw (G68.2).
Controller::Impl::Step Controller::Impl::five_axis_modes([[maybe_unused]] const Block& b, Decoded& d, BlockPlan& p) {
  ModalState& m = p.modal;
  if (d.group_code[8] >= 0) {
    int code = d.group_code[8];
    m.length = code;
    if (code == g::kG43_4 || code == g::kG43_5) {
      if (const char* clash = five_axis::start_conflict(m.five_axis, kin::ProgrammingMode::Rtcp))
        return done(alarm(d.group_col[8], alarm::kFiveAxisConflict, clash));
      if (const char* clash = transform_clash(m)) return done(alarm(d.group_col[8], alarm::kFiveAxisConflict, clash));
      if (d.group_code[16] >= 0 && d.group_code[16] != g::kG69)
        return done(alarm(d.group_col[8], alarm::kFiveAxisConflict,
                          "G43.4/G43.5 cannot start while a tilted working plane (G68.2) is on"));
      if (code == g::kG43_5 && (d.word('I') || d.word('J') || d.word('K')) && has_table_rotaries())
        return done(alarm(d.group_col[8], alarm::kFiveAxisConflict,
                          "I J K in the G43.5 block itself need a tool-rotation (head/head) machine"));
      if (code == g::kG43_5 && five.params->bit(19696, 5))
        return done(alarm(d.group_col[8], alarm::kFiveAxisFormat, "G43.5 is not allowed with No. 19696#5 WKP = 1"));
      if (m.h == 0)
        return done(alarm(d.group_col[8], alarm::kIllegalOffsetNumber, "G43.4/G43.5 needs an H offset number (H1..)"));
      if (five_axis::Tcp* t = std::get_if<five_axis::Tcp>(&m.five_axis)) {
        t->code = code;
        t->length_mm = tcp_length(m);
      } else {
        m.five_axis = start_tcp(p, code, m);
        five.used_p1970x_mode = true;
      }
    } else if (std::holds_alternative<five_axis::Tcp>(m.five_axis)) {
      m.five_axis = five_axis::Dpp{};
    }
  } else if (five_axis::Tcp* t = std::get_if<five_axis::Tcp>(&m.five_axis); t && d.word('H')) {
    t->length_mm = tcp_length(m);
  }
  if (d.group_code[23] >= 0) {  // G54.2 Pn: rotary table dynamic fixture offset
    const ResolvedWord* pw = d.word('P');
    long n = 0;
    if (!pw) return done(alarm(d.group_col[23], alarm::kIllegalOffsetNumber, "G54.2 needs P0..P8"));
    if (!int_word(pw, "G54.2 P", 0, offsets::kFixtureCount, n)) return done(false);
    if (n > 0 && hybrid())
      return done(alarm(d.group_col[23], alarm::kFiveAxisConflict,
                        "G54.2 (rotary table dynamic fixture offset) needs a rotary table; this hybrid machine has "
                        "none (its transformation is always on: docs/hybrid.md)"));
    if (std::holds_alternative<five_axis::TiltedPlane>(m.five_axis) || n > 0)
      if (const char* clash = five_axis::start_conflict(m.five_axis, kin::ProgrammingMode::Rtdfo))
        return done(alarm(d.group_col[23], alarm::kFiveAxisConflict, clash));
    if (const char* clash = n > 0 ? transform_clash(m) : nullptr)
      return done(alarm(d.group_col[23], alarm::kFiveAxisConflict, clash));
    if (n > 0) {
      if (!start_fixture(p, static_cast<int>(n))) return done(false);
    } else if (std::holds_alternative<five_axis::FixtureOffset>(m.five_axis)) {
      m.five_axis = five_axis::Dpp{};
    }
  }
  return Step::Next;
}

// STEP 7: F, S, T and the M codes that change state (M98/M99 are flow).
Controller::Impl::Step Controller::Impl::feed_spindle_tool_m([[maybe_unused]] const Block& b, Decoded& d,
                                                             BlockPlan& p) {
  ModalState& m = p.modal;
  if (const ResolvedWord* fw = d.word('F')) {
    if (fw->value < 0) return done(alarm(fw->column, alarm::kIllegalNegative, "F cannot be negative"));
    // F without a decimal point is whole mm/min (not an increment).
    m.feed = (m.feed_mode == g::kG93) ? fw->value : fw->value * unit_mm(m);
  }
  if (const ResolvedWord* sw = d.word('S')) {
    if (sw->value < 0) return done(alarm(sw->column, alarm::kIllegalNegative, "S cannot be negative"));
    m.spindle_rpm = sw->value;
  }
  if (const ResolvedWord* tw = d.word('T')) {
    long t = 0;
    if (!int_word(tw, "T", 0, 99999999, t)) return done(false);
    m.tool_selected = static_cast<int>(t);
  }

  // Program flow M codes are handled by the caller; others change state here.
  bool flow_m = false;
  for (int k = 0; k < d.m_count; ++k) {
    int mc = d.m_codes[k];
    m.last_m = mc;
    switch (mc) {
      case 2:
      case 30:
        p.end_program = true;
        p.m30 = mc == 30;
        break;
      case 3:
      case 4:
      case 5:
        m.spindle = mc;
        break;
      case 6:
        m.tool_active = m.tool_selected;
        break;
      case 98:
      case 99:
        flow_m = true;
        break;
      default:
        break;  // M00/M01/M08/M09 and machine M codes: no motion effect
    }
    (void)d.m_cols[k];
  }
  if (flow_m) d.p_used = true;  // P and L belong to M98/M99
  (void)d.p_used;

  return Step::Next;
}

// STEP 8: G68 rotation and the G68.2 family (a plane definition ends the block).
Controller::Impl::Step Controller::Impl::plane_definitions([[maybe_unused]] const Block& b, Decoded& d, BlockPlan& p) {
  ModalState& m = p.modal;
  if (d.group_code[16] == g::kG68_2 || d.group_code[16] == g::kG68_3 || d.group_code[16] == g::kG68_4) {
    if (const char* clash = transform_clash(m)) return done(alarm(d.group_col[16], alarm::kFiveAxisConflict, clash));
    if (!setup_tw(p, d.group_code[16], d.axis_word, d.by_letter, d.group_col[16])) return done(false);
    return done(true);  // the block only defines the plane
  }
  if (d.group_code[16] >= 0) {
    if (d.group_code[16] == g::kG69) {
      m.rotation = g::kG69;
      if (std::holds_alternative<five_axis::TiltedPlane>(m.five_axis)) m.five_axis = five_axis::Dpp{};
    } else {
      int pa = m.plane == g::kG17 ? ax : m.plane == g::kG18 ? az : ay;
      int pb = m.plane == g::kG17 ? ay : m.plane == g::kG18 ? ax : az;
      if (pa < 0 || pb < 0)
        return done(alarm(d.group_col[16], alarm::kIllegalPlaneAxis, "G68 plane axes are not on this machine"));
      const ResolvedWord* rw = d.word('R');
      kin::Joints cur = program_position(m, p.q, p.frame);
      m.rot_a = pa;
      m.rot_b = pb;
      m.rot_ca = d.axis_word[pa] ? length_mm(*d.axis_word[pa], m) : cur(pa);
      m.rot_cb = d.axis_word[pb] ? length_mm(*d.axis_word[pb], m) : cur(pb);
      // position the centre in the work frame of the current (unrotated) program frame
      m.rot_angle = rw ? angle_rad(*rw) : 0.0;
      m.rotation = g::kG68;
      d.axis_word[pa] = d.axis_word[pb] = nullptr;  // the centre, not a motion
    }
  }

  return Step::Next;
}

// STEP 9: the one-shot codes of group 00 (G04, G10, G52, G92, G53, G28, G53.1).
Controller::Impl::Step Controller::Impl::group0([[maybe_unused]] const Block& b, Decoded& d, BlockPlan& p) {
  ModalState& m = p.modal;
  d.any_axis = false;
  for (int i = 0; i < machine.axis_count(); ++i) d.any_axis = d.any_axis || d.axis_word[i];

  // ---- group 00 ----
  switch (d.g0) {
    case g::kG04: {  // dwell: P ms (no decimal) or X/U seconds
      double s = 0.0;
      if (const ResolvedWord* pw = d.word('P')) {
        if (pw->has_decimal && !pw->from_expr)
          return done(alarm(pw->column, alarm::kIllegalDecimal, "G04 P is in milliseconds and takes no decimal point"));
        s = pw->value / 1000.0;
      } else if (const ResolvedWord* xw = d.word('X') ? d.word('X') : d.word('U')) {
        s = (xw->has_decimal || options.pocket_calculator) ? xw->value : xw->value * 0.001;
      }
      if (s < 0) return done(alarm(d.g0_col, alarm::kIllegalNegative, "dwell time cannot be negative"));
      Motion& mo = p.motions[0];
      fill_motion(mo, MotionKind::Dwell, p.q, p.q, p);
      mo.duration_s = s;
      p.motion_count = 1;
      return done(true);
    }
    case g::kG09:  // exact stop at the end of this block (one shot)
      m.exact_stop_block = true;
      break;
    case g::kG05_1: {  // AI contour control: Q1 on, Q0 off (docs/servo.md)
      const ResolvedWord* qw = d.word('Q');
      const char* code = nullptr;
      if (std::string msg =
              g05_1_q_problem(qw != nullptr, qw ? qw->value : 0.0, qw && qw->has_decimal && !qw->from_expr, code);
          !msg.empty())
        return done(alarm(qw ? qw->column : d.g0_col, code, std::move(msg)));
      m.ai_contour = qw->value == 1.0;
      break;
    }
    case g::kG11:
      break;  // G11: no effect here
    case g::kG53_1:
    case g::kG53_6:
      return done(plan_g53_1(p, d.g0 == g::kG53_6, d.g0_col));
    case g::kG10: {
      const ResolvedWord* lw = d.word('L');
      const ResolvedWord* pw = d.word('P');
      if (!lw) return done(alarm(d.g0_col, alarm::kIllegalG10, "G10 needs L (2, 20, 1, 10-13)"));
      long l = 0;
      if (!int_word(lw, "G10 L", 0, 99, l)) return done(false);
      bool inc = m.distance == g::kG91;
      if (l == 52 || l == 50) {  // programmable parameter input until G11
        m.g10_l52 = static_cast<int>(l);
        return done(true);
      }
      if (l == 21) {  // G54.2 fixture offset data: vector (linear) + reference angles (rotary)
        long pn = 0;
        if (!pw) return done(alarm(d.g0_col, alarm::kIllegalG10, "G10 L21 needs P1..P8 (fixture offset set)"));
        if (!int_word(pw, "G10 L21 P", 1, offsets::kFixtureCount, pn)) return done(false);
        int index = offsets::fixture(static_cast<int>(pn));
        for (int i = 0; i < machine.axis_count(); ++i) {
          if (!d.axis_word[i]) continue;
          double v = axis_value(i, *d.axis_word[i], m);
          if (inc) v += store.work(index)[static_cast<size_t>(i)];
          p.work_writes[static_cast<size_t>(p.work_write_count++)] = {index, i, v};
        }
        return done(true);
      }
      if (l == 2 || l == 20) {
        long pn = 0;
        if (!pw) return done(alarm(d.g0_col, alarm::kIllegalG10, "G10 L" + std::to_string(l) + " needs P"));
        if (l == 2 && !int_word(pw, "G10 L2 P", 0, 6, pn)) return done(false);
        if (l == 20 && !g54_1_number(pw, "G10 L20 P", pn)) return done(false);
        int index = l == 2 ? static_cast<int>(pn) : offsets::g54_1(static_cast<int>(pn));
        for (int i = 0; i < machine.axis_count(); ++i) {
          if (!d.axis_word[i]) continue;
          double v = axis_value(i, *d.axis_word[i], m);
          if (std::abs(v) > 99999.0)
            return done(alarm(d.axis_word[i]->column, alarm::kIllegalOffsetValue, "work offset value out of range"));
          if (inc) v += store.work(index)[static_cast<size_t>(i)];
          p.work_writes[static_cast<size_t>(p.work_write_count++)] = {index, i, v};
        }
        return done(true);
      }
      if (l == 1 || (l >= 10 && l <= 13)) {
        long pn = 0;
        if (!pw)
          return done(alarm(d.g0_col, alarm::kIllegalG10, "G10 L" + std::to_string(l) + " needs P (offset number)"));
        if (!int_word(pw, "offset number P", 1, offsets::kMaxTools, pn)) return done(false);
        const ResolvedWord* rw = d.word('R');
        if (!rw)
          return done(alarm(d.g0_col, alarm::kIllegalG10, "G10 L" + std::to_string(l) + " needs R (offset value)"));
        double v = length_mm(*rw, m);
        if (std::abs(v) > 9999.0)
          return done(alarm(rw->column, alarm::kIllegalOffsetValue, "offset value out of range"));
        // L1 / L10 H geometry, L11 H wear, L12 D geometry, L13 D wear
        static constexpr ToolField kByL[] = {ToolField::HGeometry, ToolField::HWear, ToolField::DGeometry,
                                             ToolField::DWear};
        const ToolField field = l == 1 ? ToolField::HGeometry : kByL[l - 10];
        const double old = tool_field(store.tool(static_cast<int>(pn)), field);
        if (inc) v += old;
        p.has_tool_write = true;
        p.tool_write = {static_cast<int>(pn), field, v};
        return done(true);
      }
      return done(alarm(lw->column, alarm::kIllegalG10,
                        "G10 L" + std::to_string(l) + " is not supported (L2, L20, L1, L10-L13)"));
    }
    case g::kG52: {  // local coordinate system: always absolute values
      for (int i = 0; i < machine.axis_count(); ++i)
        if (d.axis_word[i]) p.frame.g52[static_cast<size_t>(i)] = axis_value(i, *d.axis_word[i], m);
      return done(true);
    }
    case g::kG92: {
      for (int i = 0; i < machine.axis_count(); ++i) {
        if (!d.axis_word[i]) continue;
        double w = to_work(i, p.q(i), m, p.frame);
        p.frame.g92[static_cast<size_t>(i)] += w - axis_value(i, *d.axis_word[i], m);
      }
      return done(true);
    }
    case g::kG53: {  // one-shot machine coordinates, rapid, absolute
      if (!d.any_axis) return done(true);
      kin::Joints target = p.q;
      for (int i = 0; i < machine.axis_count(); ++i)
        if (d.axis_word[i]) target(i) = axis_value(i, *d.axis_word[i], m);
      return done(plan_motion(p, 0, target, nullptr, nullptr, nullptr, nullptr, d.g0_col));
    }
    case g::kG39:  // corner arc under cutter compensation (corner_arc.cpp)
      return corner_arc(d, p);
    case g::kG28:  // reference returns via the intermediate point (reference.cpp)
    case g::kG30:
      return reference_return(d, p);
    default:
      break;
  }
  return Step::Next;
}

// STEP 10: the motion of the block: G31, a five-axis mode's planning, or
// plan_motion (G00-G03).
bool Controller::Impl::plan_block_motion([[maybe_unused]] const Block& b, Decoded& d, BlockPlan& p) {
  ModalState& m = p.modal;
  // G31: a linear move at F in the current mode that stops where the skip
  // signal comes on; group 01 is not changed by it.
  const bool skip_move = d.g0 == g::kG31;
  const int saved_motion = m.motion;
  if (skip_move) {
    for (int i = 0; i < machine.axis_count(); ++i)
      if (d.axis_word[i] && machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
        return alarm(d.axis_word[i]->column, alarm::kSkipFormat,
                     "G31 moves the linear axes only; " + machine.axes[static_cast<size_t>(i)].name +
                         " cannot move in a skip block");
    for (char l : {'I', 'J', 'K', 'R'})
      if (const ResolvedWord* w = d.word(l))
        return alarm(w->column, alarm::kSkipFormat, std::string("G31 takes X Y Z and F only, not ") + l);
    if (!d.any_axis) return alarm(d.g0_col, alarm::kSkipFormat, "G31 needs an end point (X, Y or Z)");
    if (m.cutter != g::kG40) return alarm(d.g0_col, alarm::kSkipFormat, "G31 is not allowed under cutter compensation");
    m.motion = g::kG01;
  }
  if (m.canned != g::kG80 && !skip_move) {  // canned cycle mode (cycles.cpp)
    const Step cs = plan_cycle(b, d, p);
    if (cs != Step::Next) return cs == Step::Done;
  }
  auto done = [&](bool ok) {
    if (!skip_move) return ok;
    m.motion = saved_motion;
    return ok && finish_skip(p, d.g0_col);
  };

  // ---- motion of group 01 in the five-axis modes ----
  if (!std::holds_alternative<five_axis::Dpp>(m.five_axis)) {
    const ModeWords w{d.axis_word, d.word('I'), d.word('J'),
                      d.word('K'), d.word('R'), words.empty() ? 1 : words.front().column};
    const five_axis::Tcp* tcp = std::get_if<five_axis::Tcp>(&m.five_axis);
    bool any5 = d.any_axis || ((m.motion == g::kG02 || m.motion == g::kG03) && (w.i || w.j || w.k || w.r)) ||
                (tcp && tcp->code == g::kG43_5 && (w.i || w.j || w.k));
    if (!any5) return true;
    return done(std::visit(
        [&](auto& mode) {
          if constexpr (std::is_same_v<std::decay_t<decltype(mode)>, five_axis::Dpp>)
            return true;  // not reached: DPP plans below
          else
            return plan_in_mode(p, mode, w);
        },
        m.five_axis));
  }

  // ---- motion of group 01 ----
  bool arc = m.motion == g::kG02 || m.motion == g::kG03;
  const ResolvedWord* iw = d.word('I');
  const ResolvedWord* jw = d.word('J');
  const ResolvedWord* kw = d.word('K');
  const ResolvedWord* rw = d.group_code[16] == g::kG68 ? nullptr : d.word('R');
  bool arc_words = arc && (iw || jw || kw || rw);
  if (!d.any_axis && !arc_words) return true;
  kin::Joints prog = m.distance == g::kG91 ? incremental_base(m, p.q, p.frame) : program_position(m, p.q, p.frame);
  const kin::Joints base = prog;
  for (int i = 0; i < machine.axis_count(); ++i) {
    if (!d.axis_word[i]) continue;
    double v = axis_value(i, *d.axis_word[i], m);
    prog(i) = m.distance == g::kG91 ? prog(i) + v : v;
  }
  if (!polar_point(d, p, base, prog)) return false;
  program_to_work(m, prog);
  const kin::Joints target = to_machine(prog, m, p.frame);
  int col = words.empty() ? 1 : words.front().column;
  if (arc && !iw && !jw && !kw && !rw)
    return alarm(d.group_col[1] > 0 ? d.group_col[1] : col, alarm::kNoCircleRadius,
                 "G02/G03 needs I/J/K or R; none given");
  int kind = m.motion;  // a mirrored plane (G51.1, negative G51 scale) reverses the arc
  const auto [pa, pb] = plane_axes(m);
  if (arc && pa >= 0 && pb >= 0 && plane_flipped(m, pa, pb)) kind = kind == g::kG02 ? g::kG03 : g::kG02;
  return done(plan_motion(p, kind, target, iw, jw, kw, rw, col));
}

}  // namespace pivot::interp

// Program flow: GOTO, WHILE/END, M98/M99, G65 over streamed files; run_file().

#include "controller_impl.hpp"

namespace pivot::interp {

// ------------------------------------------------------------------------
// Program flow

const std::unordered_map<long, SourcePosition>* Controller::Impl::index_file(const std::string* file) {
  auto known = flow.program_index.find(file);
  if (known != flow.program_index.end()) return &known->second;
  LineReader r;
  if (!r.open(*file)) return nullptr;
  auto& idx = flow.program_index[file];
  std::string_view line;
  while (r.next(line) == LineReader::Status::Ok) {
    LineLabel lab = scan_label(line);
    if (lab.o >= 0 && !idx.count(lab.o)) idx[lab.o] = r.position();
  }
  return &idx;
}

bool Controller::Impl::find_program(long number, const std::string*& file, SourcePosition& pos) {
  const std::string* here = flow.frames.back().file;
  const SeqKey key{here, -1, number};
  auto hit = flow.call_cache.find(key);
  if (hit != flow.call_cache.end()) {
    file = hit->second.file;
    pos = hit->second.pos;
    return true;
  }
  bool found = false;
  if (const auto* idx = index_file(here)) {
    auto it = idx->find(number);
    if (it != idx->end()) {
      file = here;
      pos = it->second;
      found = true;
    }
  }
  if (!found) {
    ProgramLibrary& lib = flow.library ? *flow.library : flow.file_library;
    if (std::optional<std::string> path = lib.find(number)) {
      file = intern(*path);
      const auto* idx = index_file(file);
      if (idx) {
        auto it = idx->find(number);
        pos = it != idx->end() ? it->second : SourcePosition{0, 1};
        found = true;
      }
    }
  }
  if (found) flow.call_cache.emplace(key, Found{file, pos});
  return found;
}

bool Controller::Impl::open_frame(const std::string* file, long program, Frame& f, int column) {
  auto idle = flow.idle_readers.find(file);
  if (idle != flow.idle_readers.end() && !idle->second.empty()) {
    f.reader = std::move(idle->second.back());
    idle->second.pop_back();
  } else {
    f.reader = std::make_unique<LineReader>();
    if (!f.reader->open(*file))
      return alarm(column, alarm::kProgramNotFound, "cannot open " + *file + ": " + std::strerror(errno));
  }
  f.file = file;
  f.program_number = program;
  return true;
}

bool Controller::Impl::call(const Block&, long program, long repeat, bool macro, int column) {
  if (static_cast<int>(flow.frames.size()) > options.max_call_depth)
    return alarm(column, alarm::kNestingTooDeep,
                 "subprogram/macro calls nested deeper than " + std::to_string(options.max_call_depth));
  if (macro && vars.level + 1 > options.max_macro_levels)
    return alarm(column, alarm::kNestingTooDeep,
                 "G65 macro calls nested deeper than " + std::to_string(options.max_macro_levels) + " levels");
  // Macro arguments are evaluated in the caller's context, before the level changes.
  std::array<Value, 33> args;
  for (Value& a : args) a = Value{0, true};
  if (macro) {
    // Argument specification I (letter -> #n) and II (I J K triples from #4).
    static constexpr int kSpecI[26] = {1, 2, 3, 7,  8,  9,  0,  11, 4,  5,  6,  0,  13,
                                       0, 0, 0, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26};
    int triple = 0, last_ijk = -1;
    for (const ResolvedWord& w : words) {
      char l = w.letter;
      if (l == 'G' || l == 'P' || l == 'L' || &w == g_call_word) continue;  // the calling G / M code too
      if (l == 'N' || l == 'O')
        return alarm(w.column, alarm::kIllegalArgument, std::string(1, l) + " cannot be a G65 argument");
      double v = w.value;
      bool length_like = is_axis_letter(l) || l == 'I' || l == 'J' || l == 'K' || l == 'R' || l == 'Q';
      if (!w.has_decimal && !options.pocket_calculator && length_like) {
        bool angle = l == 'A' || l == 'B' || l == 'C';
        v *= angle ? options.increment_deg : inch(modal) ? options.increment_inch : options.increment_mm;
      }
      int var;
      if (l == 'I' || l == 'J' || l == 'K') {
        int pos_ijk = l - 'I';
        if (pos_ijk <= last_ijk) ++triple;
        last_ijk = pos_ijk;
        if (triple >= 10) return alarm(w.column, alarm::kIllegalArgument, "more than 10 I J K argument sets");
        var = 4 + 3 * triple + pos_ijk;
      } else {
        var = kSpecI[l - 'A'];
        if (var == 0) return alarm(w.column, alarm::kIllegalArgument, std::string(1, l) + " cannot be a G65 argument");
      }
      args[static_cast<size_t>(var - 1)] = Value{v, false};
    }
  }
  const std::string* path = nullptr;
  SourcePosition pos;
  if (!find_program(program, path, pos))
    return alarm(column, alarm::kProgramNotFound,
                 "program O" + std::to_string(program) +
                     " not found (searched this file, the program's folder and --program-path)");
  Frame f;
  if (!open_frame(path, program, f, column)) return false;
  f.program_start = pos;
  f.repeat = repeat;
  f.macro = macro;
  f.reader->seek(pos);
  if (macro) vars.locals[static_cast<size_t>(++vars.level)] = args;
  flow.frames.push_back(std::move(f));
  return true;
}

bool Controller::Impl::find_sequence(Frame& f, long n, SourcePosition& out) {
  const SeqKey key{f.file, f.program_start.offset, n};
  auto it = flow.goto_cache.find(key);
  if (it != flow.goto_cache.end()) {
    out = it->second;
    return true;
  }
  SourcePosition here = f.reader->position();
  std::string_view line;
  // Forward from here to the end of this program, then from its start.
  auto scan = [&](SourcePosition from, int64_t stop) {
    f.reader->seek(from);
    for (;;) {
      SourcePosition at = f.reader->position();
      if (stop >= 0 && at.offset >= stop) return false;
      if (f.reader->next(line) != LineReader::Status::Ok) return false;
      LineLabel lab = scan_label(line);
      if (lab.tape_mark && at.offset > 0) return false;
      if (lab.o >= 0) return false;  // the next program in the file begins
      if (lab.n == n) {
        out = at;
        return true;
      }
    }
  };
  bool found = scan(here, -1) || scan(f.program_start, here.offset);
  f.reader->seek(here);
  if (found) flow.goto_cache[key] = out;
  return found;
}

bool Controller::Impl::skip_to_end(Frame& f, int id, int column) {
  std::vector<Diagnostic> scratch;
  Block b;
  std::string_view line;
  for (;;) {
    LineReader::Status st = f.reader->next(line);
    if (st != LineReader::Status::Ok) break;
    if (parse_block(line, f.reader->last_position().line, *f.file, b, scratch) && b.kind == StatementKind::End &&
        b.loop_id == id)
      return true;
    LineLabel lab = scan_label(line);
    if (lab.o >= 0 || lab.tape_mark) break;
  }
  return alarm(column, alarm::kMissingEnd, "WHILE ... DO" + std::to_string(id) + " has no END" + std::to_string(id));
}

bool Controller::Impl::flow_goto(long n, int column) {
  Frame& f = flow.frames.back();
  if (n < 1 || n > 99999999)
    return alarm(column, alarm::kIllegalSequenceNumber,
                 "GOTO " + std::to_string(n) + ": sequence number out of range 1..99999999");
  SourcePosition target;
  if (!find_sequence(f, n, target))
    return alarm(column, alarm::kSequenceNotFound,
                 "sequence number N" + std::to_string(n) + " not found in this program");
  if (target.offset <= f.reader->last_position().offset && !count_loop(column)) return false;
  // Leaving a loop drops it; jumping within the loop body keeps it.
  while (!f.loops.empty()) {
    const Loop& l = f.loops.back();
    bool inside = target.offset > l.start.offset && (l.end_offset < 0 || target.offset <= l.end_offset);
    if (inside && l.end_offset < 0 && target.offset > f.reader->last_position().offset) {
      // End not known yet: find it to decide whether the target is inside.
      SourcePosition save = f.reader->position();
      std::vector<Diagnostic>* keep = diags;
      std::vector<Diagnostic> scratch;
      diags = &scratch;
      bool found = skip_to_end(f, l.id, column);
      int64_t end = f.reader->last_position().offset;
      diags = keep;
      f.reader->seek(save);
      if (found) f.loops.back().end_offset = end;
      inside = found && target.offset <= end;
    }
    if (inside) break;
    f.loops.pop_back();
  }
  f.reader->seek(target);
  return true;
}

bool Controller::Impl::ret(long seq, int column) {
  Frame& f = flow.frames.back();
  if (flow.frames.size() == 1) {  // M99 in the main program: back to its start (or to N seq)
    if (!count_loop(column)) return false;
    f.loops.clear();
    if (seq >= 0) return flow_goto(seq, column);
    f.reader->seek(f.program_start);
    return true;
  }
  if (--f.repeat > 0) {
    if (!count_loop(column)) return false;
    f.loops.clear();
    f.reader->seek(f.program_start);
    return true;
  }
  if (f.macro) {
    for (Value& v : vars.locals[static_cast<size_t>(vars.level)]) v = Value{0, true};
    --vars.level;
  }
  release(f);
  flow.frames.pop_back();
  if (seq >= 0) {
    Frame& caller = flow.frames.back();
    SourcePosition target;
    if (!find_sequence(caller, seq, target))
      return alarm(column, alarm::kSequenceNotFound,
                   "M99 P" + std::to_string(seq) + ": N" + std::to_string(seq) + " not found in the calling program");
    caller.loops.clear();
    caller.reader->seek(target);
  }
  return true;
}

bool Controller::run_file(const std::string& path, MotionSink& sink, std::vector<Diagnostic>& diagnostics) {
  Impl& I = *impl_;
  I.diags = &diagnostics;
  I.run_sink = &sink;
  for (Frame& old : I.flow.frames) I.release(old);
  I.flow.frames.clear();
  I.flow.loop_count = 0;
  I.vars.level = 0;
  I.flow.since_clock = 0;
  I.flow.run_start_s = I.options.clock ? I.options.clock() : 0.0;
  I.refresh_g_calls();  // G-code macro calls (No. 6050-6059)
  {
    std::vector<std::string> folders{std::filesystem::path(path).parent_path().string()};
    folders.insert(folders.end(), I.options.program_path.begin(), I.options.program_path.end());
    I.flow.file_library.set_folders(std::move(folders));
  }
  {
    Frame f;
    I.current_file = nullptr;
    I.current_line = 0;
    I.current_tag = nullptr;  // a run starts untagged
    if (!I.open_frame(I.intern(path), -1, f, 0)) {
      diagnostics.back().where.file = path;
      return false;
    }
    f.program_start = {0, 1};
    I.flow.frames.push_back(std::move(f));
  }
  // The sink's output failed (a full disk under the trace): stop at this
  // block, not after the whole run.
  auto output_failed = [&] {
    return I.alarm(1, alarm::kOutputFailed,
                   "the motion output failed (disk full, an I/O error or its size limit): run stopped at this block");
  };
  Block block;
  BlockPlan plan;
  std::string_view line;
  bool seen_content = false;  // of the current main program
  std::vector<bool> frame_seen(1, false);
  long since_progress = 0;
  for (;;) {
    Frame& f = I.flow.frames.back();
    LineReader::Status st = f.reader->next(line);
    I.current_file = f.file;
    I.current_line = f.reader->last_position().line;
    if (st == LineReader::Status::TooLong) {
      I.current_line = f.reader->position().line;  // the line that does not fit
      return I.alarm(1, alarm::kBlockTooLong, "line longer than " + std::to_string(LineReader::kBufferSize) + " bytes");
    }
    if (st == LineReader::Status::IoError)
      return I.alarm(0, alarm::kProgramNotFound, std::string("read error: ") + std::strerror(errno));
    bool end_of_program = st == LineReader::Status::End;
    if (!end_of_program) {
      if (!parse_block(line, I.current_line, *f.file, block, diagnostics)) return false;
      if (block.tape_mark) {
        end_of_program =
            I.flow.frames.size() == 1 ? seen_content : f.reader->last_position().offset > f.program_start.offset;
        if (!end_of_program) continue;
      } else if (block.program_number >= 0) {
        bool own_header =
            f.reader->position().offset == f.program_start.offset || (I.flow.frames.size() == 1 && !seen_content);
        if (own_header) {
          I.current_o = block.program_number;
          if (I.flow.frames.size() == 1) f.program_start = f.reader->position();
        } else {
          end_of_program = true;  // the next program in the file begins
        }
        if (!end_of_program && block.empty) continue;
      }
    }
    if (end_of_program) {
      if (I.flow.frames.size() == 1) {
        if (!I.summary.ended_by_m30) I.warn(0, "program ended without M02/M30");
        if (!I.flush_cutter_comp(sink)) return false;  // G41 / G42 still holding a motion
        break;
      }
      std::string msg = "O";
      msg += std::to_string(f.program_number);
      msg += " ended without M99; returning";
      I.warn(0, std::move(msg));
      if (!I.ret(-1, 0)) return false;
      continue;
    }
    if (block.skip_level > 0 && I.options.block_skip[static_cast<size_t>(block.skip_level)]) continue;
    if (block.n_number >= 0) I.current_n = block.n_number;
    if (!block.tag.empty()) {
      I.current_tag = I.intern(block.tag);
      I.current_tag_line = block.line;
    }
    if (block.empty) continue;
    if (I.flow.frames.size() == 1) seen_content = true;
    ++I.summary.blocks;
    if (!I.check_clock(1)) return false;
    if (I.options.progress && ++since_progress >= 65536) {
      since_progress = 0;
      I.options.progress(I.flow.frames.front().reader->consumed(), I.flow.frames.front().reader->size());
    }
    switch (block.kind) {
      case StatementKind::Assign:
      case StatementKind::IfThen: {
        if (block.kind == StatementKind::IfThen) {
          Value cond;
          if (!I.eval(block, block.cond, cond)) return false;
          if (cond.v == 0.0 || cond.null) continue;
        }
        int n = 0;
        if (!I.eval_index(block, block.lhs, block.statement_column, n)) return false;
        Value v;
        if (!I.eval(block, block.rhs, v)) return false;
        if (n == 3000) {
          long long code = -1;
          if (v.null || !to_integer(v.v, code) || code < 0 || code > 999)
            return I.alarm(block.statement_column, alarm::kArgumentOutOfRange, "#3000 alarm number must be 0..999");
          std::string msg = block.first_comment.empty() ? "user macro alarm" : block.first_comment;
          return I.alarm(block.statement_column, ("MC" + std::to_string(3000 + code)).c_str(), msg);
        }
        if (n == 3006) {  // stop with message: no operator to press cycle start, so the run ends here
          int code = static_cast<int>(round_half_away(v.v));
          if (v.null || code < 0 || code > 9999)
            return I.alarm(block.statement_column, alarm::kArgumentOutOfRange, "#3006 message number must be 0..9999");
          std::string msg = "#3006 stop " + std::to_string(code) + ": " +
                            (block.first_comment.empty() ? std::string("(no message)") : block.first_comment);
          if (!I.options.resume_after_message_stop)
            return I.alarm(block.statement_column, alarm::kMessageStop, msg + " (pivot run --resume-3006 goes on)");
          I.warn(block.statement_column, msg + "; resumed");
          continue;
        }
        if (!I.write_var(n, v, block.statement_column)) return false;
        continue;
      }
      case StatementKind::IfGoto:
      case StatementKind::Goto: {
        if (block.kind == StatementKind::IfGoto) {
          Value cond;
          if (!I.eval(block, block.cond, cond)) return false;
          if (cond.v == 0.0 || cond.null) continue;
        }
        Value t;
        if (!I.eval(block, block.target, t)) return false;
        long long target = -1;
        if (!to_integer(t.v, target))
          return I.alarm(block.statement_column, alarm::kIllegalSequenceNumber,
                         "GOTO " + format_value(t.v) + ": not a sequence number");
        if (!I.flow_goto(static_cast<long>(target), block.statement_column)) return false;
        continue;
      }
      case StatementKind::While: {
        for (const Loop& l : f.loops)
          if (l.id == block.loop_id && l.start.offset != f.reader->last_position().offset)
            return I.alarm(
                block.statement_column, alarm::kIllegalLoopNumber,
                "DO" + std::to_string(block.loop_id) + " is already open (nested loops need different numbers)");
        bool go = true;
        if (block.cond >= 0) {
          Value cond;
          if (!I.eval(block, block.cond, cond)) return false;
          go = !(cond.v == 0.0 || cond.null);
        }
        if (go) {
          if (f.loops.size() >= 3 && f.loops.back().start.offset != f.reader->last_position().offset)
            return I.alarm(block.statement_column, alarm::kIllegalLoopNumber, "loops nested deeper than 3");
          if (f.loops.empty() || f.loops.back().start.offset != f.reader->last_position().offset)
            f.loops.push_back(Loop{block.loop_id, f.reader->last_position(), -1});
        } else {
          if (!f.loops.empty() && f.loops.back().start.offset == f.reader->last_position().offset) f.loops.pop_back();
          if (!I.skip_to_end(f, block.loop_id, block.statement_column)) return false;
        }
        continue;
      }
      case StatementKind::End: {
        if (f.loops.empty() || f.loops.back().id != block.loop_id)
          return I.alarm(block.statement_column, alarm::kMissingEnd,
                         "END" + std::to_string(block.loop_id) + " without a matching WHILE ... DO" +
                             std::to_string(block.loop_id));
        f.loops.back().end_offset = f.reader->last_position().offset;
        if (!I.count_loop(block.statement_column)) return false;
        f.reader->seek(f.loops.back().start);
        continue;
      }
      case StatementKind::Popen:
        I.dev.print_open = true;
        if (I.dev.printer) I.dev.printer->open();
        continue;
      case StatementKind::Pclos:
        if (I.dev.print_open && I.dev.printer) I.dev.printer->close();
        I.dev.print_open = false;
        continue;
      case StatementKind::Dprnt:
        if (!I.dprnt(block)) return false;
        continue;
      case StatementKind::Nc:
        break;
    }
    // NC block: G65 / M98 / M99 are program flow, the rest is a transaction.
    if (!I.prepare(block, plan)) return false;
    // What the block executes: under G41 / G42 the compensator's released
    // motions (one block late, corner arcs added), not the planned ones.
    if (!I.motion_guard((plan.comp_out.routed ? plan.comp_out.count : plan.motion_count) + plan.cycle.motions))
      return false;
    if (plan.plain) {  // axis words, G00 / G01 and F only (plain.cpp): no program flow to look for
      I.commit(plan, sink);
      if (sink.failed()) return output_failed();
      continue;
    }
    const ResolvedWord* pw = nullptr;
    const ResolvedWord* lw = nullptr;
    bool g65 = false, m98 = false, m99 = false;
    int flow_col = 0;
    long m_call = -1;  // an M code of No. 6071-6079: calls O9001-O9009
    for (const ResolvedWord& w : I.words)
      if (w.letter == 'G' && std::abs(w.value - 65.0) < 1e-9) {
        g65 = true;
        flow_col = w.column;
      }
    for (const ResolvedWord& w : I.words) {
      if (w.letter == 'P') pw = &w;
      if (w.letter == 'L') lw = &w;
      if (g65 || w.letter != 'M') continue;  // in a G65 block M is an argument
      if (std::lround(w.value) == 98) {
        m98 = true;
        flow_col = w.column;
      }
      if (std::lround(w.value) == 99) {
        m99 = true;
        flow_col = w.column;
      }
      // Inside the called subprogram the same M code is an ordinary M code (Fanuc).
      if (long prog = I.options.m_codes.subprogram(static_cast<int>(std::lround(w.value))); prog >= 0 && !f.by_m_code) {
        m_call = prog;
        flow_col = w.column;
      }
    }
    if (I.g_call_program >= 0) {  // a G code of No. 6050-6059: G65 P90xx with the block's words
      g65 = true;
      flow_col = I.g_call_word->column;
    }
    if (m_call >= 0 && !m98 && !m99) {
      I.commit(plan, sink);
      if (!I.call(block, m_call, 1, false, flow_col)) return false;
      I.flow.frames.back().by_m_code = true;
      continue;
    }
    if (g65 || m98) {
      const bool by_g = I.g_call_program >= 0;
      if (!pw && !by_g)
        return I.alarm(flow_col, alarm::kProgramNotFound,
                       std::string(g65 ? "G65" : "M98") + " needs P (program number)");
      long prog = by_g ? I.g_call_program : std::lround(pw->value), repeat = 1;
      if (lw)
        repeat = std::lround(lw->value);
      else if (m98 && prog > 9999 && !pw->from_expr) {
        repeat = prog / 10000;
        prog %= 10000;
      }  // M98 P LLLLPPPP
      if (!by_g && (prog < 1 || prog > 99999999 || (pw->has_decimal && !pw->from_expr)))
        return I.alarm(pw->column, alarm::kProgramNotFound, "bad program number P");
      if (repeat < 0 || repeat > 9999)
        return I.alarm(lw ? lw->column : pw->column, alarm::kIllegalArgument, "repeat count L out of range 0..9999");
      I.commit(plan, sink);
      if (sink.failed()) return output_failed();
      if (repeat == 0) continue;
      if (!I.call(block, prog, repeat, g65, flow_col)) return false;
      I.flow.frames.back().by_g_code = by_g && !I.g_call_by_m;
      I.flow.frames.back().by_m_code = by_g && I.g_call_by_m;  // No. 6080-: M codes are ordinary inside
      continue;
    }
    I.commit(plan, sink);
    if (sink.failed()) return output_failed();
    if (m99) {
      long seq = pw ? std::lround(pw->value) : -1;
      if (!I.ret(seq, flow_col)) return false;
      continue;
    }
    if (plan.end_program) {
      I.summary.ended_by_m30 = true;
      break;
    }
  }
  if (I.options.progress)
    I.options.progress(I.flow.frames.front().reader->size(), I.flow.frames.front().reader->size());
  return true;
}

}  // namespace pivot::interp

// The dialect rules that `pivot run` (decode.cpp) and `pivot check` share:
// which G and M codes a block may carry, judged from the text alone.

#include "pivot/interp/dialect.hpp"
#include "pivot/interp/macro_calls.hpp"

#include <cstdio>

#include "controller_impl.hpp"

namespace pivot::interp {

namespace {
enum class GKind { NotAGCode, Unknown, NotSimulated, Simulated };
// What G`value` is (code x 10 in `code10`): no G code at all (negative, not
// a tenth), none this control has, one pivot does not simulate, or one it does.
GKind g_kind(double value, int& code10) {
  const double tenth = value * 10.0;
  code10 = static_cast<int>(std::lround(tenth));
  if (value < 0 || std::abs(tenth - code10) > 1e-6) return GKind::NotAGCode;
  const GInfo* g = find_g(code10);
  return !g ? GKind::Unknown : g->supported ? GKind::Simulated : GKind::NotSimulated;
}
}  // namespace

std::string g_code_problem(double value, const char*& code) {
  code = alarm::kImproperGCode;
  int code10 = 0;
  switch (g_kind(value, code10)) {
    case GKind::NotAGCode:
      return "G" + std::to_string(value) + " is not a G code";
    case GKind::Unknown:
      return gcode_name(code10) + " is not a G code of this control";
    case GKind::NotSimulated:
      return gcode_name(code10) + " is not available: pivot does not simulate it (see README)";
    case GKind::Simulated:
      break;
  }
  return {};
}

std::string g05_1_q_problem(bool present, double value, bool decimal_point, const char*& code) {
  code = alarm::kImproperGCode;
  if (!present) return "G05.1 needs Q1 (look-ahead on) or Q0 (off)";
  if (decimal_point) {
    code = alarm::kIllegalDecimal;
    return "G05.1 Q takes no decimal point";
  }
  if (value != 0.0 && value != 1.0) {
    char q[32];
    std::snprintf(q, sizeof q, "%g", value);
    return std::string("G05.1 Q") + q + ": Q1 (look-ahead on) or Q0 (off)";
  }
  return {};
}

std::string m_code_problem(int m, const MCodeTable& m_codes, const std::string& machine) {
  if (m_codes.knows(m)) return {};
  return "M" + std::to_string(m) + " is not an M code of machine " + machine + ": not in its m_codes list" +
         (m_codes.unknown == UnknownMCode::Alarm ? " (m_codes unknown: warning lets it pass)" : "");
}

bool check_block_text(const Block& b, const std::string& file, const MCodeTable& m_codes, const std::string& machine,
                      std::vector<Diagnostic>& out) {
  if (b.kind != StatementKind::Nc || b.words.empty()) return true;
  auto fail = [&](int column, const char* code, std::string msg) {
    out.push_back(Diagnostic{SourceLocation{file, b.line, column}, std::move(msg), code, Severity::Error});
    return false;
  };
  // One pass for what the checks below depend on, so that a block without
  // M codes, G05.1 or G04 (nearly every block of a CAM program) is not
  // walked again for each of them.
  bool g65 = false, g04 = false, literal_m = false;
  const Word* g05_1 = nullptr;   // the first literal G05.1
  const Word* last_q = nullptr;  // the block's last Q (literal or not)
  for (const Word& w : b.words) {
    if (w.letter == 'Q') last_q = &w;
    if (w.expr >= 0) continue;
    if (w.letter == 'G') {
      g65 = g65 || std::abs(w.literal - 65.0) < 1e-9;
      g04 = g04 || std::abs(w.literal - 4.0) < 1e-9;
      if (!g05_1 && std::abs(w.literal - 5.1) < 1e-9) g05_1 = &w;
    } else if (w.letter == 'M') {
      literal_m = true;
    }
  }
  int m_count = 0;
  for (const Word& w : b.words) {
    if (w.expr >= 0) continue;  // an expression's value needs the run
    if (w.letter == 'G') {
      if (g65 && std::abs(w.literal - 65.0) > 1e-9)
        return fail(w.column, alarm::kIllegalArgument, "G cannot be a G65 argument");
      if (int code10 = 0; g_kind(w.literal, code10) == GKind::Simulated) continue;  // no message to build
      const char* code = nullptr;
      std::string msg = g_code_problem(w.literal, code);
      if (!msg.empty()) return fail(w.column, code, std::move(msg));
    } else if (w.letter == 'M' && !g65) {
      if (w.has_decimal) return fail(w.column, alarm::kIllegalDecimal, "M code takes no decimal point");
      if (w.literal < 0) return fail(w.column, alarm::kIllegalNegative, "M code cannot be negative");
      if (++m_count > 3) return fail(w.column, alarm::kTooManyMCodes, "more than three M codes in one block");
    }
  }
  // M codes outside the machine's list come after the block's decode (as in run).
  if (literal_m && !g65 && m_codes.unknown == UnknownMCode::Alarm)
    for (const Word& w : b.words)
      if (w.letter == 'M' && w.expr < 0) {
        std::string msg = m_code_problem(static_cast<int>(std::lround(w.literal)), m_codes, machine);
        if (!msg.empty()) return fail(w.column, alarm::kUnknownMCode, std::move(msg));
      }
  if (g05_1 && !(last_q && last_q->expr >= 0)) {  // G05.1 needs Q0 or Q1 (as in run); an expression Q needs the run
    const Word* q = last_q;
    const char* code = nullptr;
    std::string msg = g05_1_q_problem(q != nullptr, q ? q->literal : 0.0, q && q->has_decimal, code);
    if (!msg.empty()) return fail(q ? q->column : g05_1->column, code, std::move(msg));
  }
  if (g04)
    for (const Word& w : b.words)
      if (w.letter == 'P' && w.expr < 0 && w.has_decimal)
        return fail(w.column, alarm::kIllegalDecimal, "G04 P is in milliseconds and takes no decimal point");
  return true;
}

namespace {
long call_of(const std::array<double, 10>& codes, double code, long first_program) {
  for (size_t k = 0; k < codes.size(); ++k)
    if (codes[k] > 0 && std::abs(code - codes[k]) < 1e-9) return first_program + static_cast<long>(k);
  return -1;
}
}  // namespace

long MacroCallCodes::g_program(double code) const { return call_of(g, code, 9010); }
long MacroCallCodes::m_program(double code) const { return call_of(m, code, 9020); }

bool macro_call_block(const Block& b, const MacroCallCodes& codes, MacroCallBlock& out) {
  out = MacroCallBlock{};
  if (b.kind != StatementKind::Nc) return false;
  const Word* call = nullptr;
  bool g65 = false, by_m = false;
  for (const Word& w : b.words)
    if (w.letter == 'G' && w.expr < 0) {
      g65 = g65 || std::abs(w.literal - 65.0) < 1e-9;
      if (!call && codes.g_program(w.literal) >= 0) call = &w;
    }
  if (!call && !g65)
    for (const Word& w : b.words)
      if (w.letter == 'M' && w.expr < 0 && codes.m_program(w.literal) >= 0) {
        call = &w;
        by_m = true;
        break;
      }
  if (!call) return false;
  out.program = by_m ? codes.m_program(call->literal) : codes.g_program(call->literal);
  out.column = call->column;
  for (const Word& w : b.words)
    if (w.letter == 'G' && &w != call) {  // as decode.cpp: the calling code and G65 cannot share a block
      out.problem = std::string("G cannot be an argument of the ") + (by_m ? "M" : "G") + "-code macro call " +
                    (by_m ? "M" : "G") + format_value(call->literal) + " (No. " +
                    std::to_string((by_m ? 6080 - 9020 : 6050 - 9010) + out.program) + ")";
      out.problem_column = w.column;
      break;
    }
  return true;
}

std::string Controller::Impl::newcomer_hint(bool overtravel) const {
  std::string hint;
  if (overtravel) {
    bool zero = true;
    for (int a = 0; a < machine.axis_count(); ++a)
      zero = zero && store.work(modal.work_index)[static_cast<size_t>(a)] == 0.0 &&
             store.work(offsets::kExternal)[static_cast<size_t>(a)] == 0.0;
    bool h_zero = true;  // no tool length stored at all: the offsets were never loaded
    for (int t = 1; t <= offsets::kMaxTools && h_zero; ++t)
      h_zero = store.tool(t).h_geometry_mm == 0.0 && store.tool(t).h_wear_mm == 0.0;
    if (zero && h_zero)
      hint += std::string("; the work offset (") + (modal.work == g::kG54_1 ? "G54.1" : gcode_name(modal.work)) +
              ") and every tool length (H) are still zero, so program zero is machine zero: load your offsets "
              "with --offsets FILE (pivot offsets set) or set them with G10 L2 / G10 L10 in the program";
  }
  if (saw_plain_length && !options.pocket_calculator)
    hint +=
        "; the program writes lengths without a decimal point, which are 0.001 mm increments (X1 = 0.001 "
        "mm); if it was written for pocket-calculator input, run with --pocket-calculator (No. 3401#0)";
  return hint;
}

}  // namespace pivot::interp

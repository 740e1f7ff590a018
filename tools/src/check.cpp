#include "pivot/app/check.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>
#include <set>

#include "pivot/app/run.hpp"
#include "pivot/interp/alarms.hpp"
#include "pivot/interp/block.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/interp/devices.hpp"
#include "pivot/interp/dialect.hpp"
#include "pivot/interp/macro_calls.hpp"
#include "pivot/interp/source.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/params/store.hpp"

namespace pivot::app {
namespace {

/// The machine's M-code list for the check (empty table: every M passes).
interp::MCodeTable m_codes_for(const CheckRequest& rq, std::string& machine_name, std::vector<Diagnostic>& diags,
                               bool& ok) {
  interp::MCodeTable t;
  std::string arg = rq.machine.empty() ? interp::Controller::machine_hint(rq.program) : rq.machine;
  if (arg.empty()) return t;
  const std::filesystem::path file = resolve_machine(arg, rq.program);
  if (file.empty()) {
    if (!rq.machine.empty()) {
      diags.push_back(Diagnostic{SourceLocation{rq.program, 0, 0},
                                 "machine '" + rq.machine + "' not found (a path, or a name in machines/)", "",
                                 Severity::Error});
      ok = false;
    }
    return t;
  }
  machines::LoadResult lr = machines::load(file);
  if (!lr.config) {
    diags.insert(diags.end(), lr.diagnostics.begin(), lr.diagnostics.end());
    ok = false;
    return t;
  }
  machine_name = lr.config->name;
  const machines::MachineConfig::MCodes& m = lr.config->m_codes;
  t.configured = m.configured;
  t.known = m.known;
  t.subprogram_calls = m.subprogram_calls;
  t.unknown = m.unknown_is_alarm ? interp::UnknownMCode::Alarm : interp::UnknownMCode::Warning;
  return t;
}

struct Call {
  long program;
  int line, column;
  std::string what;
};

}  // namespace

namespace {

/// The calls in `block` (source line `n`) whose program number is written
/// literally: M98 P, G65 P, M codes that call a subprogram.
void literal_calls(const interp::Block& block, int n, const interp::MCodeTable& m_codes, std::vector<Call>& calls) {
  const interp::Word* p = nullptr;
  const interp::Word* l = nullptr;
  bool g65 = false, m = false;
  int g65_col = 0;
  for (const interp::Word& w : block.words) {
    if (w.letter == 'P') p = &w;
    if (w.letter == 'L') l = &w;
    if (w.letter == 'M') m = true;
    if (w.letter == 'G' && w.expr < 0 && std::abs(w.literal - 65.0) < 1e-9) {
      g65 = true;
      g65_col = w.column;
    }
  }
  if (!m && !g65) return;  // nearly every block: no call
  for (const interp::Word& w : block.words) {
    if (w.letter != 'M' || w.expr >= 0 || g65) continue;
    const int m = static_cast<int>(std::lround(w.literal));
    if (m == 98 && p && p->expr < 0 && !p->has_decimal) {
      long prog = std::lround(p->literal);
      if (!l && prog > 9999) prog %= 10000;  // M98 P LLLLPPPP
      calls.push_back({prog, n, w.column, "M98"});
    } else if (long prog = m_codes.subprogram(m); prog >= 0) {
      calls.push_back({prog, n, w.column, "M" + std::to_string(m)});
    }
  }
  if (g65 && p && p->expr < 0 && !p->has_decimal) calls.push_back({std::lround(p->literal), n, g65_col, "G65"});
}

}  // namespace

bool check_program(const std::string& path, int max_errors, CheckResult& r, std::vector<Diagnostic>& diags) {
  CheckRequest rq;
  rq.program = path;
  rq.max_errors = max_errors;
  return check_program(rq, r, diags);
}

namespace {

/// The macro calls the request's parameter file makes (none without one);
/// false when the file is there but cannot be read.
bool macro_calls_for(const CheckRequest& rq, interp::MacroCallCodes& codes, std::vector<Diagnostic>& diags) {
  if (rq.params.empty() || !std::filesystem::exists(rq.params)) return true;  // run: parameters at defaults
  params::Store store;
  if (!store.load(rq.params, diags)) return false;
  for (int k = 0; k < 10; ++k) {
    codes.g[static_cast<size_t>(k)] = store.value(6050 + k);
    codes.m[static_cast<size_t>(k)] = store.value(6080 + k);
  }
  return true;
}

}  // namespace

bool check_program(const CheckRequest& rq, CheckResult& r, std::vector<Diagnostic>& diags) {
  const std::string& path = rq.program;
  interp::LineReader reader;
  if (!reader.open(path)) {
    diags.push_back(Diagnostic{SourceLocation{path, 0, 0}, std::string("cannot open: ") + std::strerror(errno), "",
                               Severity::Error});
    return false;
  }
  bool machine_ok = true;
  std::string machine_name;
  const interp::MCodeTable m_codes = m_codes_for(rq, machine_name, diags, machine_ok);
  if (!machine_ok) return false;
  interp::MacroCallCodes macro_calls;
  if (!macro_calls_for(rq, macro_calls, diags)) return false;
  const bool any_macro_call = !macro_calls.none();  // else no block is one (most parameter files)
  interp::MacroCallBlock mc;
  interp::Block block;
  std::string_view line;
  std::set<long> programs;  // O numbers in this file
  std::vector<Call> calls;  // literal M98 / G65 / M-code calls
  bool seen_content = false;
  const std::string machine_label = machine_name.empty() ? "this machine" : machine_name;  // once, not per block
  for (;;) {
    interp::LineReader::Status st = reader.next(line);
    if (st == interp::LineReader::Status::End) break;
    if (st != interp::LineReader::Status::Ok) {
      diags.push_back(Diagnostic{SourceLocation{path, reader.position().line, 1},
                                 st == interp::LineReader::Status::TooLong ? "line too long" : "read error", "",
                                 Severity::Error});
      ++r.errors;
      break;
    }
    ++r.lines;
    const int n = reader.last_position().line;
    if (!interp::parse_block(line, n, path, block, diags)) {
      if (++r.errors >= rq.max_errors) break;
      seen_content = true;
      continue;
    }
    if (block.tape_mark) {
      if (seen_content) break;  // the closing '%': nothing after it is read (as run)
      continue;
    }
    if (block.program_number >= 0) programs.insert(block.program_number);
    if (block.empty) continue;
    ++r.blocks;
    if (!block.words.empty() || block.kind != interp::StatementKind::Nc) seen_content = true;
    if (any_macro_call && interp::macro_call_block(block, macro_calls, mc)) {  // words are arguments
      if (!mc.problem.empty()) {
        diags.push_back(Diagnostic{SourceLocation{path, n, mc.problem_column}, mc.problem,
                                   interp::alarm::kIllegalArgument, Severity::Error});
        if (++r.errors >= rq.max_errors) break;
        continue;
      }
      calls.push_back({mc.program, n, mc.column, "macro call"});
      continue;
    }
    if (!interp::check_block_text(block, path, m_codes, machine_label, diags)) {
      if (++r.errors >= rq.max_errors) break;
      continue;
    }
    literal_calls(block, n, m_codes, calls);
  }
  r.bytes = reader.consumed();
  // Calls the run could not follow: not in this file, not in its folder or the program path.
  std::vector<std::string> folders{std::filesystem::path(path).parent_path().string()};
  folders.insert(folders.end(), rq.program_path.begin(), rq.program_path.end());
  interp::FileProgramLibrary library(folders);
  for (const Call& c : calls) {
    if (r.errors >= rq.max_errors) break;
    if (c.program < 1 || programs.count(c.program) || library.find(c.program)) continue;
    diags.push_back(Diagnostic{SourceLocation{path, c.line, c.column},
                               "program O" + std::to_string(c.program) +
                                   " not found (searched this file, the program's folder and --program-path)",
                               interp::alarm::kProgramNotFound, Severity::Error});
    ++r.errors;
  }
  return r.errors == 0;
}

}  // namespace pivot::app

// The everyday Fanuc dialect (docs/dialect.md), end to end through
// app::run_program and app::check_program as the CLI drives them. Each
// program checks its own results with "IF [...] THEN #3000 = n" (a user
// alarm when a value is not the hand-derived one), so a passing run is the
// assertion; the expected values are stated next to each program.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pivot/app/check.hpp"
#include "pivot/app/run.hpp"
#include "../support/machines.hpp"
#include "../support/support.hpp"

namespace fs = std::filesystem;
using pivot::test::read_file;
using pivot::test::TempDir;

namespace {

struct Ran {
  int code = -1;
  std::string err;
};

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

Ran run(const fs::path& program, const std::string& machine = "mill-3axis",
        const std::function<void(pivot::app::RunRequest&)>& tune = {}) {
  pivot::app::RunRequest rq;
  rq.program = program;
  rq.machine = machine;
  rq.quiet = true;
  rq.controller.max_loop_iterations = 10000;
  if (tune) tune(rq);
  std::ostringstream out, err;
  Ran r;
  r.code = pivot::app::run_program(rq, out, err);
  r.err = err.str();
  return r;
}

std::vector<std::string> check(const fs::path& program, const std::string& machine = "mill-3axis",
                               const std::string& params = {}) {
  pivot::app::CheckRequest rq;
  rq.program = program.string();
  rq.machine = machine;
  rq.params = params;
  pivot::app::CheckResult r;
  std::vector<pivot::Diagnostic> diags;
  (void)pivot::app::check_program(rq, r, diags);
  std::vector<std::string> out;
  for (const pivot::Diagnostic& d : diags)
    if (d.severity == pivot::Severity::Error) out.push_back(pivot::format(d));
  return out;
}

/// The "file:line:col: error: CODE" head of the first error line of stderr.
std::string first_error_head(const std::string& err) {
  std::istringstream s(err);
  std::string l;
  while (std::getline(s, l)) {
    size_t e = l.find(": error: ");
    if (e == std::string::npos) continue;
    size_t code_end = l.find(' ', e + 9);
    return l.substr(0, code_end);
  }
  return {};
}

/// mill-3axis with its m_codes block replaced by `m_codes_yaml` (and extra keys).
fs::path machine_with(const TempDir& dir, const std::string& extra) {
  std::string text = read_file(std::string(PIVOT_SOURCE_DIR) + "/machines/mill-3axis.yaml");
  size_t a = text.find("m_codes:");
  size_t b = text.find("\n\n", a);
  text = text.substr(0, a) + extra + text.substr(b);
  fs::path p = dir / "mill-custom.yaml";
  write(p, text);
  return p;
}

constexpr const char* kOffsets = "G21 G90 G17\nG10 L2 P1 X-200. Y-150. Z-300.\nG54\n";

/// check (its errors `c`) accepts what run (`r`) accepts, and rejects what
/// it rejects with run's first error (file:line:col: error: CODE).
void expect_same_acceptance(const std::string& name, const Ran& r, const std::vector<std::string>& c) {
  const std::string head = first_error_head(r.err);
  if (r.code == 0) {
    EXPECT_TRUE(c.empty()) << name << ": run accepts, check says " << c.front();
    return;
  }
  ASSERT_FALSE(head.empty()) << name << ": " << r.err;
  ASSERT_FALSE(c.empty()) << name << ": run rejects (" << head << "), check accepts";
  EXPECT_EQ(c.front().substr(0, head.size()), head) << name;
}

TEST(Dialect, IsoProgramNumbersAreOPrograms) {
  TempDir d;
  // ':2000' heads a subprogram like O2000; M98 P2000 finds it.
  write(d / "p.nc", std::string("%\n:1000 (ISO PROGRAM NUMBER)\n") + kOffsets +
                        "#100 = 0\nM98 P2000\nM98 P2000\nIF [#100 NE 2] THEN #3000 = 1 (CALLS)\n"
                        "IF [#4115 NE 1000] THEN #3000 = 2 (O NUMBER)\nM30\n:2000\n#100 = #100 + 1\nM99\n%\n");
  Ran r = run(d / "p.nc");
  EXPECT_EQ(r.code, 0) << r.err;
}

TEST(Dialect, NothingIsReadAfterTheClosingPercent) {
  TempDir d;
  write(d / "p.nc", std::string("%\nO1\n") + kOffsets + "G0 X1. Y1. Z1.\nM30\n%\nthis is not NC $$$ (\n");
  EXPECT_EQ(run(d / "p.nc").code, 0);
  EXPECT_TRUE(check(d / "p.nc").empty());
}

TEST(Dialect, UnknownMCodeAlarmsOrWarnsByTheMachineKey) {
  TempDir d;
  write(d / "p.nc", std::string(kOffsets) + "M61\nM61\nM30\n");
  Ran r = run(d / "p.nc");  // mill-3axis lists no M61
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("p.nc:4:1: error: PV0015 M61 is not an M code of machine mill-3axis"), std::string::npos)
      << r.err;
  fs::path warn = machine_with(d, "m_codes:\n  known: [3, 5, 6]\n  unknown: warning\n");
  r = run(d / "p.nc", warn.string());
  EXPECT_EQ(r.code, 0) << r.err;
  size_t first = r.err.find("warning: M61 is not an M code");
  EXPECT_NE(first, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("warning: M61", first + 1), std::string::npos) << "warned once per code:\n" << r.err;
  // Without the key every M code passes (machines written before the key).
  fs::path none = machine_with(d, "");
  EXPECT_EQ(run(d / "p.nc", none.string()).code, 0);
}

TEST(Dialect, MCodeCallsItsSubprogramAndIsOrdinaryInside) {
  TempDir d;
  // No. 6071 = 60: M60 calls O9001. Inside O9001, M60 is an ordinary M code
  // (no second call): two M60 in the main program make #100 = 2, not a loop.
  fs::path m = machine_with(d, "m_codes:\n  known: [3, 5, 6]\n  subprogram_calls: [60]\n");
  write(d / "O9001.nc", "O9001 (PALLET CHANGE)\n#100 = #100 + 1\nM60\nM99\n");
  write(d / "p.nc", std::string(kOffsets) + "#100 = 0\nM60\nM60\nIF [#100 NE 2] THEN #3000 = 1 (M60 CALLS)\nM30\n");
  Ran r = run(d / "p.nc", m.string());
  EXPECT_EQ(r.code, 0) << r.err;
  fs::remove(d / "O9001.nc");
  r = run(d / "p.nc", m.string());
  EXPECT_NE(r.err.find("PS0076 program O9001 not found"), std::string::npos) << r.err;
}

TEST(Dialect, WritableSystemVariables) {
  TempDir d;
  // #3011 / #3012 from the injected date; #3002 hours writable; #3003 /
  // #3004 hold their bits; output signals: #1101 = 1 sets bit 1 of #1132 (2),
  // #1133 = 5 sets UO100 and UO102 (5).
  write(d / "p.nc", std::string(kOffsets) +
                        "IF [#3011 NE 20260102] THEN #3000 = 1 (DATE)\n"
                        "IF [#3012 NE 134500] THEN #3000 = 2 (TIME)\n"
                        "#3002 = 2.\nIF [#3002 LT 2.] THEN #3000 = 3 (TIMER)\nIF [#3002 GT 2.001] THEN #3000 = 3 (T)\n"
                        "#3003 = 3\n#3004 = 7\nIF [[#3003 + #3004] NE 10] THEN #3000 = 4 (CONTROL)\n"
                        "#1101 = 1\nIF [#1132 NE 2] THEN #3000 = 5 (SIGNAL)\nIF [#1101 NE 1] THEN #3000 = 5 (S)\n"
                        "#1133 = 5\nIF [#1133 NE 5] THEN #3000 = 6 (WORD)\nM30\n");
  Ran r = run(d / "p.nc", "mill-3axis", [](pivot::app::RunRequest& rq) {
    rq.controller.date_time = [] { return pivot::interp::DateTime{20260102, 134500}; };
  });
  EXPECT_EQ(r.code, 0) << r.err;
  write(d / "q.nc", std::string(kOffsets) + "#1100 = 2\nM30\n");
  EXPECT_NE(run(d / "q.nc").err.find("PS0119 #1100 is one output signal: 0 or 1"), std::string::npos);
  write(d / "q.nc", std::string(kOffsets) + "#1003 = 1\nM30\n");
  EXPECT_NE(run(d / "q.nc").err.find("PS0116 variable #1003 is read-only"), std::string::npos);
}

TEST(Dialect, InputSignalsComeFromTheMachineFile) {
  TempDir d;
  // UI003 and UI031 on: #1003 = 1, #1032 = 2^3 + 2^31 = 2147483656; UI105: #1033 = 32.
  fs::path m = machine_with(d, "interface_signals: {UI003: 1, UI031: 1, UI105: 1, UI200: 0}\n");
  write(d / "p.nc", std::string(kOffsets) +
                        "IF [#1003 NE 1] THEN #3000 = 1 (BIT)\nIF [#1002 NE 0] THEN #3000 = 2 (BIT)\n"
                        "IF [#1032 NE 2147483656] THEN #3000 = 3 (WORD)\nIF [#1033 NE 32] THEN #3000 = 4 (WORD)\n"
                        "IF [#1034 NE 0] THEN #3000 = 5 (WORD)\nM30\n");
  Ran r = run(d / "p.nc", m.string());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(run(d / "p.nc").code, 1);  // default: all zero
  fs::path bad = machine_with(d, "interface_signals: {UI032: 1}\n");
  r = run(d / "p.nc", bad.string());
  EXPECT_NE(r.err.find("unknown key 'UI032' in interface_signals"), std::string::npos) << r.err;
}

TEST(Dialect, ExtendedCommonVariablesNeedTheMachineKey) {
  TempDir d;
  write(d / "p.nc", std::string(kOffsets) +
                        "IF [#100005 NE #0] THEN #3000 = 1 (STARTS NULL)\n#100005 = 2.5\n#199999 = 1.\n"
                        "IF [[#100005 + #199999] NE 3.5] THEN #3000 = 2 (VALUE)\nM30\n");
  Ran r = run(d / "p.nc");
  EXPECT_NE(r.err.find("PS0115 variable #100005 is an extended common variable"), std::string::npos) << r.err;
  fs::path m = machine_with(d, "extended_common_variables: true\n");
  EXPECT_EQ(run(d / "p.nc", m.string()).code, 0);
}

TEST(Dialect, G54_1P49ToP300NeedTheMachineKey) {
  TempDir d;
  // G10 L20 P300 sets G54.1 P300, whose X is #14001 + 20 * 299 = #19981 (Y
  // #19982); G54.1 P300 G0 X0 Y0 then stands on machine (-12.5, 7) (#5021,
  // #5022) and #4130 reads 300. P1-P48 keep #7001-: P48 X is #7941.
  write(d / "p.nc",
        "G21 G90 G17\nG10 L20 P300 X-12.5 Y7.\nG10 L20 P48 X3.\n"
        "IF [#19981 NE -12.5] THEN #3000 = 1 (WIDE X)\nIF [#19982 NE 7.] THEN #3000 = 2 (WIDE Y)\n"
        "IF [#7941 NE 3.] THEN #3000 = 3 (P48)\nIF [#14941 NE 3.] THEN #3000 = 4 (P48 WIDE)\n"
        "G54.1 P300 G0 X0 Y0\nIF [#5021 NE -12.5] THEN #3000 = 5 (MACHINE X)\n"
        "IF [#5022 NE 7.] THEN #3000 = 6 (MACHINE Y)\nIF [#4130 NE 300] THEN #3000 = 7 (P)\nM30\n");
  fs::path m = machine_with(d, "g54_1_sets: 300\n");
  Ran r = run(d / "p.nc", m.string());
  EXPECT_EQ(r.code, 0) << r.err;
  // Without the key (48 sets) G10 L20 P300 is PS0030 naming the key.
  r = run(d / "p.nc");
  EXPECT_EQ(first_error_head(r.err), (d / "p.nc").string() + ":2:9: error: PS0030") << r.err;
  EXPECT_NE(r.err.find("machine key g54_1_sets: 300"), std::string::npos) << r.err;
  // The key takes 48 or 300.
  fs::path bad = machine_with(d, "g54_1_sets: 100\n");
  r = run(d / "p.nc", bad.string());
  EXPECT_NE(r.err.find("g54_1_sets: expected 48 (standard) or 300"), std::string::npos) << r.err;
}

TEST(Dialect, MessageStopEndsTheRunUnlessResumed) {
  TempDir d;
  write(d / "p.nc", std::string(kOffsets) + "#3006 = 12 (LOAD PALLET 2)\nG0 X1. Y1. Z1.\nM30\n");
  Ran r = run(d / "p.nc");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("p.nc:4:1: error: PV0016 #3006 stop 12: LOAD PALLET 2"), std::string::npos) << r.err;
  r = run(d / "p.nc", "mill-3axis", [](pivot::app::RunRequest& rq) { rq.controller.resume_after_message_stop = true; });
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: #3006 stop 12: LOAD PALLET 2; resumed"), std::string::npos) << r.err;
}

TEST(Dialect, DecimalPointsInG65ArgumentsIncludingM) {
  TempDir d;
  // M0.07 is argument #13 = 0.07 (not an M code); F1.5 is #9 = 1.5.
  write(d / "p.nc", std::string(kOffsets) +
                        "G65 P9100 M0.07 F1.5\nM30\nO9100\nIF [#13 NE 0.07] THEN #3000 = 1 (M ARG)\n"
                        "IF [#9 NE 1.5] THEN #3000 = 2 (F ARG)\nM99\n");
  Ran r = run(d / "p.nc");
  EXPECT_EQ(r.code, 0) << r.err;
}

TEST(Dialect, NewcomerHints) {
  TempDir d;
  // G54 and every H still zero: Z5. is machine Z+5, beyond the 0 limit.
  write(d / "p.nc", "G21 G90 G0 X0 Y0 Z5.\nM30\n");
  Ran r = run(d / "p.nc");
  EXPECT_NE(r.err.find("OT0500"), std::string::npos);
  EXPECT_NE(r.err.find("are still zero"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--offsets"), std::string::npos) << r.err;
  // With offsets the same overtravel carries no such hint.
  write(d / "q.nc", std::string(kOffsets) + "G0 Z400.\nM30\n");
  r = run(d / "q.nc");
  EXPECT_NE(r.err.find("OT0500"), std::string::npos);
  EXPECT_EQ(r.err.find("still zero"), std::string::npos) << r.err;
  // Pocket-calculator program: X50 means 0.05 mm, so the arc end point
  // (0.05, 0.05) about I25 (0.025) is off the circle; the hint names No. 3401#0.
  write(d / "a.nc", std::string(kOffsets) + "G0 X0 Y0 Z10\nG2 X50 Y50 I25 F100\nM30\n");
  r = run(d / "a.nc");
  EXPECT_NE(r.err.find("PS0020"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--pocket-calculator (No. 3401#0)"), std::string::npos) << r.err;
}

// `pivot check` gives the acceptance of `pivot run` for every problem visible
// in the text: each program is run and checked; both must accept, or both
// reject with the same first error (file:line:col and code).
TEST(Dialect, CheckGivesRunsAcceptance) {
  TempDir d;
  write(d / "O7000.nc", "O7000\nM99\n");
  const std::vector<std::pair<std::string, std::string>> programs = {
      {"clean", "G0 X1. Y1. Z1.\nM98 P7000\nG65 P7000 A1.\nM30\n"},
      {"unknown_g", "G0 X1.\nG12.3 X2.\nM30\n"},
      {"not_simulated_g", "G0 X1.\nG07.1 C10.\nM30\n"},
      {"g04_decimal_p", "G04 P1.5\nM30\n"},
      {"m_decimal", "M3.\nM30\n"},
      {"m_negative", "M-3\nM30\n"},
      {"too_many_m", "M3 M8 M19 M5\nM30\n"},
      {"unknown_m", "M3 S1000\nM61\nM30\n"},
      {"missing_subprogram", "G0 X1.\nM98 P7001\nM30\n"},
      {"missing_macro", "G0 X1.\nG65 P7002 A1.\nM30\n"},
      {"missing_repeat_form", "M98 P37001\nM30\n"},
      {"g_in_g65", "G65 G01 P7000 A1.\nM30\n"},
      {"found_later_in_file", "M98 P7100\nM30\nO7100\nM99\n"},
      {"after_tape_end", "G0 X1.\nM30\n%\nG12.3\n"},
      {"g09_g051", "G05.1 Q1\nG1 X1. F600.\nG09 X2.\nG05.1 Q0\nM30\n"},
      {"g051_without_q", "G0 X1.\nG05.1\nM30\n"},
      {"g051_q2", "G0 X1.\nG05.1 Q2\nM30\n"},
      {"g051_q_decimal", "G0 X1.\nG05.1 Q1.\nM30\n"},
      {"g051_q_expression", "#1 = 1\nG0 X1.\nG05.1 Q#1\nG05.1 Q[#1 - 1]\nM30\n"},
      {"g051_q_before_g", "G0 X1.\nQ2. G05.1\nM30\n"},
  };
  for (const auto& [name, body] : programs) {
    fs::path p = d / (name + ".nc");
    write(p, std::string(kOffsets) + body);
    Ran r = run(p);
    std::vector<std::string> c = check(p);
    expect_same_acceptance(name, r, c);
  }
}

TEST(Dialect, CheckKnowsTheMacroCallsOfTheParameterFile) {
  // No. 6050 = 100 (G100 calls O9010), No. 6080 = 80 (M80 calls O9020),
  // No. 6081 = 81 (M81 calls O9021, which does not exist). With the same
  // parameter file, check accepts and rejects what run does, with run's
  // first error; without it, check refuses G100 as an unknown G code.
  TempDir d;
  const fs::path params = d / "calls.params";
  write(d / "O9010.nc", "O9010\nG0 X#24\nM99\n");
  write(d / "O9020.nc", "O9020\nG0 Y#25\nM99\n");
  const std::vector<std::pair<std::string, std::string>> programs = {
      {"g_call", "G100 X5.\nM30\n"},
      {"m_call", "M80 Y2.\nM30\n"},
      {"g_call_with_g", "G100 G0 X5.\nM30\n"},
      {"m_call_with_g", "G0 M80 X5.\nM30\n"},
      {"m_call_missing_program", "G0 X1.\nM81 X5.\nM30\n"},
  };
  for (const auto& [name, body] : programs) {
    write(params, "pivot-params 1\npwe 0\nN6050 P100\nN6080 P80\nN6081 P81\n");
    fs::path p = d / (name + ".nc");
    write(p, std::string(kOffsets) + body);
    Ran r = run(p, "mill-3axis", [&](pivot::app::RunRequest& rq) { rq.params = params; });
    std::vector<std::string> c = check(p, "mill-3axis", params.string());
    expect_same_acceptance(name, r, c);
  }
  const std::vector<std::string> without = check(d / "g_call.nc");
  ASSERT_FALSE(without.empty());
  EXPECT_NE(without.front().find("PS0010"), std::string::npos) << without.front();
}

}  // namespace

// Issue 15 §3: bad input that used to get through the interpreter. Each
// test was seen to fail on the code before its fix (docs/robustness.md lists
// what the old code did). Oracles: closed forms of arc extremes, the alarm
// table (alarms.hpp), the LF program as the oracle of its CR / CR LF twins.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/interp/alarms.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/sim/programmed_path.hpp"
#include "pivot/sim/trace.hpp"
#include "../support/support.hpp"

using namespace pivot;
using namespace pivot::interp;

namespace {

struct Recorder : MotionSink {
  std::vector<Motion> motions;
  void on_motion(const Motion& m) override { motions.push_back(m); }
};

struct Lines : PrintDevice {
  std::vector<std::string> lines;
  void open() override {}
  void print_line(std::string_view s) override { lines.emplace_back(s); }
  void close() override {}
};

const machines::MachineConfig& mill() {
  static const machines::MachineConfig mc = [] {
    machines::LoadResult r = machines::load(std::string(PIVOT_SOURCE_DIR) + "/machines/mill-3axis.yaml");
    if (!r.config) std::abort();
    return *r.config;
  }();
  return mc;
}

struct Outcome {
  bool ok = false;
  std::vector<Diagnostic> diags;
  std::vector<Motion> motions;
  std::vector<std::string> printed;
  std::string first() const { return diags.empty() ? std::string() : format(diags.front()); }
  std::string code() const { return diags.empty() ? std::string() : diags.front().code; }
};

Outcome run(const std::string& program, MotionSink* sink = nullptr, const kin::MachineModel* model = nullptr) {
  test::TempDir dir("pivot-robust");
  const std::string path = (dir / "p.nc").string();
  test::write_file(path, program);
  const kin::MachineModel& m = model ? *model : mill().nominal;
  offsets::Store store = interp::make_store(m);
  Options o;
  o.max_loop_iterations = 100000;
  Controller c(m, store, o);
  Recorder rec;
  Lines printer;
  c.attach_print_device(&printer);
  Outcome r;
  r.ok = c.run_file(path, sink ? *sink : static_cast<MotionSink&>(rec), r.diags);
  r.motions = rec.motions;
  r.printed = printer.lines;
  for (Diagnostic& d : r.diags) d.where.file = "p.nc";
  return r;
}

const char* kHead = "G21 G90 G17 G54 G40 G49\n";  // G54 = machine zero on a fresh store

// ---- stored stroke check along arcs ----------------------------------------

TEST(ArcStrokeCheck, FullCircleBeyondTheLimitAlarmsAtTheBlock) {
  // The case: from X0 a full circle with I300 reaches X = 600 on the
  // +-400 mm mill (its end point is its start point, inside).
  Outcome r = run(std::string(kHead) + "G0 X0 Y0 Z-10.\nG2 I300. F1000.\nM30\n");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kOvertravelPlus);
  EXPECT_EQ(r.first().rfind("p.nc:3:", 0), 0u) << r.first();
  EXPECT_NE(r.first().find("X 600.000"), std::string::npos) << r.first();
  EXPECT_EQ(r.motions.size(), 1u);  // the G0 only: the arc block changed nothing
}

TEST(ArcStrokeCheck, ExtremeAtZeroDegreesBetweenInsideEndPoints) {
  // Centre (300, 0), r = 150, from -60 deg to +60 deg counter-clockwise:
  // both ends at x = 375 (inside), the arc passes x = 450 at 0 deg.
  const std::string start = "G0 X375. Y-129.903811\n";
  Outcome ccw = run(std::string(kHead) + start + "G3 X375. Y129.903811 I-75. J129.903811 F1000.\nM30\n");
  EXPECT_EQ(ccw.code(), alarm::kOvertravelPlus) << ccw.first();
  EXPECT_NE(ccw.first().find("X 450.000"), std::string::npos) << ccw.first();
  // Clockwise the same end points go the long way round: x from 150 to 450
  // is never reached on the right (it passes 180 deg at x = 150 and 90/270
  // deg at y = +-150, all inside): no alarm.
  Outcome cw = run(std::string(kHead) + start + "G2 X375. Y129.903811 I-75. J129.903811 F1000.\nM30\n");
  EXPECT_TRUE(cw.ok) << cw.first();
}

TEST(ArcStrokeCheck, MinusSideAndOtherPlanes) {
  // G18 (ZX plane): centre Z -250 r 300 from Z-250 X300: the circle goes to
  // Z = -550 below the -500 limit and to Z = +50 above 0.
  Outcome r = run(std::string(kHead) + "G0 X300. Y0 Z-250.\nG18 G2 I-300. F1000.\nM30\n");
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.code() == alarm::kOvertravelPlus || r.code() == alarm::kOvertravelMinus) << r.first();
  // An arc that stays inside runs.
  Outcome ok = run(std::string(kHead) + "G0 X0 Y0 Z-10.\nG2 I100. F1000.\nM30\n");
  EXPECT_TRUE(ok.ok) << ok.first();
}

// ---- stored stroke check along five-axis paths (G43.4, G68.2) -------------

const kin::MachineModel& bc_trunnion() {
  static const kin::MachineModel m = [] {
    machines::LoadResult r = machines::load(std::string(PIVOT_SOURCE_DIR) + "/machines/bc-trunnion.yaml");
    if (!r.config) std::abort();
    return r.config->nominal;
  }();
  return m;
}

// G54 = the B pivot (-300, -200, -450) = the table frame's point on both
// rotary lines at B = C = 0; H1 = 100 mm.
const char* kBcHead = "G21 G90 G17 G40 G49 G80\nG10 L2 P1 X-300. Y-200. Z-450. B0 C0\nG10 L10 P1 R100.\nG54\n";

TEST(PathStrokeCheck, TcpMoveWhoseJointPathLeavesTheStrokeAlarmsAtTheBlock) {
  // G43.4, the tip held at a table point 500 mm from the C axis (work X500)
  // while C turns from -30 to +30 deg: the table carries the point on a
  // circle about the C line (x = -300, y = -200), so machine X goes
  // -300 + 500 cos(30 deg) = 133.0 at both ends and -300 + 500 = 200 at
  // C = 0 (closed form). With the X limit at 150 both end points are
  // inside and the joint path is not.
  const std::string prog =
      std::string(kBcHead) + "G0 B0 C-30.\nG43.4 H1\nG0 X500. Y0 Z150. B0 C-30.\nG1 C30. F1000.\nM30\n";
  kin::MachineModel m = bc_trunnion();
  const double end_x = -300.0 + 500.0 * std::cos(30.0 * std::numbers::pi / 180.0), mid_x = 200.0;
  m.axes[0].max = 0.5 * (end_x + mid_x);  // 166.5 mm
  Outcome r = run(prog, nullptr, &m);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kOvertravelPlus) << r.first();
  EXPECT_EQ(r.first().rfind("p.nc:8:", 0), 0u) << r.first();  // the G1 C30. block
  ASSERT_FALSE(r.motions.empty());
  // The move before it ended where the closed form says, inside the limit.
  EXPECT_NEAR(r.motions.back().end(0), end_x, 1e-6);
  // The extreme is found, not a sample near it: 200.000 in the message.
  EXPECT_NE(r.first().find("X 200.000"), std::string::npos) << r.first();
  // Above the path's extreme the same program runs.
  m.axes[0].max = mid_x + 0.01;
  Outcome fine = run(prog, nullptr, &m);
  EXPECT_TRUE(fine.ok) << fine.first();
}

TEST(PathStrokeCheck, TiltedPlaneArcWhoseJointPathLeavesTheStrokeAlarmsAtTheBlock) {
  // G68.2 tilted 30 deg about Y (Euler ZXZ I90 J30 K-90), G53.1 turns the
  // table so the feature Z is the tool axis; the feature frame then lies
  // parallel to the machine axes with its origin at the B pivot, so a full
  // circle of radius r about the feature origin runs machine Y through
  // -200 - r at 270 deg (closed form). r = 450: Y = -650 beyond the -600
  // limit, both end points at Y = -200.
  auto prog = [](double r) {
    return std::string(kBcHead) + "G43 H1\nG68.2 X0 Y0 Z0 I90. J30. K-90.\nG53.1\nG0 X" + std::to_string(r) +
           " Y0 Z100.\nG2 I" + std::to_string(-r) + " F1000.\nM30\n";
  };
  Outcome r = run(prog(450.0), nullptr, &bc_trunnion());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kOvertravelMinus) << r.first();
  EXPECT_EQ(r.first().rfind("p.nc:9:", 0), 0u) << r.first();  // the G2 block
  EXPECT_NE(r.first().find("Y -650.000"), std::string::npos) << r.first();
  ASSERT_FALSE(r.motions.empty());
  EXPECT_NEAR(r.motions.back().end(1), -200.0, 1e-6);  // the G0 before it, on the closed form
  Outcome fine = run(prog(350.0), nullptr, &bc_trunnion());
  EXPECT_TRUE(fine.ok) << fine.first();
}

// ---- the (MACHINE name) comment -------------------------------------------------

TEST(MachineHint, OnlyTheDocumentedFormNamesAMachine) {
  test::TempDir dir("pivot-hint");
  auto hint = [&](const std::string& text) {
    const std::string path = (dir / "h.nc").string();
    test::write_file(path, text);
    return Controller::machine_hint(path);
  };
  EXPECT_EQ(hint("%\nO0001 (SQUARE)\n(MACHINE mill-3axis)\nG0 X0\n"), "mill-3axis");
  EXPECT_EQ(hint("%\n  (MACHINE bc-trunnion)  \r\nG0 X0\n"), "bc-trunnion");
  EXPECT_EQ(hint("(MACHINE ../machines/bc-trunnion.yaml)\n"), "../machines/bc-trunnion.yaml");
  // Comments that only begin with the word are not machine names.
  EXPECT_EQ(hint("%\nG53 X-50. Y-50. (MACHINE COORDINATES, ONE SHOT)\nM30\n"), "");
  EXPECT_EQ(hint("(MACHINE X Y Z FOR THE TOOL TIP WITH THE PIVOT IN G54 = THE A PIVOT.)\n"), "");
  EXPECT_EQ(hint("(machine mill-3axis)\n"), "");
  EXPECT_EQ(hint("(Machine mill-3axis)\n"), "");
  EXPECT_EQ(hint("(MACHINERY)\n"), "");
  EXPECT_EQ(hint("(MACHINE: mill-3axis)\n"), "");
  EXPECT_EQ(hint("(MACHINE)\n"), "");
  // The documented comment after such a comment still counts.
  EXPECT_EQ(hint("(MACHINE ZERO IS THE HOME POSITION)\n(MACHINE mill-3axis)\n"), "mill-3axis");
}

// ---- numbers ------------------------------------------------------------------

TEST(Numbers, EInsideANumberIsTheAddressEAndAlarms) {
  // Fanuc reads X1e308 as X1 and E308; E has no function on this control.
  Outcome r = run(std::string(kHead) + "G0 X1e308\nM30\n");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kImproperAddress);
  EXPECT_EQ(r.first().rfind("p.nc:2:6:", 0), 0u) << r.first();
  EXPECT_TRUE(r.motions.empty());
  // E as a G65 argument (#8) stays allowed.
  Outcome g65 = run(std::string(kHead) + "G65 P9001 E3.\nM30\nO9001\nM99\n");
  EXPECT_NE(g65.code(), alarm::kImproperAddress) << g65.first();
}

TEST(Numbers, HugeComputedWordsAlarmInsteadOfInfiniteTime) {
  for (const char* block : {"#1 = POW[10, 304]\nG2 X10. R#1 F100.\n", "#1 = POW[10, 304]\nG2 I#1 F100.\n",
                            "#1 = POW[10, 20]\nG1 X#1 F100.\n"}) {
    Outcome r = run(std::string(kHead) + "G0 X0 Y0 Z-10.\n" + block + "M30\n");
    EXPECT_FALSE(r.ok) << block;
    EXPECT_EQ(r.code(), alarm::kTooManyDigits) << r.first();
    EXPECT_EQ(r.motions.size(), 1u) << block;
    for (const Motion& m : r.motions) EXPECT_TRUE(std::isfinite(m.duration_s));
  }
}

TEST(Numbers, IntegerOperatorsAndConversionsOverflowToAnAlarm) {
  struct Case {
    const char* text;
    const char* code;
  } cases[] = {{"#1 = POW[10, 300] XOR 1\n", alarm::kOverflow},
               {"#1 = POW[10, 300] AND 1\n", alarm::kOverflow},
               {"#1 = 1 OR POW[10, 300]\n", alarm::kOverflow},
               {"#1 = BCD[POW[10, 300]]\n", alarm::kOverflow},
               {"#1 = BIN[POW[10, 19]]\n", alarm::kOverflow},
               {"#3901 = POW[10, 300]\n", alarm::kOverflow},
               {"#3000 = POW[10, 300] (HUGE)\n", alarm::kArgumentOutOfRange},
               {"GOTO POW[10, 300]\n", alarm::kIllegalSequenceNumber}};
  for (const Case& c : cases) {
    Outcome r = run(std::string(kHead) + c.text + "M30\n");
    EXPECT_FALSE(r.ok) << c.text;
    EXPECT_EQ(r.code(), c.code) << c.text << r.first();
    EXPECT_EQ(r.first().find("-9223372036854775808"), std::string::npos) << r.first();
  }
  // In range they still compute: 12 XOR 10 = 6, BCD[1234] = 0x1234 = 4660.
  Outcome ok = run(std::string(kHead) + "#1 = 12 XOR 10\n#2 = BCD[1234]\nPOPEN\nDPRNT[A#1[20]B#2[50]]\nM30\n");
  ASSERT_TRUE(ok.ok) << ok.first();
  ASSERT_EQ(ok.printed.size(), 1u);
  EXPECT_EQ(ok.printed[0], "A6B4660");
}

TEST(Numbers, DprntOfAValueTooLargeToRoundIsAnAlarmNotInf) {
  // 1e306 * 10^3 overflows a double: the old code printed "inf".
  Outcome r = run(std::string(kHead) + "#1 = POW[10, 306]\nPOPEN\nDPRNT[X#1[83]]\nM30\n");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kDprnt) << r.first();
  EXPECT_EQ(r.first().find("inf"), std::string::npos) << r.first();
  EXPECT_TRUE(r.printed.empty());
}

// ---- line endings -----------------------------------------------------------

TEST(LineEndings, CrAloneAndCrLfEndBlocksLikeLf) {
  const std::string lf = std::string(kHead) + "G0 X10. Y5.\n#1 = 3\nG1 X[#1 * 10] F500.\nG91 Y7.\nM30\n";
  auto with = [&](const std::string& eol) {
    std::string s;
    for (char ch : lf) s += ch == '\n' ? eol : std::string(1, ch);
    return s;
  };
  const Outcome a = run(lf), b = run(with("\r")), c = run(with("\r\n"));
  ASSERT_TRUE(a.ok) << a.first();
  ASSERT_TRUE(b.ok) << b.first();
  ASSERT_TRUE(c.ok) << c.first();
  ASSERT_EQ(a.motions.size(), 3u);
  ASSERT_EQ(b.motions.size(), a.motions.size());
  ASSERT_EQ(c.motions.size(), a.motions.size());
  for (size_t i = 0; i < a.motions.size(); ++i) {
    EXPECT_EQ(b.motions[i].line, a.motions[i].line);
    EXPECT_EQ(c.motions[i].line, a.motions[i].line);
    EXPECT_TRUE(b.motions[i].end.isApprox(a.motions[i].end));
    EXPECT_TRUE(c.motions[i].end.isApprox(a.motions[i].end));
  }
  // An alarm on line 3 of a CR-only file says line 3.
  Outcome bad = run(std::string("G21 G90 G54\rG0 X0\rG0 Q\rM30\r"));
  EXPECT_FALSE(bad.ok);
  EXPECT_EQ(bad.first().rfind("p.nc:3:", 0), 0u) << bad.first();
}

// ---- what messages quote ------------------------------------------------------

TEST(Messages, RawBytesAreEscapedAndLongRunsClipped) {
  Diagnostic d{SourceLocation{"f.nc", 1, 2}, std::string("character '\0' and '\r' and '\xEF\xBB\xBF' here", 36),
               "PS0009", Severity::Error};
  EXPECT_EQ(format(d), "f.nc:1:2: error: PS0009 character '\\x00' and '\\x0d' and '\\xef\\xbb\\xbf' here");
  Diagnostic big{SourceLocation{"f.csv", 3, 1}, "bad number '" + std::string(2'000'000, '7') + "' in x_mm", "",
                 Severity::Error};
  const std::string f = format(big);
  EXPECT_LT(f.size(), 400u);
  EXPECT_NE(f.find("bytes left out"), std::string::npos);
  EXPECT_NE(f.find("' in x_mm"), std::string::npos) << "the text after the number is kept";
  // A NUL in a program reaches the message escaped.
  Outcome r = run(std::string(kHead) + std::string("G0 X1.\0\nM30\n", 12));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first().find('\0'), std::string::npos);
  EXPECT_NE(r.first().find("\\x00"), std::string::npos) << r.first();
}

// ---- trace output failures ------------------------------------------------------

// The trace text into a FILE on /dev/full: every flush fails with ENOSPC.
struct FullDisk : sim::TextSink {
  std::FILE* f = std::fopen("/dev/full", "w");
  bool bad = false;
  long writes = 0;
  ~FullDisk() override {
    if (f) std::fclose(f);
  }
  void write(std::string_view s) override {
    ++writes;
    if (std::fwrite(s.data(), 1, s.size(), f) != s.size() || std::fflush(f) != 0) bad = true;
  }
  bool failed() const override { return bad; }
};

struct Counting : sim::TextSink {
  int64_t bytes = 0;
  void write(std::string_view s) override { bytes += static_cast<int64_t>(s.size()); }
};

// 20000 feed moves of 100 mm: 2 million samples at the 1 mm step.
const std::string kRunaway = std::string(kHead) +
                             "G0 X0 Y0 Z-10.\n#1 = 0\nWHILE [#1 LT 10000] DO1\nG1 X100. F5000.\nG1 X0\n"
                             "#1 = #1 + 1\nEND1\nM30\n";

TEST(TraceOutput, ADiskFullStopsTheRunAtTheFirstFailedWrite) {
  FullDisk disk;
  if (!disk.f) GTEST_SKIP() << "/dev/full is not available";
  sim::TraceOptions to;
  sim::TraceWriter w(mill().nominal, mill().actual, to, disk, nullptr);
  w.write_header("test");
  Outcome r = run(kRunaway, &w);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kOutputFailed) << r.first();
  EXPECT_EQ(disk.writes, 1) << "nothing written after the first failure";
  // The first flush comes at 1 MiB of text (about 7000 rows of 150 bytes):
  // the run stops within the first few hundred blocks, not after 20000.
  const int line = r.diags.empty() ? 0 : r.diags.front().where.line;
  EXPECT_TRUE(line == 5 || line == 6) << r.first();
}

TEST(TraceOutput, SizeLimitStopsTheRun) {
  Counting out;
  sim::TraceOptions to;
  to.max_bytes = 4'000'000;
  sim::TraceWriter w(mill().nominal, mill().actual, to, out, nullptr);
  Outcome r = run(kRunaway, &w);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kOutputFailed) << r.first();
  EXPECT_LE(out.bytes, to.max_bytes);
  EXPECT_GT(out.bytes, to.max_bytes / 2);
  // Without the limit the same program runs to its end.
  Counting all;
  sim::TraceOptions unlimited;
  unlimited.endpoints_only = true;
  sim::TraceWriter w2(mill().nominal, mill().actual, unlimited, all, nullptr);
  Outcome ok = run(kRunaway, &w2);
  w2.flush();
  EXPECT_TRUE(ok.ok) << ok.first();
}

TEST(TraceOutput, SizeLimitStopsTheRunUnderProgrammedToo) {
  // pivot run --programmed P.csv: the programmed-contour writer is the
  // controller's sink and passes motions on to the trace writer; the trace
  // writer's failure stops the run all the same.
  Counting out, programmed;
  sim::TraceOptions to;
  to.max_bytes = 4'000'000;
  sim::TraceWriter w(mill().nominal, mill().actual, to, out, nullptr);
  sim::ProgrammedPathWriter p(mill().nominal, mill().actual, 4, programmed, &w);
  Outcome r = run(kRunaway, &p);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code(), alarm::kOutputFailed) << r.first();
  EXPECT_LE(out.bytes, to.max_bytes);
}

}  // namespace

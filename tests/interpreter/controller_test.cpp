// Controller: modal groups, the decimal-point rule, offsets, arcs, feed
// time, Macro B and program flow, transactions. Oracles are hand-derived
// closed forms (stated next to each expectation).

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <optional>

#include "pivot/interp/alarms.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/interp/modes.hpp"
#include "pivot/kinematics/kinematics.hpp"
#include "pivot/machines/config.hpp"
#include "../support/controller_harness.hpp"

using namespace pivot;
using namespace pivot::interp;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using test::machine;
using test::make_store;
using test::Recorder;

fs::path temp_dir() {
  static fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("pivot-ctl-" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

fs::path write(const std::string& name, const std::string& text) {
  fs::path p = temp_dir() / name;
  std::ofstream(p) << text;
  return p;
}

struct Prog {
  explicit Prog(const std::string& text, const std::string& m = "mill-3axis", Options o = {})
      : cfg(machine(m)), store(make_store(cfg.nominal)), ctl(cfg.nominal, store, o) {
    static int counter = 0;
    std::string name = "p";
    name += std::to_string(counter++);
    name += ".nc";
    path = write(name, text);
    ok = ctl.run_file(path.string(), rec, diags);
  }
  std::string first_error() const {
    for (const Diagnostic& d : diags)
      if (d.severity == Severity::Error) return d.code + " " + d.message;
    return "";
  }
  const Motion& last() const { return rec.motions.back(); }
  const machines::MachineConfig& cfg;
  offsets::Store store;
  Controller ctl;
  Recorder rec;
  std::vector<Diagnostic> diags;
  fs::path path;
  bool ok = false;
};

// mill-3axis has G54 set here to (-100, -50, -300).
const char* kHead = "G21 G90 G17 G40 G49 G80\nG10 L2 P1 X-100. Y-50. Z-300.\nG54\n";

}  // namespace

TEST(Controller, DecimalPointRule) {
  Prog r(std::string(kHead) + "G0 X1 Y1. Z-1500\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_NEAR(r.last().end(0), -100.0 + 0.001, 1e-12);  // X1 = 1 um
  EXPECT_NEAR(r.last().end(1), -50.0 + 1.0, 1e-12);     // Y1. = 1 mm
  EXPECT_NEAR(r.last().end(2), -300.0 - 1.5, 1e-12);    // Z-1500 = -1.5 mm
  Options pc;
  pc.pocket_calculator = true;
  Prog q(std::string(kHead) + "G0 X1 Y1.\nM30\n", "mill-3axis", pc);
  ASSERT_TRUE(q.ok);
  EXPECT_NEAR(q.last().end(0), -99.0, 1e-12);
}

TEST(Controller, InchInput) {
  Prog r(std::string(kHead) + "G20 G0 X1. Y1\nM30\n");
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.last().end(0), -100.0 + 25.4, 1e-12);
  EXPECT_NEAR(r.last().end(1), -50.0 + 0.00254, 1e-12);  // 0.0001 in
}

TEST(Controller, LastGCodeOfAGroupWinsAndUnknownIsPS0010) {
  Prog r(std::string(kHead) + "G0 X10. F100.\nG00 G01 X20.\nM30\n");
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.last().kind, MotionKind::Linear);
  EXPECT_EQ(r.ctl.modal().motion, 10);
  Prog bad(std::string(kHead) + "G07 X1.\n");
  EXPECT_FALSE(bad.ok);
  EXPECT_EQ(bad.first_error(), "PS0010 G07 is not a G code of this control");
}

TEST(Controller, BlockIsATransaction) {
  const machines::MachineConfig& cfg = machine("mill-3axis");
  offsets::Store store = make_store(cfg.nominal);
  Controller c(cfg.nominal, store);
  Recorder rec;
  std::vector<Diagnostic> d;
  Block b;
  ASSERT_TRUE(parse_block("G10 L2 P1 X-100. Y-50. Z-300.", 1, "t", b, d));
  ASSERT_TRUE(c.execute(b, "t", rec, d));
  ASSERT_TRUE(parse_block("G54 G0 X5. Y5. Z5.", 2, "t", b, d));
  ASSERT_TRUE(c.execute(b, "t", rec, d));
  ModalState before = c.modal();
  kin::Joints q = c.machine_position();
  // G91, G55, G01 and F come before the failing word: none may take effect.
  ASSERT_TRUE(parse_block("G91 G55 G01 F200. X1. H999", 3, "t", b, d));
  EXPECT_FALSE(c.execute(b, "t", rec, d));
  EXPECT_EQ(c.modal().distance, before.distance);
  EXPECT_EQ(c.modal().work, before.work);
  EXPECT_EQ(c.modal().motion, before.motion);
  EXPECT_EQ(c.modal().feed, before.feed);
  EXPECT_EQ(c.machine_position(), q);
  EXPECT_EQ(rec.motions.size(), 1u);
  // G10 with an illegal value writes nothing.
  ASSERT_TRUE(parse_block("G10 L2 P2 X1. Y999999.", 4, "t", b, d));
  EXPECT_FALSE(c.execute(b, "t", rec, d));
  EXPECT_EQ(store.work(offsets::kG54 + 1)[0], 0.0);
}

TEST(Controller, WorkOffsetsG54G59G541G52G92) {
  Prog r(std::string(kHead) +
         "G10 L2 P2 X-200. Y-50. Z-300.\nG10 L20 P7 X-150. Y-100. Z-250.\n"
         "G0 X0 Y0 Z0\nG55 X0 Y0\nG54.1 P7 X0 Y0\nG54 P7 X10.\n"
         "G54 X0 Y0\nG52 X10. Y5.\nX0 Y0\nG52 X0 Y0\nG92 X50. Y50.\nX60. Y60.\n"
         "G91 G10 L2 P1 X1.\nG90\n#5221 = #5221 - 2.\n#500 = #5221\n#501 = #5001\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  const auto& m = r.rec.motions;
  ASSERT_EQ(m.size(), 7u);
  EXPECT_NEAR(m[1].end(0), -200.0, 1e-12);  // G55 X0
  EXPECT_NEAR(m[2].end(0), -150.0, 1e-12);  // G54.1 P7 X0
  EXPECT_NEAR(m[2].end(1), -100.0, 1e-12);
  EXPECT_NEAR(m[3].end(0), -140.0, 1e-12);  // G54 P7 = G54.1 P7, X10
  EXPECT_NEAR(m[5].end(0), -90.0, 1e-12);   // G52 X10 on top of G54
  EXPECT_NEAR(m[5].end(1), -45.0, 1e-12);
  // After G52 X0 the point at machine X -90 reads work X10; G92 X50 makes
  // it 50, so the origin moves to -140 and X60 goes to machine -80.
  EXPECT_NEAR(m[6].end(0), -80.0, 1e-12);
  EXPECT_NEAR(r.store.work(offsets::kG54)[0], -100.0 + 1.0 - 2.0, 1e-12);
  EXPECT_NEAR(r.store.common(500).value, -101.0, 1e-12);
  EXPECT_EQ(r.ctl.modal().work_index, offsets::kG54);
}

TEST(Controller, ToolLengthG43G44G49) {
  Prog r(std::string(kHead) +
         "G10 L10 P1 R100.\nG10 L11 P1 R-0.05\nG0 G43 H1 Z50.\nG44 H1 Z50.\nG49 Z50.\n"
         "G91 G10 L10 P1 R1.\nG90 G43 H1 Z50.\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  const auto& m = r.rec.motions;
  EXPECT_NEAR(m[0].end(2), -300.0 + 50.0 + 99.95, 1e-12);
  EXPECT_NEAR(m[0].tool_length_mm, 99.95, 1e-12);
  EXPECT_NEAR(m[1].end(2), -300.0 + 50.0 - 99.95, 1e-12);
  EXPECT_NEAR(m[2].end(2), -250.0, 1e-12);
  EXPECT_NEAR(m[3].end(2), -300.0 + 50.0 + 100.95, 1e-12);
}

TEST(Controller, ArcsByCentreAndRadius) {
  Prog r(std::string(kHead) +
         "G0 X20. Y0 Z0\nG3 X-20. Y0 I-20. J0 F600.\nG3 X20. Y0 R20.\nG2 I-20.\n"
         "G2 X0 Y20. R-20.\nG3 X0 Y-20. Z-5. J-20.\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  const auto& m = r.rec.motions;
  // Half circle of radius 20 CCW from angle 0: sweep +pi, centre at work (0,0).
  EXPECT_NEAR(std::get<path::Arc>(m[1].path).sweep, std::numbers::pi, 1e-12);
  EXPECT_NEAR(std::get<path::Arc>(m[1].path).center_a, -100.0, 1e-12);
  EXPECT_NEAR(std::get<path::Arc>(m[1].path).center_b, -50.0, 1e-12);
  // Length pi*20 at 600 mm/min: 2*pi s.
  EXPECT_NEAR(m[1].duration_s, 2.0 * std::numbers::pi, 1e-9);
  EXPECT_NEAR(std::get<path::Arc>(m[2].path).sweep, std::numbers::pi, 1e-12);
  EXPECT_NEAR(std::get<path::Arc>(m[3].path).sweep, -2.0 * std::numbers::pi, 1e-12);  // full circle CW
  // R-20 from (20,0) to (0,20) clockwise: the 270-degree arc.
  EXPECT_NEAR(std::get<path::Arc>(m[4].path).sweep, -1.5 * std::numbers::pi, 1e-12);
  // Helix: quarter... from (0,20) to (0,-20) CCW about (0,0): sweep pi, z -5.
  EXPECT_NEAR(std::get<path::Arc>(m[5].path).sweep, std::numbers::pi, 1e-12);
  kin::Joints q;
  for (double u : {0.1, 0.37, 0.5, 0.9}) {
    interpolate(m[5], u, q);
    EXPECT_NEAR(std::hypot(q(0) + 100.0, q(1) + 50.0), 20.0, 1e-12);
    EXPECT_NEAR(q(2), -300.0 - 5.0 * u, 1e-12);
  }
  EXPECT_NEAR(m[5].duration_s, std::hypot(20.0 * std::numbers::pi, 5.0) / 600.0 * 60.0, 1e-9);
}

TEST(Controller, ArcErrors) {
  Prog off(std::string(kHead) + "G0 X20. Y0\nG2 X0 Y25. I-20. F100.\n");
  EXPECT_EQ(off.first_error().substr(0, 6), "PS0020");
  Prog none(std::string(kHead) + "G0 X20. Y0\nG2 X0 Y25. F100.\n");
  EXPECT_EQ(none.first_error().substr(0, 6), "PS0022");
  Prog small(std::string(kHead) + "G0 X20. Y0\nG2 X-20. Y0 R5. F100.\n");
  EXPECT_EQ(small.first_error().substr(0, 6), "PS0020");
}

TEST(Controller, FeedTimeCompositeAndRapid) {
  // 3-axis: 30 mm at F1800 = 1 s. Rapid: the slowest axis sets the time.
  Prog r(std::string(kHead) + "G0 X0 Y0 Z0\nG1 X30. F1800.\nG0 X0 Y40.\nM30\n");
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.rec.motions[1].duration_s, 1.0, 1e-12);
  const kin::Axis& ax = r.cfg.nominal.axes[1];
  EXPECT_NEAR(r.rec.motions[2].duration_s, 40.0 / ax.rapid_per_s, 1e-12);
  // 5-axis composite: sqrt(3^2 + 4^2) with 4 deg of C -> 5 "units" at F300 = 1 s.
  Prog b("G21 G90 G54\nG0 X0 Y0 Z-100. B0 C0\nG1 X3. C4. F300.\nM30\n", "bc-trunnion");
  ASSERT_TRUE(b.ok) << b.first_error();
  EXPECT_NEAR(b.rec.motions[1].duration_s, 1.0, 1e-12);
  Prog nof(std::string(kHead) + "G1 X1.\n");
  EXPECT_EQ(nof.first_error().substr(0, 6), "PS0011");
}

TEST(Controller, ReferenceReturnAndMachineCoordinates) {
  Prog r(std::string(kHead) + "G0 X20. Y20. Z10.\nG28 Z20.\nG53 X-50. Y-60.\nM30\n");
  ASSERT_TRUE(r.ok);
  const auto& m = r.rec.motions;
  ASSERT_EQ(m.size(), 4u);
  EXPECT_NEAR(m[1].end(2), -280.0, 1e-12);  // intermediate point work Z20
  EXPECT_NEAR(m[2].end(2), r.cfg.nominal.axes[2].home, 1e-12);
  EXPECT_NEAR(m[2].end(0), -80.0, 1e-12);  // X untouched
  EXPECT_NEAR(m[3].end(0), -50.0, 1e-12);
  EXPECT_NEAR(m[3].end(1), -60.0, 1e-12);
}

TEST(Controller, RotationG68) {
  Prog r(std::string(kHead) + "G0 X0 Y0 Z0\nG68 X0 Y0 R30.\nG1 X20. Y0 F600.\nG69 G0 X0 Y0\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_NEAR(r.rec.motions[1].end(0), -100.0 + 20.0 * std::cos(30 * kDeg), 1e-12);
  EXPECT_NEAR(r.rec.motions[1].end(1), -50.0 + 20.0 * std::sin(30 * kDeg), 1e-12);
}

TEST(Controller, OvertravelAlarms) {
  Prog p(std::string(kHead) + "G0 X600.\n");
  EXPECT_EQ(p.first_error().substr(0, 6), "OT0500");
  Prog n(std::string(kHead) + "G0 Z-400.\n");
  EXPECT_EQ(n.first_error().substr(0, 6), "OT0501");
}

TEST(Controller, MacroArithmeticFunctionsAndNull) {
  Prog r(
      "#1 = 2 + 3 * 4\n#2 = [2 + 3] * 4\n#3 = #0\n#4 = #3\n#5 = #3 + 1\n"
      "IF [#3 EQ #0] THEN #6 = 1\nIF [#3 EQ 0] THEN #7 = 1\nIF [#3 LT 1] THEN #8 = 1\n"
      "#100 = #1\n#101 = #2\n#102 = #5\n#103 = [#4 EQ #0]\n#104 = #6\n#105 = #7\n#106 = #8\n"
      "#110 = SQRT[16.]\n#111 = ATAN[1.]/[-1.]\n#112 = ATAN[-1.]/[-1.]\n#113 = ROUND[-2.5]\n"
      "#114 = FIX[-2.7]\n#115 = FUP[-2.1]\n#116 = ASIN[-0.5]\n#117 = ACOS[0.5]\n#118 = POW[2., 10.]\n"
      "#119 = LN[EXP[2.]]\n#120 = 7 MOD 3\n#121 = 6 AND 3\n#122 = 6 OR 3\n#123 = 6 XOR 3\n"
      "#124 = [1 GT 0] AND [2 GT 1]\n#125 = BCD[12]\n#126 = BIN[18]\n#127 = SIN[30.] + COS[60.] + TAN[45.]\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  auto v = [&](int n) { return r.store.common(n); };
  EXPECT_EQ(v(100).value, 14.0);
  EXPECT_EQ(v(101).value, 20.0);
  EXPECT_EQ(v(102).value, 1.0);  // null counts as 0 in arithmetic
  EXPECT_EQ(v(103).value, 1.0);  // #4 = #3 copies null
  EXPECT_EQ(v(104).value, 1.0);  // null EQ null
  EXPECT_TRUE(v(105).null);      // null EQ 0 is false: THEN not executed
  EXPECT_EQ(v(106).value, 1.0);  // LT treats null as 0
  EXPECT_EQ(v(110).value, 4.0);
  EXPECT_NEAR(v(111).value, 135.0, 1e-12);
  EXPECT_NEAR(v(112).value, 225.0, 1e-12);  // NAT=0: 0..360
  EXPECT_EQ(v(113).value, -3.0);
  EXPECT_EQ(v(114).value, -2.0);
  EXPECT_EQ(v(115).value, -3.0);
  EXPECT_NEAR(v(116).value, 330.0, 1e-12);  // NAT=0: 270..90
  EXPECT_NEAR(v(117).value, 60.0, 1e-12);
  EXPECT_EQ(v(118).value, 1024.0);
  EXPECT_NEAR(v(119).value, 2.0, 1e-12);
  EXPECT_EQ(v(120).value, 1.0);
  EXPECT_EQ(v(121).value, 2.0);
  EXPECT_EQ(v(122).value, 7.0);
  EXPECT_EQ(v(123).value, 5.0);
  EXPECT_EQ(v(124).value, 1.0);
  EXPECT_EQ(v(125).value, 18.0);  // 12 -> 0x12
  EXPECT_EQ(v(126).value, 12.0);
  EXPECT_NEAR(v(127).value, 2.0, 1e-12);
}

TEST(Controller, NullWordIsDroppedAndSystemVariables) {
  Prog r(std::string(kHead) +
         "G0 X5. Y7. Z0\nG1 X#1 Y8. F100.\n#100 = #5001\n#101 = #5002\n"
         "#102 = #5021\n#103 = #4001\n#104 = #4003\n#105 = #4014\n#106 = #4109\n#107 = #5221\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_NEAR(r.last().end(0), -95.0, 1e-12);  // X#1 dropped: X stays 5
  auto v = [&](int n) { return r.store.common(n).value; };
  EXPECT_NEAR(v(100), 5.0, 1e-12);
  EXPECT_NEAR(v(101), 8.0, 1e-12);
  EXPECT_NEAR(v(102), -95.0, 1e-12);
  EXPECT_EQ(v(103), 1.0);
  EXPECT_EQ(v(104), 90.0);
  EXPECT_EQ(v(105), 54.0);
  EXPECT_EQ(v(106), 100.0);
  EXPECT_EQ(v(107), -100.0);
}

TEST(Controller, LoopsAndGoto) {
  Prog r(
      "#1 = 0\n#2 = 0\nWHILE [#1 LT 5] DO1\n#3 = 0\nWHILE [#3 LT 3] DO2\n#2 = #2 + 1\n#3 = #3 + 1\n"
      "END2\n#1 = #1 + 1\nEND1\n#100 = #2\n#4 = 0\nN10 #4 = #4 + 1\nIF [#4 LT 7] GOTO 10\n#101 = #4\n"
      "GOTO 20\n#102 = 1\nN20 #103 = 1\nWHILE [0 GT 1] DO3\n#104 = 1\nEND3\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_EQ(r.store.common(100).value, 15.0);
  EXPECT_EQ(r.store.common(101).value, 7.0);
  EXPECT_TRUE(r.store.common(102).null);
  EXPECT_EQ(r.store.common(103).value, 1.0);
  EXPECT_TRUE(r.store.common(104).null);
}

TEST(Controller, RunawayLoopEndsWithAlarmNotHang) {
  Options o;
  o.max_loop_iterations = 1000;
  Prog r("N1 GOTO 1\n", "mill-3axis", o);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_error().substr(0, 6), "PV0002");
  Prog w("WHILE [1 EQ 1] DO1\nEND1\n", "mill-3axis", o);
  EXPECT_EQ(w.first_error().substr(0, 6), "PV0002");
}

TEST(Controller, SubprogramsRepeatReturnToSequence) {
  Prog r(
      "#100 = 0\nM98 P100 L3\n#101 = 1\nM98 P200\nN50 #102 = 1\nN60 #103 = 1\nM30\n"
      "O100\n#100 = #100 + 1\nM99\n"
      "O200\nM99 P60\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_EQ(r.store.common(100).value, 3.0);
  EXPECT_EQ(r.store.common(101).value, 1.0);
  EXPECT_TRUE(r.store.common(102).null);  // M99 P60 skips N50
  EXPECT_EQ(r.store.common(103).value, 1.0);
}

TEST(Controller, SubprogramFromSearchPath) {
  fs::path dir = temp_dir() / "lib";
  fs::create_directories(dir);
  std::ofstream(dir / "O4321.nc") << "O4321\n#100 = 42\nM99\n";
  Options o;
  o.program_path.push_back(dir.string());
  Prog r("M98 P4321\nM30\n", "mill-3axis", o);
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_EQ(r.store.common(100).value, 42.0);
  Prog missing("M98 P4322\n");
  EXPECT_EQ(missing.first_error().substr(0, 6), "PS0076");
}

TEST(Controller, G65ArgumentsAndLocalLevels) {
  Prog r(
      "#1 = 99\nG65 P9000 A1. B2. I3. J4. K5. I6. X7. R8.\n#100 = #1\nM30\n"
      "O9000\n#101 = #1\n#102 = #2\n#103 = #4\n#104 = #5\n#105 = #6\n#106 = #7\n#107 = #24\n"
      "#108 = #18\n#109 = #9\nG65 P9001 A5.\n#110 = #1\nM99\n"
      "O9001\n#111 = #1\n#112 = #2\nM99\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  auto v = [&](int n) { return r.store.common(n); };
  EXPECT_EQ(v(100).value, 99.0);  // caller's #1 untouched
  EXPECT_EQ(v(101).value, 1.0);
  EXPECT_EQ(v(102).value, 2.0);
  EXPECT_EQ(v(103).value, 3.0);  // I -> #4
  EXPECT_EQ(v(104).value, 4.0);
  EXPECT_EQ(v(105).value, 5.0);
  EXPECT_EQ(v(106).value, 6.0);  // second I -> #7 (specification II)
  EXPECT_EQ(v(107).value, 7.0);  // X -> #24
  EXPECT_EQ(v(108).value, 8.0);  // R -> #18
  EXPECT_TRUE(v(109).null);      // F not given
  EXPECT_EQ(v(110).value, 1.0);  // nested call does not touch this level
  EXPECT_EQ(v(111).value, 5.0);
  EXPECT_TRUE(v(112).null);
  // Arguments without a decimal point are in least increments too.
  Prog inc("G65 P9002 A1 X1\nM30\nO9002\n#100 = #1\n#101 = #24\nM99\n");
  ASSERT_TRUE(inc.ok) << inc.first_error();
  EXPECT_NEAR(inc.store.common(100).value, 0.001, 1e-15);
  EXPECT_NEAR(inc.store.common(101).value, 0.001, 1e-15);
}

TEST(Controller, NestingLimitAndUserAlarm) {
  Prog r("M98 P1\nM30\nO1\nM98 P1\nM99\n");
  EXPECT_EQ(r.first_error().substr(0, 6), "PS0077");
  Prog g("G65 P2\nM30\nO2\nG65 P2\nM99\n");
  EXPECT_EQ(g.first_error().substr(0, 6), "PS0077");
  Prog a("#3000 = 12 (SPINDLE NOT READY)\n");
  EXPECT_EQ(a.first_error(), "MC3012 SPINDLE NOT READY");
}

TEST(Controller, BlockSkipSwitches) {
  Options o;
  o.block_skip[1] = true;
  Prog on(std::string(kHead) + "G0 X1.\n/G0 X2.\n/2 G0 X3.\nM30\n", "mill-3axis", o);
  ASSERT_TRUE(on.ok);
  EXPECT_NEAR(on.last().end(0), -97.0, 1e-12);
  EXPECT_EQ(on.rec.motions.size(), 2u);
  Prog off(std::string(kHead) + "G0 X1.\n/G0 X2.\n/2 G0 X3.\nM30\n");
  EXPECT_EQ(off.rec.motions.size(), 3u);
}

TEST(Controller, ProgramEndsAtM30AndIgnoresWhatFollows) {
  Prog r(std::string(kHead) + "G0 X1.\nM30\nG0 X2.\n");
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.rec.motions.size(), 1u);
  EXPECT_TRUE(r.ctl.summary().ended_by_m30);
}

TEST(Controller, StreamsInConstantMemory) {
  // Peak RSS after a 300k-block run must not exceed that after a 30k-block
  // run by more than 2 MiB: the program is never held in memory.
  auto gen = [](const fs::path& p, int n) {  // streamed: the test holds no copy either
    std::ofstream out(p);
    out << "G21 G90 G54\nG10 L2 P1 X-100. Y-50. Z-300.\nG1 F1000.\n";
    for (int k = 0; k < n; ++k) out << "X" << k % 100 << ".123 Y" << k % 50 << ".5 Z-1.\n";
    out << "M30\n";
  };
  struct Null : MotionSink {
    long n = 0;
    void on_motion(const Motion&) override { ++n; }
  };
  auto run = [&](int n) {
    fs::path p = temp_dir() / ("stream" + std::to_string(n) + ".nc");
    gen(p, n);
    const machines::MachineConfig& cfg = machine("mill-3axis");
    offsets::Store store = make_store(cfg.nominal);
    Controller c(cfg.nominal, store);
    Null sink;
    std::vector<Diagnostic> d;
    EXPECT_TRUE(c.run_file(p.string(), sink, d));
    EXPECT_EQ(sink.n, n);
    fs::remove(p);
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;  // KiB
  };
  long small = run(30000);
  long large = run(300000);
  EXPECT_LT(large - small, 2048) << "peak RSS grew from " << small << " KiB to " << large << " KiB";
}

// ---- issue 9 §4: tool length in incremental mode, H conventions, calls,
// hang guards. Oracles: Fanuc's G43 rule (the gauge line moves by the
// command plus the change of offset), kin::tool_pose for the commanded tip.

namespace {
// The commanded tip of a motion's end point in the work frame, computed the
// way the trace does it: FK of the belief model at the motion's tool length,
// minus the motion's work origin.
Eigen::Vector3d commanded_tip(const Motion& m) {
  return kin::tool_pose(*m.belief, m.end, m.tool_length_mm).tip - m.work_origin_mm;
}
}  // namespace

TEST(Controller, IncrementalG43MovesByCommandPlusOffsetChange) {
  // G54 Z = -300; H1 = -4. From work Z0 (machine -300): G91 G43 Z-32. H1
  // moves the gauge line by -32 + (-4) = -36 and leaves the tip at Z-32.
  Prog r(std::string(kHead) +
         "G10 L10 P1 R-4.\nG10 L10 P2 R10.\nG0 Z0.\nG91 G43 Z-32. H1\nG91 Z0. H2\nG91 G44 Z0. H2\n"
         "G91 G49 Z5.\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  const auto& m = r.rec.motions;
  ASSERT_EQ(m.size(), 5u);
  EXPECT_NEAR(m[1].end(2) - m[1].start(2), -36.0, 1e-12);
  EXPECT_NEAR(m[1].end(2), -300.0 - 32.0 - 4.0, 1e-12);
  // H1 -> H2 (-4 -> +10) with Z0.: the gauge line moves +14, the tip stays.
  EXPECT_NEAR(m[2].end(2) - m[2].start(2), 14.0, 1e-12);
  // G43 -> G44 with H2: offset +10 -> -10, the gauge line moves -20.
  EXPECT_NEAR(m[3].end(2) - m[3].start(2), -20.0, 1e-12);
  // G49 (offset -10 -> 0) with Z5.: the gauge line moves 5 + 10.
  EXPECT_NEAR(m[4].end(2) - m[4].start(2), 15.0, 1e-12);
  EXPECT_NEAR(r.ctl.work_position()(2), -32.0 + 5.0, 1e-12);
}

TEST(Controller, CommandedTipIsTheProgrammedPointForAnyH) {
  for (double h : {100.0, -354.25}) {
    // G54 Z -400 for the gauge-line H, 0 for the one measured from the table.
    Prog r(std::string("G21 G90 G17 G49\nG10 L2 P1 X-100. Y-50. Z") + (h > 0 ? "-400." : "0.") + "\nG54\nG10 L10 P1 R" +
           std::to_string(h) + "\nG0 G43 X10. Y5. Z100. H1\nG1 Z90. F500.\nM30\n");
    ASSERT_TRUE(r.ok) << r.first_error();
    for (const Motion& m : r.rec.motions) {
      EXPECT_NEAR(commanded_tip(m).x(), 10.0, 1e-9) << "H " << h;
      EXPECT_NEAR(commanded_tip(m).y(), 5.0, 1e-9) << "H " << h;
    }
    EXPECT_NEAR(commanded_tip(r.rec.motions[0]).z(), 100.0, 1e-9) << "H " << h;
    EXPECT_NEAR(commanded_tip(r.rec.motions[1]).z(), 90.0, 1e-9) << "H " << h;
    EXPECT_NEAR(r.ctl.work_position()(2), 90.0, 1e-12);
  }
}

TEST(Controller, ToolLengthMeasuredFromTheTable) {
  // H measured from the table: H1 = machine Z of the gauge line with the tip
  // on the reference surface (-354.25); a zero-length tool would touch it at
  // -454.25 (tool_reference_z_mm), so the physical tool is 100 mm long.
  Options o;
  o.tool_length_reference = ToolLengthReference::Table;
  o.tool_reference_z_mm = -454.25;
  Prog r(
      "G21 G90 G17 G49\nG10 L2 P1 X-100. Y-50. Z0.\nG54\nG10 L10 P1 R-354.25\n"
      "G0 G43 X10. Y5. Z100. H1\nG1 Z90. F500.\nM30\n",
      "mill-3axis", o);
  ASSERT_TRUE(r.ok) << r.first_error();
  const Motion& m = r.rec.motions[1];
  EXPECT_NEAR(m.end(2), 90.0 - 354.25, 1e-12);  // G43: Z + G54 Z + H
  EXPECT_NEAR(m.tool_length_mm, 100.0, 1e-12);
  EXPECT_NEAR(r.ctl.tool_length_mm(), 100.0, 1e-12);
  EXPECT_NEAR(commanded_tip(m).z(), 90.0, 1e-9);
  EXPECT_NEAR(commanded_tip(m).x(), 10.0, 1e-9);
  // The tip in the table frame: the gauge line 100 mm above it.
  EXPECT_NEAR(kin::tool_pose(*m.belief, m.end, m.tool_length_mm).tip.z(), m.end(2) - 100.0, 1e-9);
}

TEST(Controller, SubprogramCallsRunInConstantMemory) {
  // Peak RSS after 300k M98/G65 calls must not exceed that after 30k calls by
  // more than 2 MiB (a call interns its file once, reuses its reader).
  auto run = [&](int n) {
    fs::path p = temp_dir() / ("calls" + std::to_string(n) + ".nc");
    {
      std::ofstream out(p);
      out << "#100 = 0\nWHILE [#100 LT " << n / 2 << "] DO1\nM98 P7001\nG65 P7002 A1.\nEND1\nM30\n"
          << "O7001\n#100 = #100 + 1\nM99\nO7002\n#101 = #1\nM99\n";
    }
    const machines::MachineConfig& cfg = machine("mill-3axis");
    offsets::Store store = make_store(cfg.nominal);
    Controller c(cfg.nominal, store);
    Recorder sink;
    std::vector<Diagnostic> d;
    EXPECT_TRUE(c.run_file(p.string(), sink, d)) << (d.empty() ? "" : d.back().message);
    EXPECT_EQ(store.common(100).value, n / 2);
    fs::remove(p);
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;  // KiB
  };
  long small = run(30000);
  long large = run(300000);
  EXPECT_LT(large - small, 2048) << "peak RSS grew from " << small << " KiB to " << large << " KiB";
}

TEST(Controller, SubprogramInAnotherFileAndGotoAcrossCalls) {
  // The same GOTO inside a subprogram called from two files jumps to its own
  // program's N, every call.
  fs::path dir = temp_dir() / "lib";
  fs::create_directories(dir);
  std::ofstream(dir / "O7100.nc") << "O7100\nGOTO 20\nN10 #110 = 1\nN20 #111 = #111 + 1\nM99\n";
  Options o;
  o.program_path = {dir.string()};
  Prog r("#111 = 0\nM98 P7100\nM98 P7200\nM98 P7100\nM30\nO7200\nGOTO 10\nN20 #120 = 9\nM99\nN10 #121 = 5\nM99\n",
         "mill-3axis", o);
  ASSERT_TRUE(r.ok) << r.first_error();
  EXPECT_EQ(r.store.common(111).value, 2.0);
  EXPECT_TRUE(r.store.common(110).null);
  EXPECT_TRUE(r.store.common(120).null);
  EXPECT_EQ(r.store.common(121).value, 5.0);
}

TEST(Controller, ProgramLibraryFindsSubprograms) {
  // A ProgramLibrary answers where O<n> lives; the controller asks it before
  // its own file search.
  fs::path f = write("libprog.nc", "O7300\n#130 = 3\nM99\n");
  struct OneProgram : ProgramLibrary {
    fs::path file;
    int asked = 0;
    std::optional<std::string> find(long number) override {
      ++asked;
      if (number == 7300) return file.string();
      return std::nullopt;
    }
  } lib;
  lib.file = f;
  const machines::MachineConfig& cfg = machine("mill-3axis");
  offsets::Store store = make_store(cfg.nominal);
  Controller c(cfg.nominal, store);
  c.attach_program_library(&lib);
  Recorder sink;
  std::vector<Diagnostic> d;
  fs::path main = write("libmain.nc", "M98 P7300\nM98 P7300\nM98 P7301\nM30\n");
  EXPECT_FALSE(c.run_file(main.string(), sink, d));
  EXPECT_EQ(store.common(130).value, 3.0);
  ASSERT_FALSE(d.empty());
  EXPECT_EQ(d.back().code, "PS0076");
  EXPECT_EQ(d.back().where.line, 3);
  EXPECT_GE(lib.asked, 2);  // 7300 at least once, 7301 once
}

TEST(Controller, WallTimeGuardStopsAnEndlessLoop) {
  // The clock is injected: every call advances it by 1 s, so the 30 s
  // limit trips after a fixed number of checks, independent of the machine.
  double now = 0.0;
  Options o;
  o.clock = [&now] { return now += 1.0; };
  o.max_run_seconds = 30.0;
  Prog r("#1 = 0\nWHILE [1 EQ 1] DO1\n#1 = #1 + 1\nEND1\nM30\n", "mill-3axis", o);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_error().substr(0, 6), alarm::kRunTimeLimit);
  EXPECT_GT(now, 30.0);
  EXPECT_LT(now, 40.0);
  Prog m99("G0 X1.\nM99\n", "mill-3axis", o);  // a main program ending in M99
  EXPECT_EQ(m99.first_error().substr(0, 6), alarm::kRunTimeLimit);
}

TEST(Controller, MotionCountGuard) {
  Options o;
  o.max_motions = 50;
  Prog r(std::string(kHead) + "N1 G0 X1.\nG0 X2.\nGOTO 1\n", "mill-3axis", o);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_error().substr(0, 6), alarm::kMotionLimit);
  EXPECT_EQ(r.rec.motions.size(), 50u);
  Prog fine(std::string(kHead) + "G0 X1.\nG0 X2.\nM30\n", "mill-3axis", o);
  EXPECT_TRUE(fine.ok);
}

TEST(Controller, WorkPositionIsAFunctionOfState) {
  // G52 and G92 shift the work frame; work_position() reads the frame it is
  // given (a const call twice gives the same answer, before and after a
  // read of #5041 that used to refresh a cache).
  Prog r(std::string(kHead) + "G0 X10. Y10. Z-10.\nG52 X5.\nG92 Y3.\n#100 = #5041\n#101 = #5042\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  const Controller& c = r.ctl;
  EXPECT_NEAR(c.work_position()(0), 5.0, 1e-12);  // 10 - G52 5
  EXPECT_NEAR(c.work_position()(1), 3.0, 1e-12);  // G92 made it 3
  EXPECT_NEAR(r.store.common(100).value, 5.0, 1e-12);
  EXPECT_NEAR(r.store.common(101).value, 3.0, 1e-12);
  EXPECT_NEAR(c.work_origin()(0), -100.0 + 5.0, 1e-12);
}

TEST(Controller, MachineKeyToolLengthReference) {
  // The machine YAML key that says what H is, plumbed as pivot run does it.
  std::ifstream in(std::string(PIVOT_SOURCE_DIR) + "/machines/mill-3axis.yaml");
  const std::string base((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  machines::LoadResult table =
      machines::load_text(base + "tool_length_reference: table\ntool_reference_z_mm: -454.25\n", "t.yaml");
  ASSERT_TRUE(table.config) << (table.diagnostics.empty() ? "" : format(table.diagnostics[0]));
  EXPECT_TRUE(table.config->tool_length_from_table);
  EXPECT_EQ(table.config->tool_reference_z_mm, -454.25);
  machines::LoadResult plain = machines::load_text(base, "p.yaml");
  ASSERT_TRUE(plain.config);
  EXPECT_FALSE(plain.config->tool_length_from_table);
  // Bad input: a value outside the two conventions, or a table without its Z.
  machines::LoadResult bad = machines::load_text(base + "tool_length_reference: spindle\n", "b.yaml");
  ASSERT_FALSE(bad.config);
  ASSERT_FALSE(bad.diagnostics.empty());
  EXPECT_NE(bad.diagnostics[0].message.find("gauge_line, table"), std::string::npos) << bad.diagnostics[0].message;
  EXPECT_GT(bad.diagnostics[0].where.line, 1);
  machines::LoadResult no_z = machines::load_text(base + "tool_length_reference: table\n", "z.yaml");
  EXPECT_FALSE(no_z.config);
}

// ---- issue 9: the five-axis modes are one value in ModalState ----

TEST(Controller, FiveAxisModesAreOneValueAndExcludeEachOther) {
  const std::string head = "G21 G90 G54\nG10 L10 P1 R100.\nG0 X0 Y0 Z-100. B0 C0\n";
  auto mode_after = [&](const std::string& body) {
    Prog r(head + body, "bc-trunnion");
    EXPECT_TRUE(r.ok) << body << ": " << r.first_error();
    return r.ctl.modal();
  };
  // Each mode carries its own data; cancelling one leaves DPP.
  const ModalState tcp = mode_after("G43.4 H1\n");
  ASSERT_EQ(programming_mode(tcp), kin::ProgrammingMode::Rtcp);
  EXPECT_EQ(std::get<five_axis::Tcp>(tcp.five_axis).code, 434);
  EXPECT_NEAR(std::get<five_axis::Tcp>(tcp.five_axis).length_mm, 100.0, 1e-12);
  EXPECT_EQ(programming_mode(mode_after("G43.4 H1\nG49\n")), kin::ProgrammingMode::Dpp);
  const ModalState fixture = mode_after("G54.2 P3\n");
  ASSERT_EQ(programming_mode(fixture), kin::ProgrammingMode::Rtdfo);
  EXPECT_EQ(std::get<five_axis::FixtureOffset>(fixture.five_axis).p, 3);
  EXPECT_EQ(programming_mode(mode_after("G54.2 P3\nG54.2 P0\n")), kin::ProgrammingMode::Dpp);
  const ModalState tw = mode_after("G68.2 X1. Y2. Z3. I0 J90. K0\n");
  ASSERT_EQ(programming_mode(tw), kin::ProgrammingMode::Tw);
  EXPECT_NEAR((std::get<five_axis::TiltedPlane>(tw.five_axis).origin - Eigen::Vector3d(1, 2, 3)).norm(), 0.0, 1e-12);
  // Euler Z-X-Z (0, 90, 0): the feature Z axis is the work frame's -Y.
  EXPECT_NEAR((std::get<five_axis::TiltedPlane>(tw.five_axis).rotation.col(2) - Eigen::Vector3d(0, -1, 0)).norm(), 0.0,
              1e-12);
  EXPECT_EQ(programming_mode(mode_after("G68.2 X0 Y0 Z0 I0 J0 K0\nG69\n")), kin::ProgrammingMode::Dpp);

  // Mutual exclusion: PS5421 whichever mode is on first, also within one
  // block (G43.4 and G54.2 P1 together used to turn both on).
  for (const char* body : {"G43.4 H1 G54.2 P1\n", "G54.2 P1\nG43.4 H1\n", "G43.4 H1\nG68.2 X0 Y0 Z0 I0 J0 K0\n",
                           "G54.2 P1\nG68.2 X0 Y0 Z0 I0 J0 K0\n", "G68.2 X0 Y0 Z0 I0 J0 K0\nG54.2 P1\n",
                           "G68.2 X0 Y0 Z0 I0 J0 K0\nG43.4 H1\n"}) {
    Prog r(head + body, "bc-trunnion");
    EXPECT_FALSE(r.ok) << body;
    EXPECT_EQ(r.first_error().substr(0, 6), alarm::kFiveAxisConflict) << body << ": " << r.first_error();
    const bool one_block = std::string(body).find('\n') + 1 == std::string(body).size();
    EXPECT_EQ(programming_mode(r.ctl.modal()) == kin::ProgrammingMode::Dpp, one_block)
        << body << ": the mode on before the alarm stays on";
  }
}

// G09 (group 00, one shot) and G05.1 Q1 / Q0 (AI contour control, modal)
// decoded into ModalState; the motion of a G09 block carries its flag
// (docs/servo.md "Segment joins"; FANUC.md: both legal, also under TCP).
TEST(Controller, G09IsOneShotAndG051IsModal) {
  Prog r(std::string(kHead) + "G1 X10. F600.\nG09 X20.\nX30.\nM30\n");
  ASSERT_TRUE(r.ok) << r.first_error();
  ASSERT_EQ(r.rec.motions.size(), 3u);
  EXPECT_FALSE(r.rec.motions[0].exact_stop_block);
  EXPECT_TRUE(r.rec.motions[1].exact_stop_block);  // its block only
  EXPECT_FALSE(r.rec.motions[2].exact_stop_block);
  EXPECT_FALSE(r.ctl.modal().exact_stop_block);
  Prog g09_last(std::string(kHead) + "G1 X10. F600.\nG09 X20.\n");
  ASSERT_TRUE(g09_last.ok);
  EXPECT_TRUE(g09_last.ctl.modal().exact_stop_block);  // the state after the G09 block

  Prog on(std::string(kHead) + "G05.1 Q1\nG1 X10. F600.\nX20.\n");
  ASSERT_TRUE(on.ok) << on.first_error();
  EXPECT_TRUE(on.ctl.modal().ai_contour);
  EXPECT_EQ(on.ctl.modal().path_mode, 640);  // group 15 kept underneath
  Prog off(std::string(kHead) + "G61\nG05.1 Q1\nG1 X10. F600.\nG05.1 Q0\nX20.\n");
  ASSERT_TRUE(off.ok) << off.first_error();
  EXPECT_FALSE(off.ctl.modal().ai_contour);
  EXPECT_EQ(off.ctl.modal().path_mode, 610);  // back to G61

  Prog no_q(std::string(kHead) + "G05.1\n");
  EXPECT_FALSE(no_q.ok);
  EXPECT_EQ(no_q.first_error(), "PS0010 G05.1 needs Q1 (look-ahead on) or Q0 (off)");
  ASSERT_FALSE(no_q.diags.empty());
  EXPECT_EQ(no_q.diags[0].where.line, 4);
  EXPECT_EQ(no_q.diags[0].where.column, 1);
  Prog q2(std::string(kHead) + "G05.1 Q2\n");
  EXPECT_FALSE(q2.ok);
  EXPECT_EQ(q2.first_error(), "PS0010 G05.1 Q2: Q1 (look-ahead on) or Q0 (off)");
  Prog q_dot(std::string(kHead) + "G05.1 Q1.\n");
  EXPECT_EQ(q_dot.first_error(), "PS0007 G05.1 Q takes no decimal point");
}

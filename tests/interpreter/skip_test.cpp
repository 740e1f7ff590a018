// G31 skip and POPEN / DPRNT / PCLOS, against a fake skip sensor whose
// trigger is a plane (the oracle: where the straight move crosses it).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "pivot/interp/controller.hpp"
#include "pivot/machines/config.hpp"

using namespace pivot;
using namespace pivot::interp;
namespace fs = std::filesystem;

namespace {

struct Recorder : MotionSink {
  std::vector<Motion> motions;
  void on_motion(const Motion& m) override { motions.push_back(m); }
};

// Skip signal when machine X reaches `x` (from either side).
struct PlaneSensor : SkipSensor {
  double x = 0;
  int calls = 0;
  std::optional<double> trigger(const Motion& m) override {
    ++calls;
    const double a = m.start(0), b = m.end(0);
    if ((a - x) * (b - x) > 0 || a == b) return std::nullopt;
    return (x - a) / (b - a);
  }
};

struct Printer : PrintDevice {
  std::vector<std::string> lines;
  int opens = 0, closes = 0;
  void open() override { ++opens; }
  void print_line(std::string_view s) override { lines.emplace_back(s); }
  void close() override { ++closes; }
};

struct Exec {
  Exec(const std::string& text, double plane_x, Options o = {}) : store(make()), ctl(cfg().nominal, store, o) {
    sensor.x = plane_x;
    ctl.attach_skip_sensor(&sensor);
    ctl.attach_print_device(&printer);
    static int n = 0;
    fs::path p =
        fs::temp_directory_path() / ("pivot-skip-" + std::to_string(::getpid()) + "-" + std::to_string(n++) + ".nc");
    std::ofstream(p) << text;
    ok = ctl.run_file(p.string(), rec, diags);
  }
  static const machines::MachineConfig& cfg() {
    static machines::MachineConfig c =
        *machines::load(std::string(PIVOT_SOURCE_DIR) + "/machines/mill-3axis.yaml").config;
    return c;
  }
  static offsets::Store make() {
    std::vector<std::string> names;
    std::vector<bool> rot;
    for (const kin::Axis& a : cfg().nominal.axes) {
      names.push_back(a.name);
      rot.push_back(false);
    }
    return offsets::Store(names, rot);
  }
  std::string error() const {
    for (const Diagnostic& d : diags)
      if (d.severity == Severity::Error) return d.code + " " + d.message;
    return "";
  }
  offsets::Store store;
  Controller ctl;
  PlaneSensor sensor;
  Printer printer;
  Recorder rec;
  std::vector<Diagnostic> diags;
  bool ok = false;
};

const char* kHead = "G21 G90 G17 G40 G49 G80\nG10 L2 P1 X-100. Y-50. Z-300.\nG54\n";

}  // namespace

TEST(Skip, G31StopsWhereTheSignalComesOnAndSetsTheSkipVariables) {
  Exec r(std::string(kHead) +
             "G0 X0 Y0 Z0\n"
             "G31 X50. Y10. F100.\n"  // machine X from -100 to -50: the plane at -80 is 40 % of the way
             "POPEN\n"
             "DPRNT[SKIP*#5061[34]*#5062[34]*#5063[34]*MACHINE*#5021[34]*G#4001[20]]\n"
             "G91 G1 X1. F100.\n"
             "PCLOS\n"
             "M30\n",
         -80.0);
  ASSERT_TRUE(r.ok) << r.error();
  ASSERT_EQ(r.printer.lines.size(), 1u);
  EXPECT_EQ(r.printer.lines[0], "SKIP 20.0000 4.0000 0.0000 MACHINE -80.0000 G0");  // G31 leaves group 01 at G00
  EXPECT_EQ(r.printer.opens, 1);
  EXPECT_EQ(r.printer.closes, 1);
  // the G31 motion ends at the trigger, takes 40 % of the time, and the next move starts there
  const Motion& skip = r.rec.motions[1];
  EXPECT_EQ(skip.kind, MotionKind::Linear);
  EXPECT_NEAR(skip.end(0), -80.0, 1e-12);
  EXPECT_NEAR(skip.end(1), -46.0, 1e-12);
  EXPECT_NEAR(skip.duration_s, 0.4 * std::hypot(50.0, 10.0) / 100.0 * 60.0, 1e-9);
  EXPECT_NEAR(r.ctl.machine_position()(0), -79.0, 1e-12);
  EXPECT_EQ(r.ctl.summary().skips, 1);
  EXPECT_EQ(r.ctl.summary().printed_lines, 1);
}

TEST(Skip, NoSignalIsAnAlarmAndTheBlockChangesNothing) {
  Exec r(std::string(kHead) + "G0 X0 Y0 Z0\nG31 X5. F100.\nM30\n", -80.0);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error(), "PV0010 G31 reached its end point without a skip signal (no contact)");
  EXPECT_NEAR(r.ctl.machine_position()(0), -100.0, 1e-12);
  EXPECT_EQ(r.rec.motions.size(), 1u);
}

TEST(Skip, FanucPlainBehaviourWithoutTheAlarmOption) {
  Options o;
  o.skip_alarm_without_signal = false;
  Exec r(std::string(kHead) + "G0 X0 Y0 Z0\nG31 X5. F100.\nPOPEN\nDPRNT[#5061[13]]\nM30\n", -80.0, o);
  ASSERT_TRUE(r.ok) << r.error();
  EXPECT_EQ(r.printer.lines.at(0), "5.000");
  EXPECT_NEAR(r.ctl.machine_position()(0), -95.0, 1e-12);
}

TEST(Skip, G31RefusesArcWordsAndNeedsFeed) {
  Exec a(std::string(kHead) + "G0 X0 Y0 Z0\nG31 X5. R3. F100.\n", -80.0);
  EXPECT_EQ(a.error(), "PV0011 G31 takes X Y Z and F only, not R");
  Exec b(std::string(kHead) + "G0 X0 Y0 Z0\nG31 X5.\n", -98.0);
  EXPECT_EQ(b.error().substr(0, 6), "PS0011");
}

TEST(Dprnt, FormatsLikeTheControl) {
  Exec r(
      "POPEN\n#1 = 12.3456\n#2 = -0.0004\n#3 = -7.25\n#4 = 42.\n"
      "DPRNT[A#1[23]*B#2[13]*C#3[12]*D#4[20]*E#9[12],X]\nPCLOS\nM30\n",
      0.0);
  ASSERT_TRUE(r.ok) << r.error();
  // sign only when negative and not rounded to 0, no leading zeros, b decimals
  // rounded half away from zero, no point for b = 0, null prints as 0, '*' a blank
  EXPECT_EQ(r.printer.lines.at(0), "A12.346 B0.000 C-7.25 D42 E0.00,X");
}

// prepare()'s short path for plain positioning blocks (interpreter/src/plain.cpp)
// against the general steps: every program in the repository (programs/, the
// goldens, the bad-input corpus, the fuzz corpora) run with
// Options::plain_fast_path on and off must give the same motions (every
// field, bit for bit), the same diagnostics and the same end state. The
// oracle is the general path, which the goldens check on their own.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "../support/controller_harness.hpp"

namespace fs = std::filesystem;
using namespace pivot;

namespace {

// Exact text of a double (hex float: -0 and every bit are kept).
void put(std::string& s, double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, " %a", v);
  s += buf;
}
void put(std::string& s, const Eigen::Ref<const Eigen::VectorXd>& v) {
  s += " [";
  for (Eigen::Index i = 0; i < v.size(); ++i) put(s, v(i));
  s += " ]";
}

struct PathText {
  std::string& s;
  void operator()(const interp::path::Joint&) const { s += " joint"; }
  void operator()(const interp::path::Arc& a) const {
    s += " arc " + std::to_string(a.plane_a) + " " + std::to_string(a.plane_b);
    for (double v : {a.center_a, a.center_b, a.radius_start, a.radius_end, a.start_angle, a.sweep}) put(s, v);
  }
  void operator()(const interp::path::TipLinear& t) const {
    s += " tip-linear";
    put(s, t.tip_start);
    put(s, t.tip_end);
  }
  void operator()(const interp::path::TipArc& t) const {
    s += " tip-arc";
    for (const Eigen::Vector3d& v : {t.center, t.e1, t.e2, t.e3}) put(s, v);
    for (double v : {t.radius_start, t.radius_end, t.start_angle, t.sweep, t.rise}) put(s, v);
  }
  void operator()(const interp::path::FixtureOffset& f) const {
    s += " fixture";
    put(s, f.prog_start);
    put(s, f.prog_end);
    put(s, f.fixture_point);
    put(s, f.fixture_ref);
  }
  void operator()(const interp::path::MachineLinear& m) const {
    s += " machine-linear";
    put(s, m.prog_start);
    put(s, m.prog_end);
    put(s, m.origin);
  }
};

std::string text(const interp::Motion& m) {
  std::string s = std::string(interp::motion_kind_name(m.kind)) + " " + (m.file ? *m.file : "-") + ":" +
                  std::to_string(m.line) + " N" + std::to_string(m.n_number) + " tag " + (m.tag ? *m.tag : "-") + ":" +
                  std::to_string(m.tag_line);
  put(s, m.start);
  put(s, m.end);
  for (double v : {m.start_time_s, m.duration_s, m.feed_mm_per_min, m.tool_length_mm, m.physical_tool_length_mm})
    put(s, v);
  put(s, m.work_origin_mm);
  s += " belief " + (m.belief ? m.belief->name : std::string("-"));
  if (m.belief) {  // the belief's geometry (the G54-pivot model moves with the work offset)
    for (const kin::Axis& a : m.belief->axes) {
      put(s, a.point);
      put(s, a.direction);
    }
  }
  s += m.belief_pose ? " pose" : " no-pose";
  std::visit(PathText{s}, m.path);
  s += m.hybrid ? " hybrid" : " serial";
  s += " " + std::to_string(m.path_mode) + (m.exact_stop_block ? " G09" : "");
  return s;
}

struct Outcome {
  bool ok = false;
  long plain_candidates = 0;  // G00 / G01 motions along the axes with the G54-pivot belief
  std::vector<std::string> motions;
  std::vector<std::string> diags;
  std::string end;  // summary and final position
};

// Motions are kept as text so that a long program does not keep its models alive.
struct TextRecorder : interp::MotionSink {
  Outcome* out;
  void on_motion(const interp::Motion& m) override {
    out->motions.push_back(text(m));
    if ((m.kind == interp::MotionKind::Rapid || m.kind == interp::MotionKind::Linear) && m.belief_pose &&
        std::holds_alternative<interp::path::Joint>(m.path))
      ++out->plain_candidates;
  }
};

enum class Store { Empty, Offsets };

Outcome run(const fs::path& program, const machines::MachineConfig& cfg, Store setup, bool fast) {
  offsets::Store store = interp::make_store(cfg.nominal);
  if (setup == Store::Offsets) {
    // Where a shop would put them: each linear axis's work offsets inside
    // its travel (Z well below the top, for the tool length), the rotaries'
    // at 0, and lengths on every tool, so that every sum is exercised and
    // programs written for a set-up machine run instead of overtravelling.
    const kin::MachineModel& mm = cfg.nominal;
    for (int i = 0; i < mm.axis_count(); ++i) {
      const kin::Axis& a = mm.axes[static_cast<size_t>(i)];
      if (a.type != kin::AxisType::Linear) continue;
      const bool z = i == 2;
      const double base = z ? a.max - 0.45 * (a.max - a.min) : 0.5 * (a.min + a.max);
      store.set_work(offsets::kExternal, i, 0.125 * (i + 1));
      for (int w = offsets::kG54; w <= offsets::kG59; ++w) store.set_work(w, i, base - 3.3 * (w - 1) + 0.01 * i);
    }
    for (int t = 1; t <= 20; ++t) {
      store.tool(t).h_geometry_mm = 40.0 + 1.3 * t;
      store.tool(t).h_wear_mm = -0.017 * t;
      store.tool(t).d_geometry_mm = 0.5 * t;
    }
  }
  interp::Options o;
  o.plain_fast_path = fast;
  o.max_motions = 50000;
  o.max_loop_iterations = 50000;
  o.clock = [] { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); };
  o.max_run_seconds = 20;
  interp::Controller ctl(cfg.nominal, store, o);
  Outcome r;
  TextRecorder rec;
  rec.out = &r;
  std::vector<Diagnostic> diags;
  r.ok = ctl.run_file(program.string(), rec, diags);
  for (const Diagnostic& d : diags)
    r.diags.push_back(d.code + " " + d.where.file + ":" + std::to_string(d.where.line) + ":" +
                      std::to_string(d.where.column) + " " + d.message);
  const interp::RunSummary& s = ctl.summary();
  r.end =
      "blocks " + std::to_string(s.blocks) + " motions " + std::to_string(s.motions) + (s.ended_by_m30 ? " M30" : "");
  put(r.end, s.time_s);
  put(r.end, ctl.machine_position());
  put(r.end, ctl.work_position());
  const interp::ModalState& m = ctl.modal();  // every plain field of the modal state
  for (int v : {m.motion,
                m.plane,
                m.distance,
                m.feed_mode,
                m.units,
                m.cutter,
                m.length,
                m.canned,
                m.retract,
                m.work,
                m.path_mode,
                m.rotation,
                static_cast<int>(m.exact_stop_block),
                static_cast<int>(m.ai_contour),
                m.work_index,
                m.h,
                m.d,
                m.spindle,
                m.tool_selected,
                m.tool_active,
                m.last_m,
                m.rot_a,
                m.rot_b,
                m.g10_l52,
                static_cast<int>(m.five_axis.index())})
    r.end += " " + std::to_string(v);
  for (double v : {m.feed, m.spindle_rpm, m.rot_ca, m.rot_cb, m.rot_angle}) put(r.end, v);
  return r;
}

std::vector<fs::path> corpus() {
  std::vector<fs::path> files;
  const fs::path src(PIVOT_SOURCE_DIR);
  for (const char* dir : {"programs", "tests/golden"})
    for (const auto& e : fs::recursive_directory_iterator(src / dir))
      if (e.is_regular_file() && (e.path().extension() == ".nc" || e.path().extension() == ".ngc"))
        files.push_back(e.path());
  for (const char* dir : {"tests/fuzz/corpus/nc", "tests/fuzz/corpus/nc5", "tests/fuzz/corpus/parser"})
    if (fs::is_directory(src / dir))
      for (const auto& e : fs::directory_iterator(src / dir))
        if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// The machines a program runs on here: its own (a golden case's machine.yaml
// or its (MACHINE name) comment), the five-axis bc-trunnion and the
// three-axis mill (a hybrid machine needs its transformation: not here).
std::vector<const machines::MachineConfig*> machines_for(const fs::path& program) {
  std::vector<const machines::MachineConfig*> out{&test::machine("bc-trunnion"), &test::machine("mill-3axis")};
  static std::map<std::string, machines::MachineConfig> own;
  const fs::path yaml = program.parent_path() / "machine.yaml";
  if (fs::exists(yaml)) {
    auto it = own.find(yaml.string());
    if (it == own.end()) {
      machines::LoadResult r = machines::load(yaml);
      if (r.config) it = own.emplace(yaml.string(), *r.config).first;
    }
    if (it != own.end()) out.push_back(&it->second);
  }
  std::string hint = interp::Controller::machine_hint(program.string());
  const std::string shipped = std::string(PIVOT_SOURCE_DIR) + "/machines/" + hint + ".yaml";
  if (!hint.empty() && hint.find('/') == std::string::npos && fs::exists(shipped) && hint != "bc-trunnion" &&
      hint != "mill-3axis") {
    machines::LoadResult r = machines::load(shipped);  // a hybrid machine has its own loader: not here
    if (r.config) out.push_back(&test::machine(hint));
  }
  return out;
}

TEST(PlainFastPath, EveryProgramGivesTheSameMotionsDiagnosticsAndEndStateBothWays) {
  const std::vector<fs::path> files = corpus();
  ASSERT_GT(files.size(), 500u) << "the corpus is missing";
  long runs = 0, motions = 0, alarms = 0, plain = 0;
  for (const fs::path& f : files)
    for (const machines::MachineConfig* cfg : machines_for(f))
      for (Store setup : {Store::Empty, Store::Offsets}) {
        const Outcome general = run(f, *cfg, setup, false);
        const Outcome fast = run(f, *cfg, setup, true);
        const std::string where = f.string() + " on " + cfg->nominal.name +
                                  (setup == Store::Offsets ? " with offsets" : " with an empty store");
        ++runs;
        motions += static_cast<long>(general.motions.size());
        plain += general.plain_candidates;
        alarms += general.ok ? 0 : 1;
        ASSERT_EQ(general.ok, fast.ok) << where;
        ASSERT_EQ(general.diags, fast.diags) << where;
        ASSERT_EQ(general.motions.size(), fast.motions.size()) << where;
        for (size_t k = 0; k < general.motions.size(); ++k)
          ASSERT_EQ(general.motions[k], fast.motions[k]) << where << ", motion " << k;
        ASSERT_EQ(general.end, fast.end) << where;
      }
  // The comparison means something only if the corpus moves the machine
  // (in motions the short path can plan) and alarms.
  EXPECT_GT(plain, 5000) << runs << " runs";
  EXPECT_GT(alarms, 500) << runs << " runs";
  std::printf("%ld runs, %ld motions (%ld G00 / G01 in DPP), %ld runs ended by an alarm\n", runs, motions, plain,
              alarms);
}

// A random program that moves between plain blocks and every state the short
// path must leave to the general steps (and back): incremental, inch, inverse
// time, arcs, work offsets and their writes, tool lengths, G52, G68, G51,
// G16, cutter compensation, canned cycles, macro words, decimals left out,
// sequence numbers, M / S / T words, dwells, repeated words.
std::string random_program(std::mt19937& rng, bool five_axis) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto num = [&](double lo, double hi, bool decimal = true) {
    char buf[48];
    const double v = lo + (hi - lo) * u(rng);
    if (decimal)
      std::snprintf(buf, sizeof buf, "%.4f", v);
    else
      std::snprintf(buf, sizeof buf, "%ld", std::lround(v * 1000.0));  // least input increments
    return std::string(buf);
  };
  std::string p = "G21 G90 G17 G40 G49 G80 G94 G54 F500.\nT1 M6\nS8000 M3\nG43 H1 G0 Z50.\n";
  bool inch = false, inc = false;
  for (int k = 0; k < 300; ++k) {
    const double scale = inch ? 1.0 / 25.4 : 1.0;
    const double r = u(rng);
    std::string b;
    if (u(rng) < 0.1) b += "N" + std::to_string(10 * k) + " ";
    if (r < 0.55) {  // a plain block, often
      const double pick = u(rng);
      b += pick < 0.3 ? "G1 " : pick < 0.4 ? "G0 " : pick < 0.45 ? "G01 " : "";
      const bool decimal = u(rng) > 0.1;
      const double span = inc ? 4.0 : 90.0;
      if (u(rng) < 0.8) b += "X" + num(-span * scale, span * scale, decimal) + " ";
      if (u(rng) < 0.7) b += "Y" + num(-span * scale, span * scale, decimal) + " ";
      if (u(rng) < 0.6) b += "Z" + num((inc ? -4.0 : -40.0) * scale, (inc ? 4.0 : 60.0) * scale, decimal) + " ";
      if (five_axis && u(rng) < 0.6) b += "B" + num(inc ? -3.0 : -50.0, inc ? 3.0 : 50.0) + " ";
      if (five_axis && u(rng) < 0.6) b += "C" + num(inc ? -10.0 : -170.0, inc ? 10.0 : 170.0) + " ";
      if (u(rng) < 0.3) b += "F" + num(100.0 * scale, 3000.0 * scale) + " ";
      if (u(rng) < 0.0007) b += "X1. ";   // a repeated axis word (alarm, unless X was not there)
      if (u(rng) < 0.0005) b += "F-1. ";  // negative feed
    } else if (r < 0.58) {
      inc = !inc;
      b += inc ? "G91" : "G90";
    } else if (r < 0.60) {
      inch = !inch;
      b += inch ? "G20" : "G21";
    } else {  // the other blocks with values in mm and absolute, from a plain state
      b += "G90 G21 G1\n";
      inc = inch = false;
    }
    if (r < 0.60) {
    } else if (r < 0.62) {
      b += "G93 G1 X" + num(-50 * scale, 50 * scale) + " F2.\nG94 F" + num(200 * scale, 900 * scale);
    } else if (r < 0.65) {
      b += u(rng) < 0.5 ? "G2 I5. J0\nG1" : "G3 I0 J-4.\nG1";  // back to G01: a plain block after an arc has no I J
    } else if (r < 0.68) {
      b += "G5" + std::to_string(4 + static_cast<int>(u(rng) * 6));
    } else if (r < 0.70) {
      b += "G10 L2 P1 X" + num(-20, 20) + " Y" + num(-20, 20);
    } else if (r < 0.72) {
      b += "G43 H" + std::to_string(1 + static_cast<int>(u(rng) * 5));
    } else if (r < 0.73) {
      b += "G49";
    } else if (r < 0.75) {
      b += u(rng) < 0.5 ? "G52 X" + num(-10, 10) + " Y" + num(-10, 10) : std::string("G52 X0 Y0");
    } else if (r < 0.77) {
      b += "G68 X0 Y0 R" + num(-30, 30) + "\nG1 X" + num(-20, 20) + " Y" + num(-20, 20) + " F500.\nG69";
    } else if (r < 0.79) {
      b += "G51 X0 Y0 P1500\nG1 X" + num(-20, 20) + " F500.\nG50";
    } else if (r < 0.80) {
      b += "G16\nG1 X20. Y" + num(0, 90) + " F500.\nG15";
    } else if (r < 0.82) {
      b += "G41 D1 G1 X" + num(-20, 20) + " Y" + num(-20, 20) + " F500.\nX" + num(-20, 20) + "\nG40 G1 X0 Y0";
    } else if (r < 0.84) {
      b += "G81 X" + num(-20, 20) + " Y" + num(-20, 20) + " Z-5. R2. F200.\nX" + num(-20, 20) + "\nG80";
    } else if (r < 0.87) {
      b += "#100 = " + num(-30, 30) + "\nG1 X#100 Y[#100 / 2] F[400 + 1]";
    } else if (r < 0.89) {
      b += u(rng) < 0.5 ? "M8" : "S9000 M3";
    } else if (r < 0.90) {
      b += "G4 P50";
    } else if (r < 0.91) {
      b += "G09 G1 X" + num(-20, 20);
    } else if (r < 0.92) {
      b += "G0 G1 X" + num(-20, 20) + " F300.";  // two group-01 codes: the last is valid
    } else if (r < 0.93) {
      b += "G61\nG1 X" + num(-20, 20) + "\nG64";
    } else if (r < 0.94) {
      b += "G53 G0 Z-10.";
    } else if (r < 0.95) {
      b += "G1 X" + num(-20, 20) + " (a comment) Y" + num(-20, 20);
    } else {
      b += "G1 X" + num(-20, 20) + " F" + num(100, 2000);
    }
    p += b + "\n";
  }
  return u(rng) < 0.5 ? p + "M30\n" : p;  // without M30 the last block's commit is the end state
}

TEST(PlainFastPath, RandomProgramsGiveTheSameMotionsDiagnosticsAndEndStateBothWays) {
  long motions = 0, plain = 0, alarms = 0;
  for (const char* machine : {"bc-trunnion", "mill-3axis"}) {
    std::mt19937 rng(20261225);
    for (int k = 0; k < 150; ++k) {
      const std::string program = random_program(rng, std::string(machine) == "bc-trunnion");
      const fs::path file = test::write_program(program);
      const Outcome general = run(file, test::machine(machine), Store::Offsets, false);
      const Outcome fast = run(file, test::machine(machine), Store::Offsets, true);
      motions += static_cast<long>(general.motions.size());
      plain += general.plain_candidates;
      alarms += general.ok ? 0 : 1;
      const std::string where = std::string(machine) + ", program " + std::to_string(k) + ":\n" + program;
      ASSERT_EQ(general.ok, fast.ok) << where;
      ASSERT_EQ(general.diags, fast.diags) << where;
      ASSERT_EQ(general.motions.size(), fast.motions.size()) << where;
      for (size_t j = 0; j < general.motions.size(); ++j)
        ASSERT_EQ(general.motions[j], fast.motions[j]) << "motion " << j << ", " << where;
      ASSERT_EQ(general.end, fast.end) << where;
    }
  }
  EXPECT_GT(plain, 20000);
  EXPECT_LT(alarms, 200);  // most programs run long enough to mix the paths
  std::printf("%ld motions (%ld G00 / G01 in DPP), %ld of 300 programs ended by an alarm\n", motions, plain, alarms);
}

// The short path is taken for what CAM systems write, and declines what it must.
TEST(PlainFastPath, DeclinesEveryBlockThatNeedsTheGeneralSteps) {
  // Each of these programs ends in an alarm or a mode that only the general
  // steps know; with the short path on, the result must still be theirs.
  const char* programs[] = {
      "G90 G54 G1 X10 F100\nX20 X30\n",       // a repeated axis word: PS alarm
      "G1 X10 F-5\n",                         // negative F
      "G1 X10 F100\nG2 X20 Y0\n",             // an arc without I J K R
      "G1 X10 F100\nG91 X5\nX5\n",            // incremental
      "G1 X1. F100\nG93 X2. F2.\nX3.\n",      // inverse time: F in every block
      "G1 X1. F100\nG51 X0 Y0 P2000\nX2.\n",  // scaling
      "G1 X1. F100\nG16\nX10. Y45.\n",        // polar
      "G1 X1. F100\nG0 G1 X2.\n",             // two group-01 codes (the last is valid)
      "G1 X900. F100\n",                      // overtravel, raised by plan_motion either way
      "G0 X1.\nG1 X2.\n",                     // no feed
      "G1 X1. F100 E2\n",                     // address E
      "G1 X1. F100\nG09 G1 X2.\nX3.\n",       // G09 one shot, then a plain block ends the program
      "G1 X10 F100\nG1 X900.\n",              // a length without '.' (0.001 mm): the overtravel alarm's hint says so
      "G1 X#1 F100\n",                        // an expression word: resolve_words() evaluates it
  };
  for (const char* p : programs) {
    const fs::path file = test::write_program(p);
    const Outcome general = run(file, test::machine("mill-3axis"), Store::Empty, false);
    const Outcome fast = run(file, test::machine("mill-3axis"), Store::Empty, true);
    EXPECT_EQ(general.ok, fast.ok) << p;
    EXPECT_EQ(general.diags, fast.diags) << p;
    EXPECT_EQ(general.motions, fast.motions) << p;
    EXPECT_EQ(general.end, fast.end) << p;
  }
}

}  // namespace

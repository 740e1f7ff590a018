// `pivot run` on the hybrid machine (issue 12 §1) and `calibrate --aacmm
// --apply` through the parameter lock (issue 12 §3): the programmed X Y Z A C
// go through the controller's transformation (kin::hybrid::inverse on its
// model) to the legs; the trace's commanded tip is FK of that model, the
// actual tip FK of the true geometry at the same legs.
// Oracles: the programmed point itself (cmd == program to 1e-6 mm), the
// machine file's true geometry evaluated here by FK at legs found here, the
// alarms' file:line:col, the parameter file's audit log.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <optional>
#include <sstream>

#include "pivot/app/run.hpp"
#include "pivot/calibration/distance.hpp"
#include "pivot/machines/hybrid.hpp"
#include "pivot/params/hybrid.hpp"
#include "../support/support.hpp"
#include "../support/trace_csv.hpp"

namespace {

namespace fs = std::filesystem;
namespace hyb = pivot::kin::hybrid;
using pivot::test::contains;
using pivot::test::TempDir;

const fs::path kSource = PIVOT_SOURCE_DIR;
const fs::path kProgram = kSource / "programs/hybrid/exechon_pocket.nc";
const Eigen::Vector3d kG54(0.0, 45.0, -1000.0);  // the program's G10 L2 P1

pivot::machines::HybridConfig exechon() {
  auto r = pivot::machines::load_hybrid(kSource / "machines/exechon.yaml");
  EXPECT_TRUE(r.config.has_value());
  return *r.config;
}

int run(const fs::path& program, const fs::path& trace, std::string& out, std::string& err,
        const std::optional<fs::path>& params = std::nullopt) {
  pivot::app::RunRequest rq;
  rq.program = program;
  rq.trace = trace;
  rq.params = params;
  rq.trace_options.decimals = 9;
  rq.trace_options.step_mm = 2.0;
  rq.trace_options.step_deg = 2.0;
  std::ostringstream o, e;
  const int rc = pivot::app::run_program(rq, o, e);
  out = o.str();
  err = e.str();
  return rc;
}

TEST(HybridRun, CommandedTipIsTheProgrammedPointAndActualIsTheTrueMachineAtTheSameLegs) {
  TempDir tmp("pivot-hybrid-run");
  std::string out, err;
  ASSERT_EQ(run(kProgram, tmp / "t.csv", out, err), 0) << err;
  const auto rows = pivot::test::read_trace(tmp / "t.csv");
  ASSERT_GT(rows.size(), 200u);
  const pivot::machines::HybridConfig cfg = exechon();
  double max_dev = 0.0, max_cmd_err = 0.0, max_act_err = 0.0;
  hyb::HybridJoints seed = cfg.nominal.home;
  for (const auto& r : rows) {
    // The axis columns are the programmed Cartesian X Y Z (base frame) and A C.
    const Eigen::Vector3d X(r.v.at("X"), r.v.at("Y"), r.v.at("Z"));
    const double A = r.v.at("A") * M_PI / 180.0, C = r.v.at("C") * M_PI / 180.0;
    const Eigen::Vector3d cmd(r.v.at("cmd_x"), r.v.at("cmd_y"), r.v.at("cmd_z"));
    const Eigen::Vector3d act(r.v.at("act_x"), r.v.at("act_y"), r.v.at("act_z"));
    max_cmd_err = std::max(max_cmd_err, (cmd - (X - kG54)).norm());
    // Legs for the point on the nominal model, then the true machine there.
    const hyb::HybridIk ik = hyb::inverse(cfg.nominal, X, A, C, seed);
    ASSERT_EQ(ik.status, hyb::HybridStatus::Ok) << r.source;
    seed = ik.q;
    const hyb::HybridFk back = hyb::forward(cfg.nominal, ik.q, ik.passive);
    ASSERT_EQ(back.status, hyb::HybridStatus::Ok);
    EXPECT_LT((back.tip - X).norm(), 1e-8);  // FK(IK) round trip on the controller's model
    const hyb::HybridFk truth = hyb::forward_unchecked(cfg.actual, ik.q, ik.passive);
    ASSERT_EQ(truth.status, hyb::HybridStatus::Ok);
    max_act_err = std::max(max_act_err, (act - (truth.tip - kG54)).norm());
    max_dev = std::max(max_dev, (act - cmd).norm());
  }
  EXPECT_LT(max_cmd_err, 1e-6);
  EXPECT_LT(max_act_err, 1e-6);
  // Table 3's deviations move the tool by tenths of a millimetre, not by nothing
  // and not by centimetres.
  EXPECT_GT(max_dev, 0.05);
  EXPECT_LT(max_dev, 5.0);
  // The first feed move ends at the programmed corner X-40 Y-30 Z0 (N20).
  bool saw_corner = false;
  for (const auto& r : rows)
    if (contains(r.source, ":10") && std::abs(r.v.at("cmd_x") + 40) < 1e-6 && std::abs(r.v.at("cmd_y") + 30) < 1e-6 &&
        std::abs(r.v.at("cmd_z")) < 1e-6)
      saw_corner = true;
  EXPECT_TRUE(saw_corner);
}

TEST(HybridRun, APoseOutsideTheWorkspaceIsAnAlarmAtItsBlock) {
  TempDir tmp("pivot-hybrid-run");
  pivot::test::write_file(tmp / "far.nc", "(MACHINE " + (kSource / "machines/exechon.yaml").string() +
                                              ")\nG90 G54 G0 X0 Y45. Z-1000.\nG1 Z-1400. F500.\nM30\n");
  std::string out, err;
  EXPECT_EQ(run(tmp / "far.nc", tmp / "t.csv", out, err), 1);
  EXPECT_TRUE(contains(err, "far.nc:3:1: error: PV0006")) << err;
  EXPECT_TRUE(contains(err, "joint outside its stroke")) << err;
  EXPECT_FALSE(fs::exists(tmp / "t.csv"));  // an alarmed run leaves no trace file
}

TEST(HybridRun, G54_2IsRefusedAtItsBlockAndG43_4RunsThroughTheTransformation) {
  TempDir tmp("pivot-hybrid-run");
  // G54.2 needs a rotary table: refused by the controller at its code, no
  // trace. G43.4 runs through the controller's transformation
  // (tests/hybrid/hybrid_tcp_test.cpp checks its tips).
  fs::remove(tmp / "t.csv");
  pivot::test::write_file(tmp / "m.nc", "(MACHINE " + (kSource / "machines/exechon.yaml").string() +
                                            ")\nG90 G0 X0 Y45. Z-1000.\nG54.2 P1\nG1 X1. F100.\nM30\n");
  std::string out, err;
  EXPECT_EQ(run(tmp / "m.nc", tmp / "t.csv", out, err), 1);
  EXPECT_TRUE(contains(err, "m.nc:3:1: error: PS5421")) << err;
  EXPECT_FALSE(fs::exists(tmp / "t.csv"));
  pivot::test::write_file(tmp / "m.nc", "(MACHINE " + (kSource / "machines/exechon.yaml").string() +
                                            ")\nG90 G0 X0 Y45. Z-1000.\nG43.4 H1\nG1 X1. A10. F100.\nG49\nM30\n");
  EXPECT_EQ(run(tmp / "m.nc", tmp / "t.csv", out, err), 0) << err;
  EXPECT_TRUE(fs::exists(tmp / "t.csv"));
}

// synth -> calibrate --apply (refused while locked, then through the lock)
// -> run with the parameter file: the commanded-vs-actual error shrinks.
TEST(HybridApply, CalibrateApplyWritesTheHybridBlockThroughTheLockAndRunUsesIt) {
  TempDir tmp("pivot-hybrid-apply");
  const fs::path points = tmp / "p.csv", params = tmp / "machine.params";
  const std::string machine = pivot::test::quote((kSource / "machines/exechon.yaml").string());
  auto synth =
      pivot::test::run_pivot("aacmm-synth --machine " + machine + " -o " + pivot::test::quote(points.string()));
  ASSERT_EQ(synth.code, 0) << synth;
  auto show =
      pivot::test::run_pivot("params show --params " + pivot::test::quote(params.string()) + " --machine " + machine);
  ASSERT_EQ(show.code, 0) << show;
  const std::string apply = "calibrate --aacmm " + pivot::test::quote(points.string()) + " --machine " + machine +
                            " --no-effects --apply --params " + pivot::test::quote(params.string()) +
                            " --time 2026-12-16T20:00:00Z";
  auto locked = pivot::test::run_pivot(apply);
  EXPECT_EQ(locked.code, 1) << locked;
  EXPECT_TRUE(contains(locked.err, "pivot params unlock --params")) << locked;
  const std::string log1 = pivot::test::read_file(params.string() + ".log");
  EXPECT_TRUE(contains(log1, "pivot calibrate --apply")) << log1;
  EXPECT_TRUE(contains(log1, "No.97000")) << log1;
  EXPECT_TRUE(contains(log1, "refused")) << log1;

  ASSERT_EQ(pivot::test::run_pivot("params unlock --params " + pivot::test::quote(params.string())).code, 0);
  auto ok = pivot::test::run_pivot(apply);
  ASSERT_EQ(ok.code, 0) << ok;
  ASSERT_EQ(pivot::test::run_pivot("params lock --params " + pivot::test::quote(params.string())).code, 0);
  pivot::params::Store store;
  std::vector<pivot::Diagnostic> diags;
  ASSERT_TRUE(store.load(params, diags));
  // The stored deviation of a strong parameter is the planted one (Table 3:
  // Za -1.533 mm, lam1 0.500 mm) within a few of its sigmas (0.003, 0.012).
  EXPECT_NEAR(store.value(pivot::params::hybrid_number(hyb::kZa)), -1.533, 0.015);
  EXPECT_NEAR(store.value(pivot::params::hybrid_number(hyb::kLam1)), 0.500, 0.06);

  std::string out0, err0, out1, err1;
  ASSERT_EQ(run(kProgram, tmp / "before.csv", out0, err0), 0) << err0;
  ASSERT_EQ(run(kProgram, tmp / "after.csv", out1, err1, params), 0) << err1;
  // max |act - cmd| and the spread about its mean: distances cannot see the
  // machine's rigid placement (lam4, B3Y, Ry are tied), so what the
  // calibration leaves is a constant offset; the part that varies over the
  // path (what a part shows) must go.
  struct Dev {
    double max = 0.0, spread = 0.0;
  };
  auto dev = [](const fs::path& trace) {
    const auto rows = pivot::test::read_trace(trace);
    std::vector<Eigen::Vector3d> d;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& r : rows) {
      d.emplace_back(r.v.at("act_x") - r.v.at("cmd_x"), r.v.at("act_y") - r.v.at("cmd_y"),
                     r.v.at("act_z") - r.v.at("cmd_z"));
      mean += d.back();
    }
    mean /= static_cast<double>(std::max<std::size_t>(d.size(), 1));
    Dev out;
    for (const Eigen::Vector3d& x : d) {
      out.max = std::max(out.max, x.norm());
      out.spread = std::max(out.spread, (x - mean).norm());
    }
    return out;
  };
  const Dev before = dev(tmp / "before.csv"), after = dev(tmp / "after.csv");
  std::cout << "[ hybrid ] |act - cmd| on " << kProgram.filename().string() << ": nominal model max " << before.max
            << " mm (spread " << before.spread << "), calibrated (--apply) max " << after.max << " mm (spread "
            << after.spread << ")\n";
  EXPECT_GT(before.max, 0.5);
  EXPECT_LT(after.max, before.max / 10.0);
  EXPECT_GT(before.spread, 0.1);
  EXPECT_LT(after.spread, 0.01);
}

}  // namespace

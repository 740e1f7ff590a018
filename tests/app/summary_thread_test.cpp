// The summary evaluated on a second thread (sim::SummaryThread, pivot run
// without a trace) gives the figures of the SummarySink alone, bit for bit:
// across batches, with a context change at every motion, and when the
// program changes a belief model in place (a new G54 pivot in DPP, a G10 L52
// write to the P1970x page under RTCP). The oracle for the in-place changes
// is independent of the thread: a sink that evaluates the motions it holds
// only when the controller calls sync() gets the same tips as one that
// evaluates every motion at once, and a sink that ignores sync() does not.

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "pivot/app/parameters.hpp"
#include "pivot/app/run.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/params/store.hpp"
#include "pivot/sim/summary_thread.hpp"
#include "pivot/sim/trace.hpp"
#include "../support/controller_harness.hpp"
#include "../support/support.hpp"

namespace {

using namespace pivot;

const char* kHead = "G21 G90 G17 G40 G49 G80\nG10 L2 P1 X-300. Y-200. Z-450.\nG10 L10 P1 R100.\nG10 L10 P2 R80.\nG54\n";

// `n` five-axis moves (B and C turning, the tip moving) from block `first` on.
std::string moves(int first, int n) {
  std::string s;
  for (int i = first; i < first + n; ++i)
    s += "G1 X" + std::to_string(10.0 + 0.01 * (i % 997)) + " Y" + std::to_string(-5.0 + 0.013 * (i % 613)) + " Z" +
         std::to_string(100.0 + 0.007 * (i % 331)) + " B" + std::to_string(-30.0 + 0.05 * (i % 1201)) + " C" +
         std::to_string(0.37 * (i % 971)) + " F2000.\n";
  return s;
}

// A program on bc-trunnion and the parameter page it runs with: a fresh
// controller, offsets and page per run.
struct Setup {
  std::string program;
  bool unlocked = false;  // PWE on, so that G10 L52 may write the P1970x page
};

struct ProgramRun {
  explicit ProgramRun(const Setup& s)
      : cfg(test::machine("bc-trunnion")),
        store(interp::make_store(cfg.nominal)),
        page(params::Store::from_machine(cfg.nominal)),
        access(page, cfg.nominal, ""),
        ctl(cfg.nominal, store, {}, &access),
        path(test::write_program(s.program)) {
    if (s.unlocked) {
      EXPECT_EQ(page.set_pwe(true, params::Source{"test", "", params::Origin::Operator}), params::WriteStatus::Ok);
    }
  }
  bool go(interp::MotionSink& sink) {
    const bool ok = ctl.run_file(path.string(), sink, diags);
    for (const Diagnostic& d : diags)
      if (d.severity == Severity::Error) ADD_FAILURE() << d.code << " " << d.where.line << " " << d.message;
    return ok;
  }
  const machines::MachineConfig& cfg;
  offsets::Store store;
  params::Store page;
  app::StoreParameters access;
  interp::Controller ctl;
  std::filesystem::path path;
  std::vector<Diagnostic> diags;
};

void expect_same(const sim::SummarySink& a, const sim::SummarySink& b) {
  EXPECT_EQ(a.motions, b.motions);
  EXPECT_EQ(a.max_tip_dev_mm, b.max_tip_dev_mm);
  EXPECT_EQ(a.max_axis_dev_rad, b.max_axis_dev_rad);
  EXPECT_EQ(a.sum_tip_dev2, b.sum_tip_dev2);
  EXPECT_EQ(a.min_tip, b.min_tip);
  EXPECT_EQ(a.max_tip, b.max_tip);
  EXPECT_EQ(a.last.cmd_tip, b.last.cmd_tip);
  EXPECT_EQ(a.last.cmd_axis, b.last.cmd_axis);
  EXPECT_EQ(a.last.act_tip, b.last.act_tip);
  EXPECT_EQ(a.last.act_axis, b.last.act_axis);
  EXPECT_EQ(a.end_time_s, b.end_time_s);
}

// The summary of `s` on one thread and through a SummaryThread: the same.
void expect_thread_agrees(const Setup& s, long min_motions) {
  ProgramRun one(s);
  sim::SummarySink direct(one.cfg.nominal, one.cfg.actual);
  ASSERT_TRUE(one.go(direct));
  ProgramRun two(s);
  sim::SummarySink threaded(two.cfg.nominal, two.cfg.actual);
  {
    sim::SummaryThread worker(threaded);
    ASSERT_TRUE(two.go(worker));
    worker.finish();
  }
  EXPECT_GE(direct.motions, min_motions);
  expect_same(direct, threaded);
}

// Evaluates each motion's commanded end tip when it arrives (eager), or
// only at sync() and at the end (deferred, as a second thread would).
struct TipRecorder : interp::MotionSink {
  TipRecorder(const kin::MachineModel& nominal, const kin::MachineModel& actual, bool deferred, bool honour_sync)
      : nominal(nominal), actual(actual), deferred(deferred), honour_sync(honour_sync) {}
  void on_motion(const interp::Motion& m) override {
    held.push_back(m);
    if (!deferred) drain();
  }
  void sync() override {
    ++syncs;
    if (honour_sync) drain();
  }
  void drain() {
    for (const interp::Motion& m : held) tips.push_back(sim::evaluate_tip(nominal, actual, m, m.end).cmd_tip);
    held.clear();
  }
  const kin::MachineModel& nominal;
  const kin::MachineModel& actual;
  bool deferred, honour_sync;
  std::vector<interp::Motion> held;
  std::vector<Eigen::Vector3d> tips;
  int syncs = 0;
};

// The commanded tips of `s`: eager, deferred honouring sync(), deferred ignoring it.
struct SyncCheck {
  std::vector<Eigen::Vector3d> eager, deferred, ignoring;
  int syncs = 0;
};
SyncCheck sync_check(const Setup& s) {
  SyncCheck c;
  for (int k = 0; k < 3; ++k) {
    ProgramRun r(s);
    TipRecorder t(r.cfg.nominal, r.cfg.actual, k > 0, k == 1);
    EXPECT_TRUE(r.go(t));
    t.drain();
    (k == 0 ? c.eager : k == 1 ? c.deferred : c.ignoring) = t.tips;
    if (k == 1) c.syncs = t.syncs;
  }
  return c;
}

// The controller called sync() before each in-place change of `s` (two),
// so the deferred sink's tips are the eager sink's; the check can fail:
// evaluated after the change, the earlier motions' tips differ.
void expect_synced(const Setup& s) {
  const SyncCheck c = sync_check(s);
  EXPECT_GE(c.syncs, 2);
  ASSERT_EQ(c.eager.size(), c.deferred.size());
  EXPECT_EQ(c.eager, c.deferred);
  EXPECT_NE(c.eager, c.ignoring);
}

// A DPP program whose G54 moves twice mid-run with the table turned: the
// controller rewrites its G54-pivot model (the motions' belief) in place.
Setup g54_moves() {
  return {std::string(kHead) + "G43 H1\n" + moves(0, 300) + "G10 L2 P1 X-299.95 Y-200.02 Z-450.03\n" + moves(300, 300) +
              "G10 L2 P1 X-300.1 Y-199.9 Z-449.9\n" + moves(600, 300) + "G49\nM30\n",
          false};
}

// RTCP moves with a G10 L52 write to the P1970x page between them (G10
// needs TCP off): the controller's P1970x model, the belief of the RTCP
// motions before it, is rebuilt in place.
Setup p1970x_write() {
  std::string tcp;
  for (int i = 0; i < 200; ++i)
    tcp += "G1 X" + std::to_string(5.0 + 0.02 * i) + " Y" + std::to_string(-3.0 + 0.01 * i) + " Z" +
           std::to_string(100.0 + 0.01 * i) + " B" + std::to_string(-20.0 + 0.2 * i) + " C" + std::to_string(1.3 * i) +
           " F2000.\n";
  return {std::string(kHead) + "G0 B0 C0\nG43.4 H1\nG0 X0 Y0 Z250.\n" + tcp +
              "G49\nG10 L52\nN19702 R-450.2\nG11\nG43.4 H1\n" + tcp + "G49\nG10 L52\nN19700 R-299.7\nG11\nG43.4 H1\n" +
              tcp + "G49\nM30\n",
          true};
}

}  // namespace

TEST(SummaryThread, ManyBatchesGiveTheSameFigures) {
  // 10 000 points of six numbers: more than two batches of kBatchValues.
  static_assert(sim::SummaryThread::kBatchValues < 6 * 10000 / 2);
  expect_thread_agrees({std::string(kHead) + "G43 H1\n" + moves(0, 10000) + "G49\nM30\n", false}, 10000);
}

TEST(SummaryThread, AProducerFasterThanTheWorkerWaitsForIt) {
  // Motions made here, not by a controller: the calling thread only copies,
  // so it fills the ring many times over and must wait for the worker
  // (kBatches in flight at most) before it writes into a batch again.
  const machines::MachineConfig& cfg = test::machine("bc-trunnion");
  sim::SummarySink direct(cfg.nominal, cfg.actual), threaded(cfg.nominal, cfg.actual);
  constexpr int kMotions = 40000;  // 40 000 x 6 numbers: ten batches, the ring wraps twice
  static_assert(kMotions * 6 > 2 * sim::SummaryThread::kBatches * sim::SummaryThread::kBatchValues);
  std::vector<interp::Motion> motions;
  kin::Joints q = kin::Joints::Zero(cfg.nominal.axis_count());
  for (int i = 0; i < kMotions; ++i) {
    const kin::Joints from = q;
    q(0) = 50.0 * std::sin(0.001 * i);
    q(1) = 40.0 * std::cos(0.0013 * i);
    q(2) = -100.0 + 0.001 * (i % 977);
    q(3) = 0.4 * std::sin(0.0007 * i);
    q(4) = 0.0011 * i;
    interp::Motion m = interp::Motion::straight(interp::MotionKind::Linear, from, q);
    m.belief = &cfg.nominal;
    m.tool_length_mm = m.physical_tool_length_mm = 100.0 + (i / 5000);  // a new context now and then
    m.work_origin_mm = Eigen::Vector3d(-300.0, -200.0, -450.0);
    m.start_time_s = 0.01 * i;
    m.duration_s = 0.01;
    motions.push_back(m);
  }
  for (const interp::Motion& m : motions) direct.on_motion(m);
  {
    sim::SummaryThread worker(threaded);
    for (const interp::Motion& m : motions) worker.on_motion(m);
    worker.finish();
  }
  EXPECT_EQ(direct.motions, kMotions);
  expect_same(direct, threaded);
}

TEST(SummaryThread, AContextAtEveryMotionGivesTheSameFigures) {
  // The tool length changes at every block: every point opens a context, so
  // batches close on kBatchContexts long before they are full of values.
  std::string s = kHead;
  for (int i = 0; i < 3 * sim::SummaryThread::kBatchContexts + 5; ++i)
    s += std::string(i % 2 ? "G43 H1 " : "G43 H2 ") + moves(i, 1);
  expect_thread_agrees({s + "G49\nM30\n", false}, 3 * sim::SummaryThread::kBatchContexts);
}

TEST(SummaryThread, AMovedG54PivotGivesTheSameFigures) { expect_thread_agrees(g54_moves(), 900); }

TEST(SummaryThread, AP1970xWriteGivesTheSameFigures) { expect_thread_agrees(p1970x_write(), 600); }

TEST(SummaryThread, MotionsAfterFinishAreStillCounted) {
  ProgramRun r({std::string(kHead) + "G43 H1\n" + moves(0, 50) + "G49\nM30\n", false});
  sim::SummarySink direct(r.cfg.nominal, r.cfg.actual), threaded(r.cfg.nominal, r.cfg.actual);
  ProgramRun r2({std::string(kHead) + "G43 H1\n" + moves(0, 50) + "G49\nM30\n", false});
  ASSERT_TRUE(r.go(direct));
  sim::SummaryThread worker(threaded);
  worker.finish();  // from here on the calling thread evaluates
  ASSERT_TRUE(r2.go(worker));
  expect_same(direct, threaded);
}

TEST(MotionSinkSync, TheControllerSyncsBeforeItMovesTheG54Pivot) { expect_synced(g54_moves()); }

TEST(MotionSinkSync, TheControllerSyncsBeforeAP1970xWrite) { expect_synced(p1970x_write()); }

TEST(SummaryThread, PivotRunPrintsTheSameSummaryOnOneThreadOrTwo) {
  // What the CLI does: --one-thread against the default.
  const std::filesystem::path prog = test::write_program(g54_moves().program);
  std::string printed[2];
  for (int k = 0; k < 2; ++k) {
    app::RunRequest rq;
    rq.program = prog;
    rq.machine = std::string(PIVOT_SOURCE_DIR) + "/machines/bc-trunnion.yaml";
    rq.summary_thread = k == 1;
    std::ostringstream out, err;
    ASSERT_EQ(app::run_program(rq, out, err), 0) << err.str();
    printed[k] = out.str();
  }
  EXPECT_NE(printed[0].find("actual - commanded at block ends: max"), std::string::npos) << printed[0];
  EXPECT_EQ(printed[0], printed[1]);
}

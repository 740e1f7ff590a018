#pragma once
// The virtual machine's motion sinks: the CSV trace writer and the summary
// collector. Both evaluate the controller's belief model and the true
// machine's forward kinematics for every sample, so "commanded" and "actual"
// tool tips come from the same joint values.
//
// Trace format (v1, columns found by name; docs/tools.md): one header line
// `sample,source,n,kind,time_s,<axes...>,cmd_x..cmd_k,act_x..act_k,motion`
// after optional `#` comment lines. Tips are in the workpiece frame (the
// table frame shifted by the active work offset), axes unit vectors in the
// same frame, rotary joints in degrees. `motion` numbers the controller's
// motions from 0; the last row of a motion is that motion's end point.
// A program with "(TAG name)" comments gets a comment row
// `# tag <line> <name>` before the first row of the motions each one labels
// (docs/trace.md; a program without tags gets none, so its trace is as
// before). TraceFormat::Binary writes the same header text and rows as the
// records of binary_trace.hpp (docs/trace.md "Binary trace").

#include <fmt/format.h>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>

#include "pivot/interp/motion.hpp"
#include "pivot/kinematics/kinematics.hpp"

namespace pivot::sim {

/// Where the trace text goes (tools: an atomic output file).
class TextSink {
 public:
  virtual ~TextSink() = default;
  virtual void write(std::string_view text) = 0;
  /// True once a write failed (disk full): the trace writer reports it to
  /// the controller, which stops the run at that block (PV0017).
  virtual bool failed() const { return false; }
};

/// Tool tip (mm) and axis in the workpiece frame, commanded and actual.
struct TipSample {
  Eigen::Vector3d cmd_tip, cmd_axis, act_tip, act_axis;
};
/// A trace value as the trace prints it (docs/trace.md): `v` scaled by
/// 10^decimals (0-12), rounded half away from zero, with `decimals` digits
/// after the point; never "-0.000". What TraceWriter writes for each value.
std::string fixed_decimal(double v, int decimals);

/// The commanded tip is FK of the model the controller computes with for
/// `m` (m.belief, else `nominal`); the actual tip FK of the true machine.
TipSample evaluate_tip(const kin::MachineModel& nominal, const kin::MachineModel& actual, const interp::Motion& m,
                       const kin::Joints& q);
/// The actual half of evaluate_tip: where the true machine at joints `q`
/// puts the physical tool of `m` (tip and axis, workpiece frame).
void actual_tip(const kin::MachineModel& actual, const interp::Motion& m, const kin::Joints& q, TipSample& s);

/// What a trace row says about its motion (columns source, n, kind, motion).
struct RowSource {
  const std::string* file = nullptr;  // stable for the whole run (Motion::file)
  int line = 0;
  long n_number = -1;
  interp::MotionKind kind = interp::MotionKind::Rapid;
  long motion = 0;                // the motion's number from 0
  int path_mode = 640;            // Motion::path_mode (the kind's /G61 /G62 /G63)
  bool exact_stop_block = false;  // Motion::exact_stop_block (/G09)
};

/// What the summary reads of a motion (the fields of interp::Motion of the
/// same names): its end point, the lengths, frame and belief it is
/// evaluated with, and when it ends (start_time_s + duration_s).
/// sim::SummaryThread hands these to its worker.
struct SummaryPoint {
  kin::Joints end;
  const kin::MachineModel* belief = nullptr;
  const kin::PoseCache* belief_pose = nullptr;
  double tool_length_mm = 0.0, physical_tool_length_mm = 0.0;
  Eigen::Vector3d work_origin_mm = Eigen::Vector3d::Zero();
  double end_time_s = 0.0;
};

/// Collects what `pivot run` prints: counts, time, and the largest
/// deviation of the actual from the commanded tool tip, at block ends.
/// Cache-line aligned: sim::SummaryThread writes it from another thread at
/// every point, and a neighbour in the same line (another local of the
/// caller's frame) would then miss the cache at every access.
class alignas(64) SummarySink : public interp::MotionSink {
 public:
  /// The models must outlive the sink and not change while it runs (it
  /// keeps a kin::PoseCache of `actual`).
  SummarySink(const kin::MachineModel& nominal, const kin::MachineModel& actual)
      : nominal_(nominal), actual_(actual), actual_pose_(actual) {}
  void on_motion(const interp::Motion& m) override;
  /// Counts motion `m` whose end point evaluates to `end` (a sink with its
  /// own evaluation, e.g. sim::HybridOutput, adds through this).
  void add(const interp::Motion& m, const TipSample& end);
  /// on_motion() of the motion `p` was read from: the same evaluation, the
  /// same figures (sim::SummaryThread calls this on its own thread).
  void add(const SummaryPoint& p);
  /// True when this sink evaluates tips with these very models (a trace
  /// writer that already evaluated a motion's end point passes it to add()).
  bool evaluates_with(const kin::MachineModel& nominal, const kin::MachineModel& actual) const {
    return &nominal == &nominal_ && &actual == &actual_;
  }

  long motions = 0;
  double max_tip_dev_mm = 0.0, max_axis_dev_rad = 0.0;
  double sum_tip_dev2 = 0.0;
  Eigen::Vector3d min_tip = Eigen::Vector3d::Constant(1e300), max_tip = Eigen::Vector3d::Constant(-1e300);
  TipSample last{};
  double end_time_s = 0.0;

 private:
  const kin::MachineModel& nominal_;
  const kin::MachineModel& actual_;
  kin::PoseCache actual_pose_;
  kin::SinCosMemo memo_;  // shared by the belief's and the true machine's evaluation
  /// |act_axis - cmd_axis|^2 of the motion that set max_axis_dev_rad: the
  /// chord grows with the angle, so the angle's atan2 is taken only for a
  /// new largest chord.
  double max_axis_chord2_ = 0.0;
  double max_tip_dev2_ = 0.0;  // the square of max_tip_dev_mm, its root taken once per new maximum
  void count(double end_time_s, const TipSample& end);
};

namespace detail {
class BinaryRecords;  // trace_row.hpp
}

/// The trace's form: CSV text (docs/trace.md) or the binary records of
/// binary_trace.hpp (pivot run --trace-format binary: full doubles, no
/// decimals).
enum class TraceFormat { Csv, Binary };

struct TraceOptions {
  bool endpoints_only = false;  // one sample per motion (its end point)
  double step_mm = 1.0;         // largest linear step between samples
  double step_deg = 1.0;        // largest rotary step between samples
  int decimals = 4;             // fixed decimals for mm and deg values
  /// Largest trace in bytes, 0 = no limit: beyond it the writer fails (the
  /// run stops with PV0017) instead of filling the disk (pivot run
  /// --max-trace-mb).
  int64_t max_bytes = 0;
  /// One more column, servo_t_s, after `motion` (pivot run --servo: when
  /// the servo reference passes the row).
  bool servo_time = false;
  TraceFormat format = TraceFormat::Csv;
};

/// Streams the trace (CSV, or binary: TraceOptions::format) to `out`; also
/// forwards every motion to `next` (the summary). Buffers up to 1 MiB; call
/// flush() at the end. The models must outlive the writer and not change
/// while it runs.
class TraceWriter : public interp::MotionSink {
 public:
  TraceWriter(const kin::MachineModel& nominal, const kin::MachineModel& actual, const TraceOptions& options,
              TextSink& out, interp::MotionSink* next);
  ~TraceWriter() override;
  void write_header(const std::string& comment);
  void on_motion(const interp::Motion& m) override;
  void sync() override {
    if (next_) next_->sync();
  }
  /// One row from any source (sim::ServoTraceWriter writes its rows here):
  /// joints `q` at time `t` with the tips `s`.
  void write_row(const RowSource& src, const kin::Joints& q, double t, const TipSample& s, double servo_t = 0.0);
  /// The `# tag <line> <name>` row of motion `m` when its (TAG name) differs
  /// from the last one written (docs/trace.md); call before the motion's rows.
  void write_tag(const interp::Motion& m);
  void flush();
  long samples() const { return sample_; }
  const TraceOptions& options() const { return options_; }
  /// The text sink failed, or the trace reached TraceOptions::max_bytes.
  bool failed() const override { return too_large_ || out_.failed(); }

 private:
  TipSample row(const interp::Motion& m, const kin::Joints& q, double t);
  const kin::MachineModel& nominal_;
  const kin::MachineModel& actual_;
  kin::PoseCache actual_pose_;
  kin::SinCosMemo memo_;  // shared by the belief's and the true machine's evaluation
  TraceOptions options_;
  TextSink& out_;
  interp::MotionSink* next_;
  SummarySink* summary_ = nullptr;  // next_, when it evaluates like this writer: end points passed on
  fmt::memory_buffer buf_;
  std::unique_ptr<detail::BinaryRecords> binary_;  // TraceFormat::Binary: the records and their string table
  long sample_ = 0;
  long motion_ = 0;
  const std::string* last_tag_ = nullptr;  // the (TAG name) of the last tag row
  int last_tag_line_ = 0;
  int64_t written_ = 0;  // bytes handed to out_
  bool too_large_ = false;
  kin::Joints q_;
};

}  // namespace pivot::sim

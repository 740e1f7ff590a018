#pragma once
// `pivot run --servo`: the trace with the servo lag in act_* (docs/servo.md,
// "pivot run --servo"). The program's motions go through the servo
// library's trajectory generation and drive simulation (NcPathBuilder ->
// PolylineReference windows -> ServoStream, as `pivot servo --path`), and
// every trace row is the plain trace's row (same samples, joints = the
// reference, cmd_* = the controller's belief there, time_s at programmed
// feed) except act_*: the true machine's tool at the drives' actual joints
// at the instant the reference passes the row's point (exact ZOH motion
// inside the servo period), plus the column servo_t_s (that instant on the
// servo time line). So `pivot diff --align sample` against the plain trace
// gives the tracking error at each row and `--align path` the contour error.
//
// Memory: rows wait only until the reference reaches them; the reference is
// kept one planning window at a time (ServoStream), a window closes at the
// program's exact stops or at `max_window_knots` (then with an exact stop).

#include <deque>
#include <string>

#include "pivot/interp/controller.hpp"
#include "pivot/machines/drives.hpp"
#include "pivot/servo/stream.hpp"
#include "pivot/servo_nc/nc_path.hpp"
#include "pivot/sim/trace.hpp"

namespace pivot::sim {

struct ServoTraceOptions {
  servo::NcPathOptions path;    // knot steps (refined to a multiple of the rows), what G64 means
  servo::PlanOptions plan;      // look-ahead corner tolerance
  servo::StreamOptions stream;  // friction, feed-forward, ideal drives
  /// Look-ahead buffer: a window that reaches this many knots closes at the
  /// next block end with an exact stop (100000 knots = 10 m at 0.1 mm).
  int max_window_knots = 100000;
};

class ServoTraceWriter : public interp::MotionSink {
 public:
  /// Rows go to `rows` (its header and format); every motion is also
  /// forwarded to `next` (the summary). `drives` must have five axes and
  /// outlive the writer, as the models do. The path coordinate is the tool
  /// tip's arc length on `nominal` (any machine of machine_axes_problem's
  /// form: X Y Z and two rotaries in its own order, e.g. A C or B C).
  ServoTraceWriter(const kin::MachineModel& nominal, const kin::MachineModel& actual, const machines::Drives& drives,
                   const ServoTraceOptions& options, TraceWriter& rows, interp::MotionSink* next);
  /// The controller whose modal state gives the joins (G61, G05.1).
  void attach(const interp::Controller* c) { builder_.attach(c); }
  void on_motion(const interp::Motion& m) override;
  void sync() override {
    if (next_) next_->sync();
  }
  bool failed() const override { return rows_.failed() || !builder_.error().empty(); }
  /// The program ended: plan the last window, run the drives to its end and
  /// write every remaining row. Call once, before TraceWriter::flush().
  void finish();
  /// Why motions were refused (servo::machine_axes_problem), or empty.
  const std::string& error() const { return builder_.error(); }
  /// Servo periods simulated; the largest number of rows and windows held.
  long periods() const { return periods_; }
  std::size_t max_rows_held() const { return max_rows_; }
  std::size_t max_windows_held() const { return max_windows_; }

 private:
  struct Row {
    long motion = 0;  // index into motions_ (absolute)
    servo::Vec5 q;    // reference joints
    double t = 0;     // time at programmed feed (the plain trace's time_s)
    TipSample tips;   // cmd_* filled
    int piece = 0;    // the window and path coordinate where the reference passes it
    double s = 0;
  };
  void cut();
  void emit(const servo::StreamPeriod& p);
  void write(const Row& r, const servo::Vec5& q_actual, double t_servo);

  const kin::MachineModel& nominal_;
  const kin::MachineModel& actual_;
  const machines::Drives& drives_;
  ServoTraceOptions options_;
  TraceWriter& rows_;
  interp::MotionSink* next_;
  servo::JointPath path_;  // the open window
  servo::NcPathBuilder builder_;
  servo::ServoStream stream_;
  std::deque<interp::Motion> motions_;  // motions with rows still waiting
  long motions_base_ = 0;               // absolute index of motions_.front()
  std::deque<Row> pending_;
  std::vector<double> knot_s_;
  kin::Joints q_;
  long periods_ = 0;
  std::size_t max_rows_ = 0, max_windows_ = 0;
};

}  // namespace pivot::sim

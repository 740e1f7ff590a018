#pragma once
// Motion sinks of the CLI: the CSV trace writer and the summary collector.
// Both evaluate the controller's (nominal) and the true machine's forward
// kinematics for every sample, so "commanded" and "actual" tool tips come
// from the same joint values.

#include <fmt/format.h>

#include <Eigen/Core>
#include <string>

#include "pivot/app/output.hpp"
#include "pivot/interp/motion.hpp"
#include "pivot/kinematics/kinematics.hpp"

namespace pivot::app {

/// Tool tip (mm) and axis in the workpiece frame, commanded and actual.
struct TipSample {
  Eigen::Vector3d cmd_tip, cmd_axis, act_tip, act_axis;
};
TipSample evaluate_tip(const kin::MachineModel& nominal, const kin::MachineModel& actual,
                       const interp::Motion& m, const kin::Joints& q);

/// Collects what `pivot run` prints: counts, time, and the largest
/// deviation of the actual from the commanded tool tip, at block ends.
class SummarySink : public interp::MotionSink {
 public:
  SummarySink(const kin::MachineModel& nominal, const kin::MachineModel& actual)
      : nominal_(nominal), actual_(actual) {}
  void on_motion(const interp::Motion& m) override;

  long motions = 0;
  double max_tip_dev_mm = 0.0, max_axis_dev_rad = 0.0;
  double sum_tip_dev2 = 0.0;
  Eigen::Vector3d min_tip = Eigen::Vector3d::Constant(1e300), max_tip = Eigen::Vector3d::Constant(-1e300);
  TipSample last{};
  double end_time_s = 0.0;

 private:
  const kin::MachineModel& nominal_;
  const kin::MachineModel& actual_;
};

struct TraceOptions {
  bool endpoints_only = false;  // one sample per motion (its end point)
  double step_mm = 1.0;         // largest linear step between samples
  double step_deg = 1.0;        // largest rotary step between samples
  int decimals = 4;             // fixed decimals for mm and deg values
};

/// Streams the CSV trace (format in README "Trace format") to an
/// AtomicOutput; also forwards every motion to `next` (the summary).
class TraceWriter : public interp::MotionSink {
 public:
  TraceWriter(const kin::MachineModel& nominal, const kin::MachineModel& actual,
              const TraceOptions& options, AtomicOutput& out, interp::MotionSink* next);
  void write_header(const std::string& comment);
  void on_motion(const interp::Motion& m) override;
  void flush();
  long samples() const { return sample_; }

 private:
  void row(const interp::Motion& m, const kin::Joints& q, double t);
  const kin::MachineModel& nominal_;
  const kin::MachineModel& actual_;
  TraceOptions options_;
  AtomicOutput& out_;
  interp::MotionSink* next_;
  fmt::memory_buffer buf_;
  long sample_ = 0;
  kin::Joints q_;
};

}  // namespace pivot::app

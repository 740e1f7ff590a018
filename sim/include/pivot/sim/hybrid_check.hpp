#pragma once
// `pivot run` on a hybrid (parallel) machine (docs/hybrid.md "pivot run").
// The controller runs the machine as Cartesian X Y Z A C
// (kin::hybrid::cartesian_model); this sink takes its motions and
//  - checks every motion, sampled at 1 mm / 1 deg, through the controller's
//    kinematic transformation (kin::hybrid::inverse on its model): the first
//    pose the legs cannot reach is an alarm, and from then on nothing is
//    written;
//  - evaluates the tips through the transformations (commanded:
//    kin::hybrid::tool_pose of the controller's model, actual: of the true
//    geometry at the same legs) for the trace rows (trace v1, the columns
//    of sim::TraceWriter) and the run summary (sim::SummarySink's fields).

#include <fmt/format.h>

#include <optional>
#include <string>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/interp/motion.hpp"
#include "pivot/kinematics/hybrid.hpp"
#include "pivot/kinematics/hybrid_transform.hpp"
#include "pivot/sim/trace.hpp"

namespace pivot::sim {

class HybridOutput : public interp::MotionSink {
 public:
  /// `cartesian`: the controller's X Y Z A C model; `nominal` / `actual`:
  /// the transformations (machines::run_config); `out` the trace (none: no
  /// trace); `summary` receives the block-end statistics. All must outlive
  /// the sink.
  HybridOutput(const kin::MachineModel& cartesian, const kin::hybrid::Transform& nominal,
               const kin::hybrid::Transform& actual, const TraceOptions& options, TextSink* out, SummarySink& summary);
  void write_header(const std::string& comment);
  /// Checks `m` and writes it: PV0006 (a leg, A or C outside its stroke, a
  /// passive joint beyond its range, or no closure) at the motion's block,
  /// or PS5421 for a motion of a serial five-axis mode (G43.4/G43.5, G54.2,
  /// an arc under G68.2), whose tool-axis control this machine does not
  /// have. (G68.2 lines are plain coordinate rotations of the tool point.)
  void on_motion(const interp::Motion& m) override;
  void flush();
  long samples() const { return sample_; }
  const std::optional<Diagnostic>& alarm() const { return alarm_; }

  static constexpr double kCheckStepMm = 1.0;
  static constexpr double kCheckStepDeg = 1.0;

 private:
  void raise(const interp::Motion& m, const char* code, std::string message);
  TipSample tips(const interp::Motion& m, const kin::Joints& q) const;
  void row(const interp::Motion& m, const kin::Joints& q, double t);
  const kin::MachineModel& cartesian_;
  const kin::hybrid::Transform& nominal_;
  const kin::hybrid::Transform& actual_;
  TraceOptions options_;
  TextSink* out_;
  SummarySink& summary_;
  fmt::memory_buffer buf_;
  std::optional<Diagnostic> alarm_;
  kin::Joints q_;
  long sample_ = 0, motion_ = 0;
  const std::string* last_tag_ = nullptr;  // see TraceWriter
  int last_tag_line_ = 0;
};

}  // namespace pivot::sim

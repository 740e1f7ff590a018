#pragma once
// `pivot run` on a hybrid (parallel) machine (docs/hybrid.md "pivot run").
// The controller runs the machine as Cartesian X Y Z A C
// (kin::hybrid::cartesian_model) with its kinematic transformation
// (interp::Options::hybrid: the workspace check PV0006 and the tool-tip
// modes are the controller's, interpreter/src/modes/hybrid.cpp); this sink
// evaluates the tips of its motions through the transformations
// (commanded: kin::hybrid::tool_pose of the controller's model, actual: of
// the true geometry at the same legs) for the trace rows (trace v1, the
// columns of sim::TraceWriter) and the run summary (sim::SummarySink's
// fields).

#include <fmt/format.h>

#include <memory>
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
  ~HybridOutput() override;
  void write_header(const std::string& comment);
  /// Writes the rows of `m` (every path of the controller: its tool-tip
  /// paths are placed through Motion::hybrid) and adds it to the summary.
  void on_motion(const interp::Motion& m) override;
  void flush();
  long samples() const { return sample_; }
  /// The trace's sink failed, or the trace reached TraceOptions::max_bytes (PV0017, as TraceWriter).
  bool failed() const override { return too_large_ || (out_ && out_->failed()); }

 private:
  TipSample tips(const interp::Motion& m, const kin::Joints& q) const;
  void row(const interp::Motion& m, const kin::Joints& q, double t);
  const kin::MachineModel& cartesian_;
  const kin::hybrid::Transform& nominal_;
  const kin::hybrid::Transform& actual_;
  TraceOptions options_;
  TextSink* out_;
  SummarySink& summary_;
  fmt::memory_buffer buf_;
  std::unique_ptr<detail::BinaryRecords> binary_;  // TraceFormat::Binary (see TraceWriter)
  kin::Joints q_;
  long sample_ = 0, motion_ = 0;
  const std::string* last_tag_ = nullptr;  // see TraceWriter
  int last_tag_line_ = 0;
  int64_t written_ = 0;  // bytes handed to out_
  bool too_large_ = false;
};

}  // namespace pivot::sim

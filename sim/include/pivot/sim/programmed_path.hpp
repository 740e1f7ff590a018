#pragma once
// The programmed contour beside the compensated tool-centre path
// (`pivot run --programmed P.csv`, docs/cutter_comp.md): one row per motion
// end with the point the program wrote and the point the tool centre goes
// to, both as the commanded tip in the workpiece frame (mm). They differ
// only under cutter radius compensation (G41 / G42). An opt-in file of its
// own, so the trace's columns (and every golden) stay as they are.

#include <fmt/format.h>

#include "pivot/interp/motion.hpp"
#include "pivot/sim/trace.hpp"

namespace pivot::sim {

/// Writes `line,n,kind,comp,prog_x,prog_y,prog_z,tool_x,tool_y,tool_z` rows
/// to `out` and forwards every motion to `next`. Call flush() at the end.
class ProgrammedPathWriter : public interp::MotionSink {
 public:
  ProgrammedPathWriter(const kin::MachineModel& nominal, const kin::MachineModel& actual, int decimals, TextSink& out,
                       interp::MotionSink* next);
  void on_motion(const interp::Motion& m) override;
  void sync() override {
    if (next_) next_->sync();
  }
  /// Its own output failed, or the sink it passes motions to (the trace
  /// writer's --max-trace-mb): the controller stops the run (PV0017).
  bool failed() const override { return out_.failed() || (next_ && next_->failed()); }
  void flush();

 private:
  const kin::MachineModel& nominal_;
  const kin::MachineModel& actual_;
  int decimals_;
  TextSink& out_;
  interp::MotionSink* next_;
  fmt::memory_buffer buf_;
};

}  // namespace pivot::sim

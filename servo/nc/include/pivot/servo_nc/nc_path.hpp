#pragma once
// The Motion -> servo path adapter (library pivot_servo_nc: servo/ itself
// does not depend on the interpreter): a MotionSink that turns the motions
// of an NC program, run by interp::Controller in any programming mode, into
// a servo::JointPath (knots from interp::interpolate, the control's own
// interpolation, every step_mm / step_deg), one PathBlock per motion, with
// the join mode of the block read from the modal state by join_mode_of.

#include <string>
#include <vector>

#include "pivot/interp/controller.hpp"
#include "pivot/interp/motion.hpp"
#include "pivot/kinematics/model.hpp"
#include "pivot/servo/joint_path.hpp"

namespace pivot::servo {

struct NcPathOptions {
  double step_mm = 0.1;    // largest linear step between knots
  double step_deg = 0.05;  // largest rotary step between knots
  /// What the cutting mode G64 means: Continuous (corner speed from the
  /// axis velocity difference), LookAhead (also the corner tolerance;
  /// what G05.1 Q1 selects once the controller carries it) or ExactStop
  /// (every join stops, as if G61).
  JoinMode cutting = JoinMode::Continuous;
};

/// The one accessor of the controller state this adapter reads: how the
/// block of `m` joins the next one (docs/servo.md "Segment joins"):
/// rapids and dwells stop exactly (in-position check); G09 in the block
/// (Motion::exact_stop_block, ModalState::exact_stop_block) -> ExactStop;
/// G61 (exact-stop mode, group 15) -> ExactStop; else G05.1 Q1 (AI contour,
/// ModalState::ai_contour) -> LookAhead; else G64 -> `cutting`. An exact
/// stop that the program asks for is always honoured, also under G05.1.
JoinMode join_mode_of(const interp::ModalState& modal, const interp::Motion& m, JoinMode cutting);

class NcPathBuilder final : public interp::MotionSink {
 public:
  NcPathBuilder(const kin::MachineModel& model, JointPath& out, const NcPathOptions& o = {});
  /// The controller whose modal state gives the join modes (may be null:
  /// the modal state is then the power-on one, G64).
  void attach(const interp::Controller* c) { controller_ = c; }
  void on_motion(const interp::Motion& m) override { add_motion(m, knots_for(m)); }
  /// Knots of `m` at the options' steps (interp::subdivisions).
  int knots_for(const interp::Motion& m) const;
  /// Append `m` as one block of `n` knots at u = i / n, i = 1..n; with
  /// `knot_s`, the path coordinate after each knot is appended to it.
  void add_motion(const interp::Motion& m, int n, std::vector<double>* knot_s = nullptr);
  /// Continue in `out` (a new planning window; it starts at the next
  /// motion's start point).
  void retarget(JointPath& out) { out_ = &out; }
  /// Empty when every motion was taken; else why not (e.g. not five axes).
  const std::string& error() const { return error_; }

 private:
  const kin::MachineModel& model_;
  JointPath* out_;
  NcPathOptions options_;
  const interp::Controller* controller_ = nullptr;
  kin::Joints q_;
  std::string error_;
};

}  // namespace pivot::servo

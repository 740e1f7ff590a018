#pragma once
// The kinematic transformation of the Exechon-type hybrid machine for
// `pivot run` (docs/hybrid.md "pivot run"): the Cartesian X Y Z A C that a
// program commands -> leg lengths (IK on the controller's model) -> the tool
// where a (true or nominal) geometry puts it (FK).

#include <string>

#include "pivot/kinematics/hybrid.hpp"
#include "pivot/kinematics/kinematics.hpp"

namespace pivot::kin::hybrid {

// ------------------------------------------------- kinematic transformation
/// The controller's kinematic transformation of `pivot run` on a hybrid
/// machine (docs/hybrid.md "pivot run"). The program's Cartesian X Y Z are
/// the tool point in the base frame (mm), A and C the wrist (rad); the
/// transformation turns them into leg lengths with `control`'s IK, and the
/// tool sits where `geometry`'s FK of those legs puts it. The controller's
/// own model has control == geometry (so the commanded tip is the
/// programmed point); the virtual machine's has control = the controller's
/// model and geometry = the true machine.
struct Transform {
  HybridModel control;
  HybridModel geometry;
};
/// Axis order of the Cartesian model of a hybrid machine: X Y Z A C.
inline constexpr int kCartesianAxes = 5;

struct TransformResult {
  HybridStatus status = HybridStatus::NotConverged;  ///< of the IK on `control`
  HybridIk ik;                                       ///< the legs
  HybridFk fk;                                       ///< `geometry` at those legs
};
/// point (base, mm), A, C (rad) -> legs (IK on control, from `seed`, a
/// nearby joint vector; control.home when unsure) -> FK on geometry.
TransformResult transform(const Transform& t, const Eigen::Vector3d& point, double A, double C,
                          const HybridJoints& seed);
/// Same with the two models given apart (no copy of a Transform).
TransformResult transform(const HybridModel& control, const HybridModel& geometry, const Eigen::Vector3d& point,
                          double A, double C, const HybridJoints& seed);
/// The tool pose of the Cartesian joints q = (X, Y, Z, A, C) through `t`, in
/// kin::tool_pose's form: tip = geometry's tool point + L along the tool
/// (holder -> tip), axis = tip -> holder. NaN when the transformation
/// fails (`pivot run` alarms before such a pose is traced).
ToolPose tool_pose(const Transform& t, const Joints& q, double tool_length_mm);
/// The same on one model (control == geometry: the controller's own view).
ToolPose tool_pose(const HybridModel& m, const Joints& q, double tool_length_mm);

// ------------------------------------------- tool-tip placement (TCP, TW)
/// `m` with a tool of length `tool_length_mm` (holder -> tip along the tool
/// axis): its tool point is the tool tip (Za shifted by -L in the A frame,
/// where the tool axis is -z). The closure does not involve Xa Ya Za, so
/// home and the passive state are unchanged.
HybridModel with_tool_length(const HybridModel& m, double tool_length_mm);

/// Where the controller puts the machine for a tool tip: `ik` the legs (and
/// A, C) on the model with the tool length, `cartesian` the Cartesian joints
/// X Y Z (the tool point of those legs, base frame, mm) A C (rad) that the
/// controller's axes then hold. status != Ok: `cartesian` is unset.
struct TipPlacement {
  HybridStatus status = HybridStatus::NotConverged;
  HybridIk ik;
  Joints cartesian;
};
/// Tool tip `tip` (base, mm) of a tool of length L with the wrist at A, C (rad).
TipPlacement place_tip(const HybridModel& m, const Eigen::Vector3d& tip, double A, double C, double tool_length_mm,
                       const HybridJoints& seed);
/// Tool tip `tip` with the tool axis along `axis_to_holder` (tip -> holder,
/// Fanuc's I J K sense, any length): A and C by the wrist's inverse on the
/// A >= 0 branch (inverse_axis).
TipPlacement place_tip_axis(const HybridModel& m, const Eigen::Vector3d& tip, const Eigen::Vector3d& axis_to_holder,
                            double tool_length_mm, const HybridJoints& seed);
/// The legs (and A, C) of the Cartesian joints q = (X, Y, Z, A, C) on m (IK
/// of the tool point from `seed`).
HybridIk drives(const HybridModel& m, const Joints& q, const HybridJoints& seed);
/// The Cartesian X Y Z A C MachineModel that the controller runs a hybrid
/// machine as (axes X Y Z along the base frame, A about X, C about Z with
/// `control`'s strokes; home = the tool point at the home legs). Its serial
/// FK is not the machine's: tips come from tool_pose(Transform, ...).
MachineModel cartesian_model(const std::string& name, const HybridModel& control);

}  // namespace pivot::kin::hybrid

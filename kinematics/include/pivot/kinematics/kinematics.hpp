#pragma once
// Forward and inverse kinematics of a MachineModel. Pure functions, no I/O,
// no allocation on the forward path.

#include <array>
#include <limits>

#include "pivot/kinematics/model.hpp"

namespace pivot::kin {

/// Transform of one link for joint value q (mm or rad) as a 4x4 matrix in
/// scalar S (double, or an autodiff type later):
///   linear : Trans(R_err * direction * sense * q)
///   rotary : rotation by sense * q (+ zero-position error) about the true
///            axis line (nominal line moved by the location errors, model.hpp)
template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> link_transform(const Axis& a, const S& q);

/// T_machine_spindle: machine base -> spindle frame for joints q.
template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> machine_spindle(const MachineModel& m,
                                                        const Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxAxes, 1>& q);

/// T_machine_table: machine base -> table frame for joints q.
template <typename S>
Eigen::Transform<S, 3, Eigen::Isometry> machine_table(const MachineModel& m,
                                                      const Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxAxes, 1>& q);

/// T_table_tool: tool-tip frame (origin at the tip, z = tool axis from tip
/// towards spindle) in the table frame, for joints q and tool length
/// `tool_length_mm` (gauge point to tip along the tool axis).
Eigen::Isometry3d forward(const MachineModel& m, const Joints& q, double tool_length_mm);

/// Tool tip (mm) and tool axis (unit) in the table frame.
struct ToolPose {
  Eigen::Vector3d tip;
  Eigen::Vector3d axis;
};
ToolPose tool_pose(const MachineModel& m, const Joints& q, double tool_length_mm);

/// The last cos and sin a PoseCache computed for each rotary axis, keyed
/// by the angle itself (its bits): the same angle gives the stored values,
/// which are what a miss computes for it, so the pose is unchanged. Share
/// one between the caches of two models evaluated at the same joints (the
/// controller's belief and the true machine have the same angles when their
/// zero-position errors are equal) and across samples that keep a rotary
/// still. One per thread of evaluation.
struct SinCosMemo {
  std::array<double, kMaxAxes> angle, cos, sin;
  SinCosMemo() {  // a NaN angle has a NaN cos and sin, so a hit on the initial NaN is still right
    angle.fill(std::numeric_limits<double>::quiet_NaN());
    cos.fill(std::numeric_limits<double>::quiet_NaN());
    sin.fill(std::numeric_limits<double>::quiet_NaN());
  }
};

/// tool_pose of one model, for the sinks that evaluate two models at every
/// sample: the constant parts computed once (per link its unit or
/// error-tilted direction, the true line's point and zero-position error,
/// the unit tool direction), and the tip and the tool axis carried through
/// the links one by one (a rotary link turns them by Rodrigues' formula)
/// instead of multiplying the chains' transforms. The pose agrees with
/// tool_pose(model, q, L) to rounding (kinematics_test: within 1e-11 mm on
/// models with every kind of location error), not bit for bit: the sums run
/// in another order. The cache copies what it needs and does not follow
/// later changes of the model: build it again when the model changes. No
/// allocation.
class PoseCache {
 public:
  PoseCache() = default;
  explicit PoseCache(const MachineModel& m);
  ToolPose tool_pose(const Joints& q, double tool_length_mm, SinCosMemo* memo = nullptr) const;

 private:
  struct Link {
    int axis = 0;
    bool rotary = false;
    double sense = 1.0;
    Eigen::Vector3d dir = Eigen::Vector3d::UnitX();   // linear: direction of travel; rotary: true axis direction
    Eigen::Vector3d point = Eigen::Vector3d::Zero();  // rotary: a point of the true line
    double along = 0.0;                               // rotary: zero-position error (rad)
  };
  struct Chain {
    std::array<Link, kMaxAxes> links{};
    int count = 0;
  };
  static Chain compile(const MachineModel& m, const std::vector<int>& chain);
  Chain tool_, table_;
  Eigen::Vector3d tool_direction_ = Eigen::Vector3d::UnitZ(), tool_unit_ = Eigen::Vector3d::UnitZ();
};

enum class IkStatus { Ok, NearSingular, OutOfLimits, Unreachable };

struct IkResult {
  IkStatus status = IkStatus::Unreachable;
  Joints q;
};

/// Every closed-form solution (at most two) for a table-table machine (two
/// rotary axes on the table chain, only linear axes on the tool chain):
/// joints that put the tool tip at `tip_table` with the tool axis along
/// `axis_table` (both in the table frame). Rotary angles are reduced to the
/// equivalent nearest `seed` for continuous axes. When the tool axis lies on
/// the second rotary's line (e.g. B=0 on a BC table) the second angle is
/// free and is taken from `seed`; status is then NearSingular.
/// Returns the number of solutions written to `out`.
int inverse_table_table(const MachineModel& m, const Eigen::Vector3d& tip_table, const Eigen::Vector3d& axis_table,
                        double tool_length_mm, const Joints& seed, std::array<IkResult, 2>& out);

/// Inverse kinematics for any machine. Table-table machines use the closed
/// form and pick one solution by the selection rule of FANUC.md §3 (G53.1):
/// (1) smallest move of the first rotary from `seed`, (2) smallest move of
/// the second, (3) first rotary nearest 0, (4) second nearest 0; solutions
/// outside the soft limits are dropped first (OutOfLimits if none is left).
/// Other chains use a damped Gauss-Newton iteration from `seed`.
IkResult inverse(const MachineModel& m, const Eigen::Vector3d& tip_table, const Eigen::Vector3d& axis_table,
                 double tool_length_mm, const Joints& seed);

/// Numerical inverse for any chain (damped least squares on tip and axis),
/// exposed for testing the closed form against it.
IkResult inverse_numeric(const MachineModel& m, const Eigen::Vector3d& tip_table, const Eigen::Vector3d& axis_table,
                         double tool_length_mm, const Joints& seed);

/// With the rotary joints of `q` fixed, set its linear joints so that the
/// tool tip lands on `tip_table` (table frame, mm): what a tool-centre-point
/// control does between rotary positions. Least squares over all linear
/// axes. Returns the remaining distance (mm; ~0 when reachable).
double place_tip(const MachineModel& m, const Eigen::Vector3d& tip_table, double tool_length_mm, Joints& q);

/// A right-handed frame whose Z is `axis` (any non-zero vector, normalised):
/// X = the frame's own X projected normal to Z (its Y when Z is within 1e-6
/// of X), Y = Z x X. Columns X Y Z. pivot post's G68.2 feature frames.
Eigen::Matrix3d tool_axis_frame(const Eigen::Vector3d& axis);

/// Angle equivalent to `angle` (mod 2π) nearest to `reference` (rad).
double nearest_equivalent(double angle, double reference);

}  // namespace pivot::kin

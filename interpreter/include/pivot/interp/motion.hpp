#pragma once
// What the interpreter emits: one Motion per executed motion (a block may
// emit up to two, e.g. G28 via its intermediate point). Everything a trace,
// a summary or a probe needs is in the Motion; sinks do not see the state.

#include <Eigen/Core>
#include <string>
#include <utility>
#include <variant>

#include "pivot/kinematics/hybrid.hpp"
#include "pivot/kinematics/kinematics.hpp"
#include "pivot/kinematics/model.hpp"

namespace pivot::interp {

enum class MotionKind : uint8_t { Rapid, Linear, ArcCw, ArcCcw, Dwell };

/// How the control moves the axes between the end points: one of the path
/// types below, each with its own fields (Motion::path).
namespace path {

/// Every axis linear (G00 / G01, DPP, G43 / G49 positioning, G68.2 lines).
struct Joint {};

/// G02 / G03 in the machine linear axes: the plane axes `plane_a`,
/// `plane_b` (counter-clockwise from a to b about the normal) on a (spiral)
/// arc about (`center_a`, `center_b`) whose radius goes linearly from
/// `radius_start` to `radius_end`; `sweep` is the signed angle (rad,
/// + counter-clockwise) from `start_angle`; the other axes linear.
struct Arc {
  int plane_a = -1, plane_b = -1;
  double center_a = 0, center_b = 0;
  double radius_start = 0, radius_end = 0;
  double start_angle = 0, sweep = 0;
};

/// The tool tip on a straight line in the table frame (mm), rotaries
/// linear, linear axes solved per sample (G43.4 / G43.5, G53.6).
struct TipLinear {
  Eigen::Vector3d tip_start = Eigen::Vector3d::Zero(), tip_end = Eigen::Vector3d::Zero();
};

/// The tool tip on an arc in the table frame, rotaries fixed (G02 / G03
/// under G68.2): centre + r (cos a e1 + sin a e2) + h e3 with a from
/// `start_angle` over `sweep`, r from `radius_start` to `radius_end`, h from
/// 0 to `rise`.
struct TipArc {
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), e1 = Eigen::Vector3d::UnitX(), e2 = Eigen::Vector3d::UnitY(),
                  e3 = Eigen::Vector3d::UnitZ();
  double radius_start = 0, radius_end = 0;
  double start_angle = 0, sweep = 0, rise = 0;
};

/// G54.2: the program point is linear in a machine-parallel frame whose
/// origin rides with the table: `fixture_point` (machine frame) at the
/// rotary angles `fixture_ref` (fixture_origin()).
struct FixtureOffset {
  Eigen::Vector3d prog_start = Eigen::Vector3d::Zero(), prog_end = Eigen::Vector3d::Zero();
  Eigen::Vector3d fixture_point = Eigen::Vector3d::Zero();
  kin::Joints fixture_ref;
};

/// G43.4 with No. 19696#5 WKP = 1: the tip is linear in the non-rotating
/// work frame (machine-parallel, origin `origin`, machine frame).
struct MachineLinear {
  Eigen::Vector3d prog_start = Eigen::Vector3d::Zero(), prog_end = Eigen::Vector3d::Zero();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
};

}  // namespace path

using Path =
    std::variant<path::Joint, path::Arc, path::TipLinear, path::TipArc, path::FixtureOffset, path::MachineLinear>;

/// "G00", "G01", "G02", "G03", "G04".
const char* motion_kind_name(MotionKind k);

/// The trace's `kind` (docs/trace.md): the motion's G code, with the way
/// its block ends when that is not the cutting mode G64: "/G61" (exact
/// stop mode), "/G62" (automatic corner override), "/G63" (tapping mode:
/// override and feed hold ignored), or "/G09" (exact stop in this block
/// only; under G64). A dwell is always "G04". `path_mode` is the group-15
/// code x10 (610..640).
const char* motion_kind_label(MotionKind k, int path_mode, bool exact_stop_block);

struct Motion {
  MotionKind kind = MotionKind::Rapid;
  const std::string* file = nullptr;  // source file (stable for the whole run)
  int line = 0;                       // 1-based source line
  long n_number = -1;                 // N of the block, -1 if none
  /// NAME of the last "(TAG NAME)" comment executed before or in this block
  /// (stable for the whole run), null before the first; `tag_line` is the
  /// source line of that block.
  const std::string* tag = nullptr;
  int tag_line = 0;
  kin::Joints start, end;     // machine axis positions (mm, rad)
  double start_time_s = 0.0;  // time at programmed feed at the start
  double duration_s = 0.0;
  double feed_mm_per_min = 0.0;  // 0 for rapid / dwell
  /// Tool length the controller applies (gauge line to tip, mm): the signed
  /// H offset (+H under G43, -H under G44, less tool_reference_z_mm under
  /// the Table reference), the TCP length under G43.4 / G43.5, 0 under G49.
  /// The commanded tip is FK of `belief` at this length.
  double tool_length_mm = 0.0;
  /// Length of the physical tool in the spindle (gauge line to tip, mm):
  /// where the true tip is (the trace's act_*). Equal to tool_length_mm
  /// except under G44, where the controller subtracts an H that is the
  /// tool's length: the real tip then sits 2H below the commanded one.
  double physical_tool_length_mm = 0.0;
  /// Origin of the active workpiece frame in the table frame (mm): the sum
  /// of the active work offset, external offset, G52 and G92 shifts.
  Eigen::Vector3d work_origin_mm = Eigen::Vector3d::Zero();
  /// The model the controller computes with for this motion (its belief):
  /// the G54-pivot model for DPP / RTDFO, the P1970x model for RTCP / TW.
  /// The trace's commanded tip is FK of this model. Never null.
  const kin::MachineModel* belief = nullptr;
  /// The same model's kin::PoseCache when the controller keeps one (the
  /// G54-pivot model), else null: sinks evaluate the commanded tip with it
  /// (the same pose as kin::tool_pose(*belief, ...), fewer instructions).
  const kin::PoseCache* belief_pose = nullptr;
  /// How the axes move between start and end.
  Path path;
  /// A hybrid (parallel) machine (docs/hybrid.md): the controller's
  /// kinematic transformation, null on a serial machine. `start` / `end` are
  /// then its Cartesian X Y Z (the tool point, base frame) A C, and
  /// `drives_start` / `drives_end` the drive positions L1 L2 L3 (mm) A C
  /// (rad) the transformation gives there (checked over the whole motion by
  /// the controller: a motion that leaves the workspace is never emitted).
  /// The tool-tip paths (TipLinear, TipArc) are placed through it.
  /// Not owning (like belief and belief_pose): valid while the controller's
  /// Options::hybrid lives; a caller that keeps motions after the run keeps
  /// that model too (ASan found a test that did not).
  const kin::hybrid::HybridModel* hybrid = nullptr;
  kin::hybrid::HybridJoints drives_start = kin::hybrid::HybridJoints::Zero();
  kin::hybrid::HybridJoints drives_end = kin::hybrid::HybridJoints::Zero();

  /// A motion along `path` from `start` to `end` (the other fields are the
  /// block's context: source, lengths, frame, belief, feed and time).
  static Motion along(MotionKind kind, const kin::Joints& start, const kin::Joints& end, Path path = path::Joint{}) {
    Motion m;
    m.kind = kind;
    m.start = start;
    m.end = end;
    m.path = std::move(path);
    return m;
  }
  /// A straight move of every axis (G00 / G01).
  static Motion straight(MotionKind kind, const kin::Joints& start, const kin::Joints& end) {
    return along(kind, start, end, path::Joint{});
  }
  /// Cutter radius compensation (G41 / G42, docs/cutter_comp.md): true when
  /// `start` / `end` are the compensated tool-centre path; `programmed_end`
  /// is then the end point the program wrote (machine axes, mm / rad), so
  /// the programmed contour stays available (`pivot run --programmed`).
  bool compensated = false;
  kin::Joints programmed_end;
  /// G09 in the motion's block (ModalState::exact_stop_block): exact stop
  /// at its end. Carried by the motion because cutter compensation releases
  /// a block's motions with a later block.
  bool exact_stop_block = false;
  /// G61 / G62 / G63 / G64 (group 15, code x10) in force in the motion's
  /// block, carried for the same reason.
  int path_mode = 640;
};

/// G54.2 origin for rotary angles in q: the fixture point carried by the
/// table from its reference angles (machine frame, mm), on `belief`.
Eigen::Vector3d fixture_origin(const kin::MachineModel& belief, const path::FixtureOffset& f, const kin::Joints& q);

class MotionSink {
 public:
  virtual ~MotionSink() = default;
  virtual void on_motion(const Motion& m) = 0;
  /// True once the sink cannot take motions any more (its output failed:
  /// disk full, an I/O error, a size limit). The controller checks it after
  /// every block and stops with alarm PV0017 at that block.
  virtual bool failed() const { return false; }
  /// The controller is about to change a model that motions it has passed
  /// refer to (the contents of Motion::belief and Motion::belief_pose: a new
  /// G54 pivot, a G10 L52 write to the P1970x page). A sink that evaluates
  /// motions later (sim::SummaryThread, on another thread) finishes every
  /// motion passed so far before it returns; a sink that passes motions on
  /// passes this on. Called before the change, never during on_motion().
  virtual void sync() {}
};

/// Machine axes at fraction `u` (0..1) of the motion, following the
/// control's interpolation: linear in every axis for G00/G01, along the
/// (spiral) arc in the plane axes for G02/G03 with the other axes linear.
void interpolate(const Motion& m, double u, kin::Joints& q);

/// A hybrid machine's drive positions (L1 L2 L3 mm, A C rad) at fraction `u`
/// of the motion: the axes at u (interpolate), then the IK of the
/// controller's transformation from `seed` (a nearby drive vector:
/// the previous sample's, or drives_start). `m.hybrid` must be set.
kin::hybrid::HybridIk drives_at(const Motion& m, double u, const kin::hybrid::HybridJoints& seed);

/// Number of sub-steps so that no step exceeds `step_mm` of linear travel
/// (arc length for arcs) nor `step_rad` of any rotary axis; at least 1.
int subdivisions(const Motion& m, const kin::MachineModel& model, double step_mm, double step_rad);

}  // namespace pivot::interp

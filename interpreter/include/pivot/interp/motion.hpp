#pragma once
// What the interpreter emits: one Motion per executed motion (a block may
// emit up to two, e.g. G28 via its intermediate point). Everything a trace,
// a summary or a probe needs is in the Motion; sinks do not see the state.

#include <Eigen/Core>
#include <string>

#include "pivot/kinematics/model.hpp"

namespace pivot::interp {

enum class MotionKind : uint8_t { Rapid, Linear, ArcCw, ArcCcw, Dwell };

/// "G00", "G01", "G02", "G03", "G04".
const char* motion_kind_name(MotionKind k);

struct Motion {
  MotionKind kind = MotionKind::Rapid;
  const std::string* file = nullptr;  // source file (stable for the whole run)
  int line = 0;                       // 1-based source line
  long n_number = -1;                 // N of the block, -1 if none
  kin::Joints start, end;             // machine axis positions (mm, rad)
  double start_time_s = 0.0;          // time at programmed feed at the start
  double duration_s = 0.0;
  double feed_mm_per_min = 0.0;       // 0 for rapid / dwell
  /// Arc geometry in the machine linear axes (machine frame, mm): the plane
  /// axes are axis indices `plane_a`, `plane_b` (counter-clockwise from a to
  /// b about the normal); `center_a/b` the centre; the radius varies linearly
  /// from `radius_start` to `radius_end` (spiral when they differ); `sweep`
  /// is the signed angle (rad, + counter-clockwise).
  int plane_a = -1, plane_b = -1;
  double center_a = 0, center_b = 0;
  double radius_start = 0, radius_end = 0;
  double start_angle = 0, sweep = 0;
  /// Tool length the controller applies (H value, mm; 0 under G49). pivot
  /// takes the physical tool length to equal it (see README).
  double tool_length_mm = 0.0;
  /// Origin of the active workpiece frame in the table frame (mm): the sum
  /// of the active work offset, external offset, G52 and G92 shifts.
  Eigen::Vector3d work_origin_mm = Eigen::Vector3d::Zero();
};

class MotionSink {
 public:
  virtual ~MotionSink() = default;
  virtual void on_motion(const Motion& m) = 0;
};

/// Machine axes at fraction `u` (0..1) of the motion, following the
/// control's interpolation: linear in every axis for G00/G01, along the
/// (spiral) arc in the plane axes for G02/G03 with the other axes linear.
void interpolate(const Motion& m, double u, kin::Joints& q);

/// Number of sub-steps so that no step exceeds `step_mm` of linear travel
/// (arc length for arcs) nor `step_rad` of any rotary axis; at least 1.
int subdivisions(const Motion& m, const kin::MachineModel& model, double step_mm, double step_rad);

}  // namespace pivot::interp

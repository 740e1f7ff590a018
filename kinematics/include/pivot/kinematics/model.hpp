#pragma once
// Machine model: an immutable description of a machine's axes and its two
// kinematic chains (tool side and table side). Pure data on Eigen.
//
// Frames (see README "Frames and conventions"):
//   machine : fixed to the machine base; equal to the table frame when every
//             axis is at 0.
//   table   : fixed to the rotary table (the workpiece rides on it).
//   spindle : fixed to the spindle; its origin is the gauge point, where the
//             tool length is measured from.
//   tool    : origin at the tool tip, z along the tool axis pointing from
//             the tip towards the spindle (Fanuc's I J K sense).
// All lengths mm, angles rad, internally.

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace pivot::kin {

/// Joint positions in axis order of MachineModel::axes (mm, rad); up to 8
/// axes, stored inline (no heap).
using Joints = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 8, 1>;
inline constexpr int kMaxAxes = 8;

enum class AxisType { Linear, Rotary };

/// ISO 230-7 position-independent location errors of one axis: where its
/// axis average line really is, relative to the nominal line. For a rotary
/// axis the true line passes through point + delta with the direction
/// tilted by the part of epsilon normal to it (E = Trans(delta) Rot(eps),
/// first-order equal to ISO 230-7's [1 -ez ey dx; ez 1 -ex dy; -ey ex 1 dz]),
/// and the part of epsilon along the axis is the zero-position error (an
/// angle offset). At zero command a line error does not move the table.
/// For a rotary axis about y (B): delta.x = δx0b, delta.z = δz0b,
/// epsilon.x = εx0b, epsilon.z = εz0b, epsilon.y = εb0b (zero position).
/// For a linear axis only epsilon is used: it tilts the direction of travel
/// (squareness / parallelism); delta would be a constant shift and is
/// ignored.
struct LocationErrors {
  Eigen::Vector3d delta_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d epsilon_rad = Eigen::Vector3d::Zero();
  bool is_zero() const { return delta_mm.isZero(0.0) && epsilon_rad.isZero(0.0); }
};

struct Axis {
  std::string name;  // "X", "B", ...
  AxisType type = AxisType::Linear;
  /// Unit direction in the parent frame with all axes at 0 (= machine frame).
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
  /// Rotary: a point of the axis line, machine frame, all axes at 0 (mm).
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  /// +1: a positive command moves the link by the right-hand rule about
  /// (or along) `direction`; -1: the opposite.
  double sense = 1.0;
  double min = -1e9, max = 1e9;  // soft limits (mm or rad)
  bool continuous = false;       // rotary without limits (wraps)
  double home = 0.0;             // reference position (mm or rad), G28
  double rapid_per_s = 500.0;    // rapid rate (mm/s or rad/s)
  LocationErrors errors;         // used by the true-geometry model only
};

enum class MachineKind { ThreeAxis, TableTable, HeadHead, HeadTable, Other };

/// Immutable machine description. `tool_chain` lists axis indices from the
/// machine base to the spindle, `table_chain` from the machine base to the
/// table, each in the order the links are stacked (the later one rides on
/// the earlier one).
struct MachineModel {
  std::string name;
  MachineKind kind = MachineKind::ThreeAxis;
  std::vector<Axis> axes;
  std::vector<int> tool_chain;
  std::vector<int> table_chain;
  /// Tool axis in the spindle frame, from tip towards spindle (unit).
  Eigen::Vector3d tool_direction = Eigen::Vector3d::UnitZ();

  int axis_count() const { return static_cast<int>(axes.size()); }
  /// Index of the axis called `name`, or -1.
  int find_axis(std::string_view name) const {
    for (int i = 0; i < axis_count(); ++i)
      if (axes[static_cast<size_t>(i)].name == name) return i;
    return -1;
  }
  /// Copy of this model with every axis' location errors set to zero.
  MachineModel without_errors() const {
    MachineModel m = *this;
    for (Axis& a : m.axes) a.errors = LocationErrors{};
    return m;
  }
};

}  // namespace pivot::kin

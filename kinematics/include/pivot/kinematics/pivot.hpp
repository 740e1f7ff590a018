#pragma once
// The single pivot of the G54-based modes (SCIENCE.md eq. 10), defined once.
//
// A G54-pivot control (DPP, G54.2) believes both table rotary lines pass
// through one point. On a table-table machine whose lines need not meet,
// that point is the point of the 2nd table rotary's line (the one nearer the
// table, C on a BC table) nearest the 1st rotary's line (B): for a BC table
// eq. 10's (C-line x, C-line y, B-line z) = (Lx + δx0b + δx0c, Ly + δy0c,
// Lz + δz0b). With one table rotary it is that axis' point.

#include <optional>

#include <Eigen/Core>

#include "pivot/kinematics/model.hpp"

namespace pivot::kin {

/// Indices (chain order) of the two rotaries of a table-table machine:
/// exactly two rotary axes, both on the table chain, none on the tool chain.
/// False for any other layout.
bool table_table_rotaries(const MachineModel& m, int& first, int& second);

struct SinglePivot {
  Eigen::Vector3d point;  ///< eq. 10's pivot (machine frame, all axes at 0, mm)
  double gap_mm = 0.0;    ///< distance between the two table rotary lines (0: they meet)
};

/// eq. 10's pivot of `m`'s table rotary lines; nullopt when the table has no
/// rotary axis or its two rotary lines are parallel.
std::optional<SinglePivot> single_point_pivot(const MachineModel& m);

/// `m` without errors and with every table rotary line moved through
/// `pivot` (directions kept): the model a G54-pivot control computes with.
MachineModel pivot_model(const MachineModel& m, const Eigen::Vector3d& pivot);

}  // namespace pivot::kin

#pragma once
// Pose measurements of a serial robot by a laser tracker: the "robot-lt v1"
// CSV and the importer of the abb-irb120-lt folder layout.
//
// robot-lt v1 (one pose per line; '#' lines are a key: value header):
//   # format: robot-lt v1
//   # machine: abb-irb120          (optional: default machine for calibrate)
//   # source: <where it came from> (optional, free text)
//   seq,q1_cmd_deg,..,q6_cmd_deg,q1_deg,..,q6_deg,r1_x_mm,r1_y_mm,r1_z_mm,r2_..,r3_..,f1_x_mm,..,f3_z_mm
//   1,-10.04,...                    (31 fields)
// seq: 1-based sequence number of the pose in the whole run (time order; a
// model that uses time reads it). q*_cmd_deg: joints commanded; q*_deg:
// joints read back from the controller [deg]. r<k>_*: tool reflector k
// measured in the tracker frame [mm]; f<j>_*: fixed reference reflector j
// (on the base / table, measured at every pose: the instrument's drift
// record). A reflector not measured has its three fields empty; a reading
// of exactly (0, 0, 0) (the tracker's failed-measurement value) is read as
// missing and counted. Text that is not a finite number (nan, inf, 1.2.3)
// is an error at file:line:column. A pose with no tool reflector at all is
// skipped and counted.

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::calib {

inline constexpr int kRobotLtColumns = 31;

struct RobotPose {
  int seq = 0;                               ///< 1-based, run order
  int line = 0;                              ///< source line (0: made in memory)
  std::array<double, 6> q_cmd_deg{};         ///< commanded
  std::array<double, 6> q_deg{};             ///< read back
  std::array<Eigen::Vector3d, 3> tool_mm{};  ///< tool reflectors, tracker frame
  std::array<bool, 3> tool_ok{};
  std::array<Eigen::Vector3d, 3> fixed_mm{};  ///< fixed reference reflectors
  std::array<bool, 3> fixed_ok{};
};

struct RobotData {
  std::string file;     ///< where it was read from (diagnostics)
  std::string machine;  ///< "# machine:" header (may be empty)
  std::string source;   ///< "# source:" header (may be empty)
  std::vector<RobotPose> poses;
  int zero_readings = 0;  ///< readings (0,0,0) read as missing
  int skipped_poses = 0;  ///< poses without any tool reflector
};

/// Read robot-lt v1. Errors (file:line:col) for malformed lines; counts of
/// missing / skipped readings in `data` plus one warning each kind.
bool read_robot_csv(const std::filesystem::path& path, RobotData& data, std::vector<Diagnostic>& diagnostics);
bool read_robot_csv_text(const std::string& text, const std::string& file, RobotData& data,
                         std::vector<Diagnostic>& diagnostics);
/// robot-lt v1 text of `data` (%.6f mm, %.8f deg; missing -> empty fields).
std::string robot_csv_text(const RobotData& data);

/// Import a folder laid out like ../shared/data/abb-irb120-lt/full_run:
/// measured_joints.txt and measured_SMR_1..3.txt required (N x 6, N x 3,
/// whitespace separated), commanded_joints.txt and measured_base_1..3.txt
/// optional (a missing commanded file copies the read-back). Every file
/// must have the same row count (else an error naming both files); `first_row`
/// is the sequence number of the first row in the whole run (>= 1).
bool import_abb_lt(const std::filesystem::path& dir, int first_row, RobotData& data,
                   std::vector<Diagnostic>& diagnostics);

}  // namespace pivot::calib

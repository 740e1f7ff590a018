#pragma once
// Error-map reduction of probing cycles (SCIENCE.md §1): from the measured
// sphere centres of one map, in the program frame of the mode that measured
// them, to error vectors m_true - m_belief in the machine frame, distances
// from the map average, the LSE eccentric circle and the LSE location errors
// of a BC table, next to the closed form for given pivot mismatches.
// Pure math; the probe log text form is parsed here with diagnostics.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/kinematics/model.hpp"
#include "pivot/probing/fit.hpp"

namespace pivot::probe {

/// One probing cycle as logged: "b_deg,c_deg,x_mm,y_mm,z_mm,radius_mm[,t_s]".
struct ProbeCycle {
  double b_deg = 0, c_deg = 0;
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  // program frame of the mode
  double radius_mm = 0;
  double t_s = 0;  // time of the cycle, s (0 when not logged)
  int line = 0;    // 1-based line in the log
};

/// Parse log lines (blank and '#' lines skipped). False with one diagnostic
/// (file:line:column) at the first bad line, or when fewer than 4 cycles.
bool parse_probe_log(const std::vector<std::string>& lines, const std::string& file, std::vector<ProbeCycle>& out,
                     std::vector<Diagnostic>& diagnostics);

/// The program frame a mode reports its measured centres in.
enum class ReportFrame {
  MachineParallel,  // DPP (G54), RTDFO (G54.2): axes parallel to the machine's
  Table,            // RTCP (G43.4): the table-fixed workpiece frame
  Feature           // TW (G68.2): kin::tool_axis_frame of the probe axis, in the table frame
};

struct MapReduction {
  char moving_axis = 'C';  // the rotary axis the map sweeps
  std::vector<double> b_deg, c_deg;
  std::vector<Eigen::Vector3d> error_mm;           // machine frame, one per indexation
  std::vector<Eigen::Vector3d> centre_machine_mm;  // measured centres, machine coordinates
  std::vector<double> t_s;
  std::vector<double> dist_from_mean_mm;
  CircleFit circle;       // LSE eccentric circle, plane normal to the moving axis
  CircleFit closed_form;  // the same fit of e = (I - Ry) dB + Ry (I - Rz) dC
  LocationEstimate estimate;
};

/// Reduce one map. `cycles` starts with the reference at B = C = 0 (where
/// every mode's frame agrees); `nominal` gives the rotation of the table
/// (axes named B and C); `belief` is the model the mode computes with;
/// `work_origin_mm` the work offset (table frame); `dB`, `dC` = true pivot -
/// believed pivot (mm) for the closed form. False with `error` set when the
/// map does not move exactly one of B, C.
bool reduce_map(const std::vector<ProbeCycle>& cycles, ReportFrame frame, const kin::MachineModel& nominal,
                const kin::MachineModel& belief, const Eigen::Vector3d& work_origin_mm, const Eigen::Vector3d& dB,
                const Eigen::Vector3d& dC, MapReduction& out, std::string& error);

}  // namespace pivot::probe

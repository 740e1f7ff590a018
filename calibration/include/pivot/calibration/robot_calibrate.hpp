#pragma once
// The calibration loop of a six-revolute robot measured by a laser tracker
// (docs/robot.md): nominal + registration -> identifiable geometric errors
// (Jacobian rank, null space, condition number, what the base / tool absorb)
// -> residual study (joint angle, gravity load, wrist load, time, approach
// direction) -> candidate effects added by forward selection on held-out
// poses, each with its uncertainty and significance -> RMS / p95 / max of
// every step on the fit and the validation poses. Also distance-only
// identification (no registration) for comparison, and saved models that
// predict other pose files without refitting.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "pivot/calibration/local_structure.hpp"
#include "pivot/calibration/robot_data.hpp"
#include "pivot/diag/diagnostic.hpp"
#include "pivot/kinematics/serial_robot.hpp"

namespace pivot::calib {

enum class JointSource { Measured, Commanded };
const char* joint_source_name(JointSource s);

/// Parameters beyond the 45 geometric ones (kin::robot_param), in the same
/// flat vector. Each effect is a group of slots; an effect not in the model
/// has its slots at 0.
namespace robot_effect {
inline constexpr int kComplianceJ2 = kin::robot_param::kCount;  ///< dtheta2 = c * lever2(wrist centre) [rad/mm]
inline constexpr int kComplianceJ3 = kComplianceJ2 + 1;         ///< dtheta3 = c * lever3(wrist centre)
inline constexpr int kComplianceWrist = kComplianceJ3 + 1;      ///< dtheta4, dtheta5 = c * lever(flange) (2)
inline constexpr int kBacklash = kComplianceWrist + 2;          ///< dtheta_i = b_i * approach sign_i (6)
inline constexpr int kDriftLinear = kBacklash + 6;              ///< tracker drift = v * (seq - 1) [mm/pose] (3)
inline constexpr int kDriftSettling = kDriftLinear + 3;         ///< A (1 - exp(-(seq-1)/tau)): A xyz [mm], tau [poses]
inline constexpr int kCount = kDriftSettling + 4;
}  // namespace robot_effect

using RobotVector = Eigen::Matrix<double, robot_effect::kCount, 1>;

/// Name of any slot ("J2.dtheta", "compliance.J2", "backlash.J5", "drift.settling.tau").
std::string robot_slot_name(int i);

/// One candidate effect: a name and its slots.
struct RobotEffectInfo {
  std::string name;  ///< "compliance.J2", "compliance.J3", "compliance.wrist", "backlash", "drift.linear",
                     ///< "drift.settling", "drift.fixed" (no slots: the fixed reflectors' record)
  std::vector<int> slots;
};
const std::vector<RobotEffectInfo>& robot_effects();

/// A calibrated robot: everything `predict` needs (self-contained).
struct RobotModel {
  kin::SerialRobot robot;  ///< nominal geometry
  JointSource joints = JointSource::Measured;
  RobotVector p = RobotVector::Zero();            ///< all slots
  std::vector<std::string> effects;               ///< effects in the model
  bool drift_fixed = false;                       ///< subtract the fixed reflectors' drift
  std::array<Eigen::Vector3d, 3> fixed_ref_mm{};  ///< their reference positions
  std::array<bool, 3> fixed_ref_ok{};
  double fixed_gate_mm = 0.1;        ///< a fixed reading further than this from its reference is not used
  std::array<bool, 3> reflectors{};  ///< tool reflectors the model knows
};

/// Precomputed per-pose inputs (joint angles in rad, load levers, approach signs).
struct RobotPoseInput {
  Eigen::Matrix<double, 6, 1> q_rad;
  Eigen::Matrix<double, 6, 1> lever_wrist_mm;          ///< gravity lever of a weight at the wrist centre, per joint
  Eigen::Matrix<double, 6, 1> lever_flange_mm;         ///< same for a weight at the flange
  Eigen::Matrix<double, 6, 1> approach;                ///< sign(q_i - q_i of the previous pose), 0 for the first
  double t = 0.0;                                      ///< seq - 1
  Eigen::Vector3d drift_mm = Eigen::Vector3d::Zero();  ///< fixed-reflector drift (when drift_fixed)
  int drift_readings = 0;
};
RobotPoseInput robot_pose_input(const RobotModel& m, const RobotPose& pose, const RobotPose* previous);
/// Predicted tracker reading of tool reflector k at a pose [mm].
Eigen::Vector3d robot_predict(const RobotModel& m, const RobotVector& p, const RobotPoseInput& in, int k);

/// d robot_predict / d slots for every tool reflector k the model knows
/// (want[k]) at one pose: J[k] is 3 x robot_effect::kCount [mm per slot unit]
/// (geometry from kin::robot_reflector_jacobians, the effects by the chain
/// rule: a joint-angle effect is the joint's dtheta column times its input,
/// the drifts are translations). pred[k] = robot_predict(m, p, in, k).
using RobotJacobian = Eigen::Matrix<double, 3, robot_effect::kCount>;
void robot_predict_jacobian(const RobotModel& m, const RobotVector& p, const RobotPoseInput& in,
                            std::array<Eigen::Vector3d, 3>& pred, std::array<RobotJacobian, 3>& J);

struct ErrorStats {
  int n = 0;
  double rms_mm = 0, p95_mm = 0, max_mm = 0;
};
ErrorStats error_stats(std::vector<double> distances_mm);

struct RobotStep {
  std::string name;    ///< "nominal + registration", "+ geometry (31)", "+ compliance.J2"...
  int parameters = 0;  ///< free parameters
  ErrorStats fit, validation;
};

struct RobotEffectTrial {
  std::string name;
  int round = 0;
  bool accepted = false;
  double delta_bic = 0;          ///< on the fit poses (negative: better)
  double validation_rms_mm = 0;  ///< with the effect
  std::vector<std::string> slots;
  std::vector<double> value, sigma;  ///< value and 1-sigma per slot (internal units)
};

struct StudyBin {
  double lo = 0, hi = 0;
  int n = 0;
  Eigen::Vector3d mean_um = Eigen::Vector3d::Zero();
  double rms_um = 0;
};
/// Residual binned by one factor: the largest |bin mean| in units of its
/// standard error, and the Bonferroni-corrected p-value over bins x 3 axes.
struct StudyFactor {
  std::string name;
  std::vector<StudyBin> bins;
  double max_z = 0;
  double p_corrected = 1;
  int worst_bin = -1;
};

struct Identifiability {
  int candidates = 0, rank = 0;
  double condition_number = 0;  ///< of the column-normalised Jacobian of the kept set
  std::vector<int> kept;
  struct Dropped {
    int slot;
    std::vector<std::pair<int, double>> absorbed_by;  ///< kept slot, coefficient (largest first)
    std::string why;
  };
  std::vector<Dropped> dropped;
  std::vector<double> singular_values;  ///< of the full candidate set (normalised), descending
};

struct DistanceComparison {
  int pairs_fit = 0, pairs_validation = 0;
  double position_based_distance_rms_mm = 0, distance_only_distance_rms_mm = 0;  ///< validation pairs
  ErrorStats position_based_validation,
      distance_only_validation;  ///< 3-D, distance-only after a base-only registration
  int rank = 0;
};

struct RobotCalibrationOptions {
  int fit_first = 1, fit_last = 500;  ///< seq range for fitting in the selection phase
  int validation_first = 501, validation_last = 700;
  std::optional<JointSource> joints;    ///< force one; else chosen on validation
  std::vector<std::string> candidates;  ///< empty: all of robot_effects()
  double min_validation_gain = 0.01;    ///< an effect must cut validation RMS by >= 1 %
  double max_delta_bic = -10.0;         ///< and improve BIC on the fit poses by >= 10
  double rank_tolerance = 1e-4;         ///< column-normalised projection residual
  bool distance_comparison = true;
  int max_iterations = 30;
  /// Analytic Jacobians (robot_predict_jacobian); false: finite differences
  /// as before (the same fits, ~x slower: kept for the bench ratio).
  bool analytic_jacobian = true;
};

struct RobotCalibrationReport {
  int poses = 0, fit_poses = 0, validation_poses = 0, final_poses = 0;
  int fixed_rejected = 0;     ///< fixed-reflector readings off their reference by > gate
  double noise_floor_um = 0;  ///< pooled 1-sigma of the tool reflectors' mutual distances
  std::array<double, 3> mutual_distance_sigma_um{};
  double fixed_drift_median_um = 0, fixed_drift_p95_um = 0;
  std::array<ErrorStats, 2> joint_source_validation;  ///< geometry step, measured / commanded
  JointSource joints = JointSource::Measured;
  double joint_cmd_vs_read_rms_deg = 0;
  Identifiability identifiability;
  std::vector<RobotStep> steps;
  std::vector<RobotEffectTrial> trials;
  std::vector<StudyFactor> study_before, study_after;  ///< residual study after geometry / at the end (validation+fit)
  /// Local structure (runs test and sliding-window scan with a permutation
  /// correction, local_structure.hpp) along q1..q6, the gravity levers and
  /// seq, on the same poses as study_before / study_after.
  LocalScanReport local_before, local_after;
  DistanceComparison distance;
  ErrorStats final_fit;  ///< the chosen model refitted on all poses
  struct Estimate {
    std::string slot;
    double value = 0, sigma = 0;  ///< internal units (rad/mm, rad, mm/pose, mm, poses)
  };
  std::vector<Estimate> final_estimates;  ///< effect slots of the final model, 1-sigma from s^2 (J^T J)^-1
  std::vector<std::string> final_effects;
};

/// The loop. `model` receives the chosen model refitted on all poses of
/// `data`. False (with diagnostics) when the data cannot be used.
bool calibrate_robot(const RobotData& data, const kin::SerialRobot& robot, const RobotCalibrationOptions& options,
                     RobotCalibrationReport& report, RobotModel& model, std::vector<Diagnostic>& diagnostics);

/// Fit `model` (its effects and joint source as given, free slots = the
/// identifiable geometric set + effect slots) to the poses of `data` with
/// seq in [first, last]. Returns the fit statistics.
ErrorStats fit_robot_model(const RobotData& data, int first, int last, const std::vector<int>& free_slots,
                           RobotModel& model, int max_iterations = 30);

struct RobotPrediction {
  int seq = 0, reflector = 0;  ///< reflector 1-based
  Eigen::Vector3d predicted_mm, measured_mm;
  double error_mm = 0;
};
/// Evaluate a saved model on poses without refitting.
ErrorStats predict_robot(const RobotModel& model, const RobotData& data, std::vector<RobotPrediction>& out);

/// Saved model: JSON text, and its reader (errors at file:line:col).
std::string robot_model_json(const RobotModel& model, const RobotCalibrationReport* report);
bool read_robot_model(const std::string& text, const std::string& file, RobotModel& model,
                      std::vector<Diagnostic>& diagnostics);

}  // namespace pivot::calib

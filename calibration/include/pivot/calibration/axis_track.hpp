#pragma once
// Axis-track calibration: one joint of a machine or robot turns while the
// others stay fixed, and a tracker measures several reflectors (SMRs) fixed
// to the moving body. Per joint this fits the axis average line (common to
// every SMR: one rigid body turns) and one circle per SMR by nonlinear least
// squares, splits the residual of every pose and SMR into radial, axial and
// tangential components, converts the tangential part into an angle error of
// the joint, and adds a candidate effect (angular positioning error, error
// motion) only where leave-one-pose-out cross-validation says it pays.
//
// Model (rigid body, per joint), for pose i with commanded angle theta_i and
// SMR k whose position at theta = 0 is s_k:
//   x_ik = p + Rot(u, theta_i + d_ang(theta_i)) (s_k - p)
//          + t_ax(theta_i) u + w(theta_i) x Rot(...)(s_k - p) + t_rad(theta_i)
// p, u = axis average line (point, unit direction; a positive joint angle
// turns right-handed about u); d_ang, t_ax, w, t_rad are the candidate
// effects (zero in the base model); a constant angle offset is absorbed in s_k.
// Units: mm and rad inside; the results name their unit (um, urad, deg).
// Nothing here prints, reads the clock or exits.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::calib {

// ---------------------------------------------------------------------------
// Input: the circle-point file of fanuc-lt-cpa (N1N2N3Jval.csv)
// ---------------------------------------------------------------------------

/// One measured pose: the SMR positions in the tracker frame and the six
/// controller joint values.
struct TrackRow {
  int line = 0;                         ///< 1-based line in the file
  std::vector<Eigen::Vector3d> smr_mm;  ///< size = TrackData::smr_count
  std::array<double, 6> joints_deg{};   ///< controller J1..J6 [deg]
};

struct TrackData {
  std::string file;
  int smr_count = 3;
  std::vector<TrackRow> rows;
};

struct TrackReadResult {
  std::optional<TrackData> data;
  std::vector<Diagnostic> diagnostics;
};

/// Columns of the whitespace-separated file: 3 * smr_count SMR coordinates
/// (x y z of N1, N2, ... [mm]), then 6 ignored controller values, then J1..J6
/// [deg]: 21 numbers a row for three SMRs. Blank lines and lines starting with
/// '#' are skipped. Never throws on bad text: a wrong field count, a field that
/// is not a number or a non-finite value gives a Diagnostic at file:line:column.
TrackReadResult parse_track(std::string_view text, std::string file, int smr_count = 3);
/// Reads `path` and calls parse_track (an unreadable file is a Diagnostic).
TrackReadResult read_track_file(const std::filesystem::path& path, int smr_count = 3);

/// The poses of one joint group: only `joint` turns.
struct JointTrack {
  int joint = 0;                                     ///< 1..6
  std::vector<int> lines;                            ///< file line of each pose
  std::vector<double> angle_rad;                     ///< the moving joint's angle per pose
  std::vector<std::vector<Eigen::Vector3d>> smr_mm;  ///< [pose][smr]
  std::array<double, 6> start_deg{};                 ///< physical joint angles of the first pose [deg]
};

struct SplitOptions {
  /// FANUC J2/J3 coupling: the controller's J3 is the forearm angle to the
  /// horizontal, so the physical elbow angle is J3 + J2 (a J2 sweep with
  /// J3 = -J2 turns the whole arm rigidly about J2).
  bool fanuc_j2_j3_coupling = true;
  int min_poses = 4;  ///< LOPO on a rigid-body circle fit needs at least 4
  double same_angle_tol_deg = 1e-6;
};

/// Splits the rows into maximal runs of consecutive rows in which exactly one
/// physical joint changes (detected from the joint values, not from row
/// numbers). A run shorter than `min_poses` or a step that moves two joints at
/// once with no room for a group is a Diagnostic; the groups found are
/// returned either way.
std::vector<JointTrack> split_by_joint(const TrackData& data, const SplitOptions& options,
                                       std::vector<Diagnostic>& diagnostics);

// ---------------------------------------------------------------------------
// Fit
// ---------------------------------------------------------------------------

/// Candidate effect families (ISO 230-1 style: angular positioning error and
/// error motions of the joint, as functions of the commanded angle theta).
enum class EffectFamily {
  AngleScale,      ///< "angle.scale":      d_ang = a theta              [urad/rad] (transmission ratio)
  AngleQuadratic,  ///< "angle.quadratic":  d_ang = b theta^2            [urad/rad^2]
  AngleHarmonic1,  ///< "angle.harmonic1":  d_ang = c sin th + d cos th  [urad] (2 terms; gravity/compliance, eccentric
                   ///< gear)
  AxialScale,      ///< "axial.scale":      t_ax = e theta               [um/rad]
  RadialScale,     ///< "radial.scale":     t_rad = f theta r_c(theta)   [um/rad] (r_c: unit radial direction of the
                   ///<                     SMR centroid, turning with the body: the arm length changes with theta)
  TiltScale,       ///< "tilt.scale":       w = theta (g1 e1 + g2 e2)    [urad/rad] (2 terms; wobble, about p)
  /// "angle.gravity": d_ang = k * lever(theta), lever = -up . (u x r_c(theta)),
  /// the fraction of the SMR centroid's radius that is horizontal: the joint
  /// deflection of a compliant joint under the gravity torque of a body whose
  /// centre of mass lies in the direction of the SMRs [urad at a horizontal lever].
  AngleGravity,
  /// Two-axis families (need AxisTrackOptions::elbow_point_mm: the next,
  /// parallel joint's axis, J3 for a J2 sweep): the body beyond the elbow
  /// turns by phi(theta) more about the elbow axis, which itself turns with
  /// the joint (it is on the upper arm):
  ///   x' = pe(theta) + Rot(u, phi) (x - pe(theta)),  pe(theta) = p + Rot(u, theta) (pe0 - p)
  /// "elbow.scale":   phi = k theta   [urad/rad] (the J2/J3 coupling ratio is not exact)
  /// "elbow.gravity": phi = k lever_e(theta), lever_e = -up . (u x r_e(theta)), r_e the
  ///                  unit radial of the SMR centroid about the elbow axis [urad at a
  ///                  horizontal forearm] (elbow compliance under the forearm's weight)
  ElbowScale,
  ElbowGravity,
};

enum class ResidualComponent { Radial, Axial, Tangential };

/// The residual component a family mainly acts on (the selection tries the
/// families of the dominant component first): angle.* -> tangential,
/// radial.scale -> radial, axial.scale and tilt.scale -> axial.
ResidualComponent family_component(EffectFamily f);
std::string_view component_name(ResidualComponent c);  ///< "radial", "axial", "tangential"

/// Effect family name as it appears in the report ("angle.scale", ...).
std::string_view family_name(EffectFamily f);
/// Number of coefficients of the family (1 or 2).
int family_terms(EffectFamily f);
std::vector<EffectFamily> all_families();

struct AxisTrackOptions {
  int max_extra_terms = 2;  ///< six poses are few: 1-2 extra coefficients at most
  /// Keep a candidate only when its LOPO RMS (3-D residual length) is below
  /// this fraction of the current model's LOPO RMS.
  double lopo_gain = 0.8;
  /// SMRs closer than this to the axis are low-leverage: they still locate the
  /// axis, but are left out of the angle-error estimate (their tangential
  /// residual in um is reported, its angle is not).
  double low_leverage_radius_mm = 20.0;
  /// "unexplained" when, after the final model, the LOPO tangential RMS
  /// exceeds this factor times the larger of the LOPO radial and axial RMS
  /// (the radial/axial scatter is the noise floor of this track).
  double unexplained_factor = 2.0;
  std::vector<EffectFamily> candidates = all_families();
  /// Up in the tracker frame (for angle.gravity). Trackers are levelled; on
  /// fanuc-lt-cpa the fitted J1 axis is within 8 mrad of +z.
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  /// A point on the elbow axis (parallel to this joint's) at theta = 0, tracker
  /// frame [mm]; unset: the elbow.* families are not tried. analyse_tracks sets
  /// it for J2 from the J3 group's axis line.
  std::optional<Eigen::Vector3d> elbow_point_mm;
};

/// One residual: measured minus model, in the local frame of the SMR's circle.
struct ResidualComponents {
  double radial_um = 0, axial_um = 0, tangential_um = 0;
};

struct ResidualStats {
  double rms_radial_um = 0, rms_axial_um = 0, rms_tangential_um = 0, rms_3d_um = 0;
  double max_radial_um = 0, max_axial_um = 0, max_tangential_um = 0, max_3d_um = 0;  ///< max |.|
  double rms_angle_urad = 0, max_angle_urad = 0;  ///< joint angle error from the high-leverage SMRs
};

struct SmrCircle {
  double radius_mm = 0;
  double axial_mm = 0;   ///< circle centre along u from axis_point_mm
  double phase_deg = 0;  ///< angle of s_k about u from the reference direction e1 (see AxisLine)
  bool low_leverage = false;
};

struct AxisLine {
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();    ///< on the line, nearest the SMRs' centroid at theta = 0
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  ///< unit; positive joint angle is right-handed about it
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX();  ///< reference direction normal to u (phase 0, radial/tilt terms)
};

struct AddedEffect {
  std::string name;             ///< e.g. "angle.scale", "angle.harmonic1.sin"
  std::string family;           ///< e.g. "angle.harmonic1"
  double value = 0, sigma = 0;  ///< in `unit`; sigma = standard uncertainty from the fit covariance
  std::string unit;
};

/// A candidate tried during selection: LOPO RMS (3-D) with it added to the
/// model current at that step. Selection traces the dominant component: the
/// components are taken in order of their LOPO RMS, only the families acting
/// on that component are tried, and the best is kept if its LOPO RMS is below
/// lopo_gain times the current one; else the next component is tried.
struct CandidateTrial {
  int step = 0;
  std::string family;
  std::string component;  ///< the residual component being traced at this step
  double lopo_rms_3d_um = 0;
  double in_sample_rms_3d_um = 0;
  bool accepted = false;
};

/// Everything a model gives on one track.
struct ModelEvaluation {
  AxisLine line;
  std::vector<SmrCircle> circles;
  std::vector<AddedEffect> effects;
  std::vector<std::vector<ResidualComponents>> residual;       ///< in sample, [pose][smr]
  std::vector<double> angle_error_urad;                        ///< in sample, per pose (NaN if no high-leverage SMR)
  std::vector<std::vector<ResidualComponents>> lopo_residual;  ///< pose held out, [pose][smr]
  std::vector<double> lopo_angle_error_urad;
  ResidualStats in_sample, lopo;
  int iterations = 0;
  bool converged = false;
};

struct JointReport {
  int joint = 0;
  std::vector<int> lines;
  std::vector<double> angle_deg;
  ModelEvaluation before;  ///< base model: axis line + circles only
  ModelEvaluation after;   ///< base + the effects that paid
  std::vector<CandidateTrial> trials;
  /// Correlation over poses of the before-model angle error seen by the two
  /// high-leverage SMRs with the largest radii (NaN if fewer than two): near
  /// 1 means the residual is one rigid angle error, not tracker noise.
  double smr_angle_correlation = 0;
  /// 3-D distance between measurements at physically equal angles (theta
  /// apart by a multiple of 360 deg), raw data, per SMR, pooled RMS [um]; NaN if none.
  double same_pose_repeatability_um = 0;
  bool unexplained = false;
  std::string unexplained_where;  ///< which component, where (pose), empty when explained
  /// Effects this track's design cannot test, each with the reason from the
  /// data: "approach direction: ..." when every step turns the same way (a
  /// direction-dependent error is then one constant offset, absorbed by the
  /// SMR positions); "gravity: ..." when the axis is within 5 deg of `up`
  /// (the gravity lever does not change with the angle).
  std::vector<std::string> not_testable;
};

/// Fits, selects effects and reports one joint. Never throws on data; a
/// degenerate track (fewer than 4 poses, all angles equal) gives a report with
/// converged = false and a note in unexplained_where.
JointReport analyse_joint(const JointTrack& track, const AxisTrackOptions& options = {});

/// analyse_joint for every track, where J2's two-axis (elbow.*) candidates
/// get the elbow axis from the J3 track's base-model line, when both groups
/// exist and their axes are parallel (|u2 . u3| > 0.999). The J3 group's
/// own J2 angle (start_deg) places that line at J2 = 0.
std::vector<JointReport> analyse_tracks(const std::vector<JointTrack>& tracks, const AxisTrackOptions& options = {});

/// Fits the base model plus the given families (no selection) and evaluates it
/// in sample and leave-one-pose-out.
ModelEvaluation evaluate_model(const JointTrack& track, const std::vector<EffectFamily>& families,
                               const AxisTrackOptions& options = {});

}  // namespace pivot::calib

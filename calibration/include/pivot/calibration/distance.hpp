#pragma once
// Distance-based calibration of the Exechon-type hybrid machine (issue 12,
// SCIENCE.md §3): tool points measured by an articulated-arm CMM in its own
// (unknown) frame, so only distances between pairs of points carry
// information. The measurement file, synthetic data on the true machine, the
// paper's iterated least squares (forward-difference Jacobian, Gauss-Newton)
// and a Levenberg-Marquardt variant, identifiability from the Jacobian, a
// Monte-Carlo of repeated trials, the hole-pattern test piece and the
// undeclared-effect loop. No I/O except the CSV reader/writer; no printing.
//
// Measurement file (`# pivot aacmm v1`):
//   # pivot aacmm v1
//   # machine: exechon            (optional "# key: value" lines)
//   pose,L1_mm,L2_mm,L3_mm,A_deg,C_deg,x_mm,y_mm,z_mm
//   0,713.862,733.764,713.862,0,0,12.5,-3.1,401.2
// Pose numbers are 0-based and consecutive. Pair file: header `i,j`, then
// 0-based pose numbers; no pair file = all pairs.

#include <Eigen/Dense>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "pivot/calibration/results.hpp"
#include "pivot/diag/diagnostic.hpp"
#include "pivot/kinematics/hybrid.hpp"

namespace pivot::calib {

namespace hyb = pivot::kin::hybrid;

struct AacmmPose {
  hyb::HybridJoints q = hyb::HybridJoints::Zero();     ///< L1..L3 mm, A, C rad
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();  ///< in the arm's frame
  int line = 0;                                        ///< 1-based source line (0 when synthetic)
};

struct AacmmData {
  std::string file;
  std::string machine;  ///< "# machine:" header, may be empty
  std::vector<AacmmPose> poses;
  std::vector<std::pair<int, int>> pairs;  ///< 0-based pose indices
};

/// Reads a `# pivot aacmm v1` file. Errors (file:line:col): missing magic or
/// header, wrong field count, non-numbers, NaN/inf, pose numbers out of
/// order, duplicated pose (same joint readings as an earlier row).
bool read_aacmm_csv(const std::filesystem::path& path, AacmmData& data, std::vector<Diagnostic>& diags);
bool parse_aacmm_csv(const std::string& text, const std::string& file, AacmmData& data, std::vector<Diagnostic>& diags);
/// Reads a pair file (`i,j`) against data.poses (index range, i != j,
/// duplicates) into data.pairs.
bool parse_pairs_csv(const std::string& text, const std::string& file, AacmmData& data, std::vector<Diagnostic>& diags);
bool read_pairs_csv(const std::filesystem::path& path, AacmmData& data, std::vector<Diagnostic>& diags);
/// All pairs i < j.
std::vector<std::pair<int, int>> all_pairs(int poses);
std::string format_aacmm_csv(const AacmmData& data);
std::string format_pairs_csv(const AacmmData& data);

// ------------------------------------------------------------ synthesis
/// Gaussian numbers from a seeded mt19937_64 by Box-Muller (portable: not
/// std::normal_distribution, whose output differs between libraries).
class GaussianSource {
 public:
  explicit GaussianSource(std::uint64_t seed);
  double uniform();                      ///< [0, 1)
  double gaussian();                     ///< N(0, 1)
  std::uint64_t below(std::uint64_t n);  ///< uniform integer in [0, n), unbiased
 private:
  std::mt19937_64 rng_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

struct AacmmPlan {
  int poses = 102;
  int distances = 2432;        ///< pairs drawn from all pairs (<= poses (poses-1)/2)
  double accuracy_mm = 0.018;  ///< RMS 3-D point error; per coordinate accuracy / sqrt(3)
  std::uint64_t seed = 1;
  /// Joint ranges the poses are drawn from (within the strokes).
  double leg_min_mm = 600.0, leg_max_mm = 830.0;
  double a_min_deg = 0.0, a_max_deg = 90.0;
  double c_min_deg = -180.0, c_max_deg = 180.0;
  /// Random: the first `poses` poses drawn (the seed's plan). DOptimal:
  /// `candidates` poses drawn the same way (the first `poses` of them are
  /// the Random plan), then `poses` of them chosen by d_optimal_poses on
  /// the design model (synthesize_aacmm's `design_model`: the nominal, what
  /// the experimenter knows), then the pairs drawn among those.
  /// EOptimal: the same with e_optimal_poses.
  enum class Design { Random, DOptimal, EOptimal } design = Design::Random;
  int candidates = 1000;
};

/// What the D-optimal selection did (docs/hybrid.md "Choosing the poses").
struct DesignSummary {
  int candidates = 0, selected = 0, exchanges = 0, passes = 0;
  /// The parameters the criterion is on: the identifiable subset of the 26
  /// found from the candidates' point Jacobian after the arm's 6 placement
  /// parameters (greedy Gram-Schmidt, paper order, unit columns).
  std::vector<int> identifiable;
  /// log det of the information matrix (unit-scaled columns of the
  /// identifiable parameters and the 6 placement parameters, summed over
  /// the poses' tool points) of the first `selected` candidates (= the
  /// random plan) and of the chosen poses.
  double log_det_first = 0.0, log_det_selected = 0.0;
  /// (det selected / det first)^(1/p): the D-efficiency gain per parameter.
  double d_efficiency_gain = 1.0;
  /// The smallest eigenvalue of the same information matrix, first and
  /// chosen poses (the E criterion; both designs report it).
  double min_eig_first = 0.0, min_eig_selected = 0.0;
};

/// Chooses `n` of the candidate joint vectors maximising det of the
/// information matrix sum_i A_i^T A_i, A_i = d tool point_i / d (identifiable
/// parameters, arm placement) (3 x p; central differences on `m`). Fedorov
/// exchange (rank-3 determinant-lemma updates) starting from the first n
/// candidates, until no exchange improves log det by 1e-9 (at most
/// `max_passes` sweeps). Returns the chosen indices in increasing order;
/// empty when a candidate does not close on `m` or n is out of range.
std::vector<int> d_optimal_poses(const hyb::HybridModel& m, const std::vector<hyb::HybridJoints>& candidates, int n,
                                 DesignSummary& summary, int max_passes = 8);

/// The same selection on the E criterion: maximise the smallest eigenvalue
/// of that information matrix (the worst-determined direction of the
/// parameters). Exchange from the first n candidates: for each chosen pose,
/// the 8 outside candidates with the largest first-order gain |R_k v|^2 (v
/// the eigenvector of the smallest eigenvalue) are tried exactly and the
/// best is swapped in when it raises the smallest eigenvalue (relative
/// 1e-9); until a pass swaps nothing (at most `max_passes`).
std::vector<int> e_optimal_poses(const hyb::HybridModel& m, const std::vector<hyb::HybridJoints>& candidates, int n,
                                 DesignSummary& summary, int max_passes = 8);

/// Poses drawn on `truth` (rejecting any outside its workspace), points from
/// its forward kinematics placed by a random rigid arm pose, plus noise.
/// False when the plan cannot be met (reason in `error`).
/// plan.design == DOptimal chooses the poses on `design_model` (the
/// nominal; `truth` when null) and fills `design` when given.
bool synthesize_aacmm(const hyb::HybridModel& truth, const AacmmPlan& plan, AacmmData& out, std::string& error,
                      const hyb::HybridModel* design_model = nullptr, DesignSummary* design = nullptr);

// ------------------------------------------------------------ identification
enum class DistanceMethod { GaussNewton, LevenbergMarquardt };

struct DistanceOptions {
  DistanceMethod method = DistanceMethod::GaussNewton;
  int max_iterations = 30;
  /// Forward-difference step of the paper's Jacobian (mm or rad).
  double difference_step = 1e-5;
  /// Relative tolerance on the scaled singular values / Gram-Schmidt
  /// residual below which a parameter is not identifiable.
  double rank_tolerance = 1e-6;
  /// Extra effects the loop may add (indices >= kPaperParams).
  std::vector<int> candidate_effects = {hyb::kScale1, hyb::kScale2, hyb::kScale3, hyb::kC0};
  bool effect_loop = true;
  /// An effect enters when it lowers BIC by more than this (BIC on the 3N
  /// independent point coordinates: distances sharing a pose are correlated).
  double bic_threshold = 10.0;
  /// Arm accuracy (RMS 3-D point error, mm): the floor the residual is
  /// compared with, and the weak test (a parameter whose 1-sigma moves a
  /// tool point by more than this is weak; angles through a 300 mm lever,
  /// leg scales through 700 mm).
  double accuracy_mm = 0.018;
  /// The residual is "unexplained" when its RMS exceeds the floor by this factor.
  double unexplained_factor = 1.25;
};

struct DistanceIteration {
  int iteration = 0;  ///< 0 = start (nominal)
  double rms_um = 0.0;
  double step_norm = 0.0;
  hyb::Params deviation = hyb::Params::Zero();  ///< file units (mm, deg, ppm)
};

struct WeakParameter {
  int index = 0;
  std::string reason;
};

struct EffectStep {
  int index = 0;
  double rms_before_um = 0.0, rms_after_um = 0.0;
  double delta_bic = 0.0;
  double correlation = 0.0;  ///< of the residual with the effect's unexplained column
};

struct DistanceReport {
  int poses = 0, distances = 0;
  double rms_before_um = 0.0, rms_after_um = 0.0;
  double rms_23_um = 0.0;       ///< after the paper's parameters only (before effects)
  double noise_floor_um = 0.0;  ///< accuracy_mm * sqrt(2/3): the RMS a perfect model leaves
  /// Per-coordinate point noise estimated from the residual (mm); x sqrt(3)
  /// it is the arm's RMS 3-D accuracy the data show.
  double point_sigma_mm = 0.0;
  std::vector<DistanceIteration> iterations;
  std::vector<ParameterResult> parameters;  ///< the 26 paper parameters, then added effects
  std::vector<NotIdentifiable> not_identifiable;
  std::vector<WeakParameter> weak;
  std::vector<int> identified;      ///< estimated parameter indices
  double condition_number = 0.0;    ///< of the column-scaled Jacobian of `identified`
  Eigen::VectorXd singular_values;  ///< scaled Jacobian of all 26, descending
  Eigen::MatrixXd correlation;      ///< of `identified`
  std::vector<EffectStep> effects;
  bool unexplained = false;
  std::string termination;
  hyb::Params identified_params = hyb::Params::Zero();  ///< absolute, internal units
  Eigen::VectorXd residual_before_um, residual_after_um;
};

/// Distances |tip_i - tip_j| of the pairs on model p (NaN when a pose does
/// not close). `seeds` are per-pose passive seeds (updated).
bool model_distances(const hyb::HybridModel& m, const AacmmData& data, std::vector<hyb::Passive>& seeds,
                     Eigen::VectorXd& d);
/// Measured distances of the pairs.
Eigen::VectorXd measured_distances(const AacmmData& data);

/// Identifies the deviations of `nominal` from the data. Diagnostics (with
/// file:line) for poses that do not close on the nominal model.
bool identify_distances(const hyb::HybridModel& nominal, const AacmmData& data, const DistanceOptions& opt,
                        DistanceReport& report, std::vector<Diagnostic>& diags);

/// The Jacobian d(distance)/d(parameter) (internal units) of the pairs at
/// m, central differences, for the parameter indices `cols`.
Eigen::MatrixXd distance_jacobian(const hyb::HybridModel& m, const AacmmData& data, const std::vector<int>& cols,
                                  double step);

// ------------------------------------------------------------ Monte-Carlo
struct MonteCarloResult {
  int trials = 0;
  std::vector<double> mean, stddev;  ///< per paper parameter (26), file units
  /// Parameters whose trial-to-trial spread exceeds 10 % of their true
  /// deviation (or 0.005 mm / 0.0005 deg when the deviation is ~0).
  std::vector<int> non_reproducing;
};
MonteCarloResult monte_carlo(const hyb::HybridModel& nominal, const hyb::HybridModel& truth, const AacmmPlan& plan,
                             int trials, const DistanceOptions& opt);

// ------------------------------------------------------------ test piece
/// ISO 10791-7-style hole pattern: four holes D1..D4 on a 104 mm square and
/// four E1..E4 below them, drilled tool-down (A = C = 0) by the controller's
/// model on the true machine; pitch = XY distance of the drilled centres.
struct HolePattern {
  Eigen::Vector3d centre_mm{0.0, 45.0, -1000.0};
  double pitch_mm = 104.0;
  double e_depth_mm = 20.0;
};
struct HolePitches {
  bool ok = false;
  double d_error_mm[4] = {0, 0, 0, 0};  ///< D1-D2, D2-D3, D3-D4, D4-D1
  double e_error_mm[4] = {0, 0, 0, 0};  ///< E1-E2, ...
  double max_abs_mm() const;
};
HolePitches drill_hole_pattern(const hyb::HybridModel& controller, const hyb::HybridModel& truth,
                               const HolePattern& pattern = {});

}  // namespace pivot::calib

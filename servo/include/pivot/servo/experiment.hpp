#pragma once
// The paper's Section 4 experiment on the virtual machine: the eq. (35)
// reference sampled at T, five drives with their controllers, and every
// sample analysed (true tip and orientation contour errors, all
// estimates). Summary as `pivot servo`'s JSON reports it; the rotary
// Coulomb friction root search (friction_tune_peak_um).

#include <string>
#include <vector>

#include "pivot/machines/drives.hpp"
#include "pivot/servo/contour.hpp"
#include "pivot/servo/reference.hpp"
#include "pivot/servo/trajectory.hpp"

namespace pivot::servo {

struct RunOptions {
  AcGeometry geometry;
  /// Overrides the drives' Coulomb friction of the rotary axes when >= 0.
  double rotary_coulomb_V = -1.0;
  /// Beyond the paper: add Fc sign(qd_ref) to every axis' control (friction
  /// feed-forward with the modelled Coulomb level).
  bool friction_feedforward = false;
  /// Beyond the paper: cross-coupled contour control; the compensated
  /// estimate (a P-system vector) is mapped to joint corrections through
  /// J^-1 and added to the joint reference with this gain (0: off).
  double contour_gain = 0.0;
  /// eq. (17) as printed: n = Pdd/|Pdd| (not normal to t while accelerating).
  bool printed_normal = false;
  /// The t_d guard (eq. 21 divides by the reference speed): below
  /// `td_min_speed_mm_s` of reference tip speed there is no shift (t_d = 0),
  /// and |t_d| is limited to `td_max_s`. 0 switches either part off.
  double td_min_speed_mm_s = 1.0;
  double td_max_s = 0.05;
};

/// eq. (21) t_d = e_t / |Pd| with RunOptions' guard.
double guarded_delay(const RefSample& ref, const Eigen::Vector3d& tip, const RunOptions& opt);

/// One analysed servo sample.
struct ServoSample {
  RefSample ref;
  Vec5 q;               // actual joints (true, not quantised)
  Vec5 u;               // control voltages
  Eigen::Vector3d tip;  // actual tool tip, P-system
  double true_um = 0;   // true tool-tip contour error
  /// The closest reference point is inside the path (not clamped to its
  /// start or end): only then is the true error a normal distance that the
  /// estimators (normal-plane components) can be compared with.
  bool interior = true;
  Estimates est;                                          // lengths mm, angles rad
  Eigen::Vector2d true_orient = Eigen::Vector2d::Zero();  // eq. (36), rad
};

struct AxisStability {
  std::string axis;
  double printed_ks = 0, used_ks = 0;
  double printed_rho = 0, used_rho = 0;  // spectral radius of the sampled loop
  bool printed_stable = false, used_stable = false;
};

struct EstimatorStats {
  double mean_abs_err_um = 0, max_abs_err_um = 0;
};

struct Peak {
  double t_s = 0, um = 0;
};

struct Summary {
  double peak_um = 0;
  double rms_um = 0;
  std::vector<Peak> peaks;
  std::vector<double> a_reversals_s, c_reversals_s;
  EstimatorStats basic, shifted, compensated;
  double max_dev_a_urad = 0, max_dev_c_urad = 0;                // eq. (34)
  double max_dev_metric_a_urad = 0, max_dev_metric_c_urad = 0;  // metric estimate
  double linear_friction_V = 0, rotary_friction_V = 0;
  std::vector<AxisStability> stable;
  double duration_s = 0, feed_mm_per_s = 0;
  int samples = 0;
};

/// The sampled-loop check of every axis (printed and used gains).
std::vector<AxisStability> check_stability(const machines::Drives& d);

/// Simulate and analyse the paper's helix (HelixReference); `out` is
/// resized once (one allocation).
void run_experiment(const machines::Drives& d, const RunOptions& opt, std::vector<ServoSample>& out);
/// The same on any reference (e.g. an NC program's PolylineReference).
void run_reference(const machines::Drives& d, const RunOptions& opt, const Reference& ref,
                   std::vector<ServoSample>& out);

/// The drives' feed-forward as a CNC interpolator delivers it (positions
/// every T): velocity and acceleration of `r` by central differences of the
/// reference positions one period before and after.
void differenced_feedforward(RefSample& r, const Vec5& q_prev, const Vec5& q_next, double T);

/// Reduce an analysed run (prominence of peaks > `prominence_um`).
Summary summarise(const machines::Drives& d, const RunOptions& opt, const std::vector<ServoSample>& run,
                  double prominence_um = 3.0);

/// Times where `v` changes sign between samples (linear interpolation);
/// zeros at the ends (start and stop) are not reversals.
std::vector<double> reversal_times(const std::vector<double>& t, const std::vector<double>& v);

/// Every local maximum of y with topographic prominence > min_prominence.
std::vector<Peak> prominent_peaks(const std::vector<double>& t, const std::vector<double>& y, double min_prominence);

/// Root search (bracketing, then bisection to 1e-4 um or a 1e-9 V bracket)
/// for the rotary Coulomb friction that makes the largest true tip contour
/// error `target_um`. ok: within 1e-2 um, or the bracket closed on a jump
/// of peak(friction) (encoder quantisation); peak_um says what was reached.
struct TuneResult {
  double rotary_coulomb_V = 0;
  double peak_um = 0;
  int iterations = 0;
  bool ok = false;
};
TuneResult tune_rotary_friction(const machines::Drives& d, RunOptions opt, double target_um,
                                std::vector<ServoSample>& scratch);

}  // namespace pivot::servo

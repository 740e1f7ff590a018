#pragma once
// Local structure in residuals along swept factors (issue 13 §3): an error
// confined to a small range of one axis (a bump no model family describes)
// hardly moves the overall RMS or chi-square, but it leaves residuals that
// agree in sign, and a cluster of large residuals, along that axis. Two tests
// per factor, on per-pose residual vectors r_i (3-D) ordered by the factor:
//
// * runs test (Wald-Wolfowitz) on the signs of r_i - mean, per axis: too few
//   runs means neighbours agree; one-sided normal approximation,
//   Bonferroni over the three axes;
// * sliding-window scan: for every window of w consecutive poses (w = 2.5, 5,
//   10, 20 % of the poses, at least 5) S = sum_axes (sum_window (r - mean))^2
//   / (w var) (the chi-square, 3 dof, of its mean residual) + max(0,
//   sum_window e)^2 / w, e the standardised |r - mean|^2 (a local rise of
//   the scatter, whatever its direction); the statistic is the largest S over
//   windows and widths. Its multiple-comparison
//   correction is a permutation test: the residual vectors are shuffled among
//   the poses (one shuffle serves every factor), the same maxima recomputed;
//   p = (1 + #{max* >= max}) / (1 + B). The per-factor p corrects over the
//   windows and widths of that factor; the family p uses the maximum over all
//   factors, so it also corrects over the factors.
//
// Pure computation (no I/O); deterministic for a given seed.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace pivot::calib {

struct LocalFactor {
  std::string name;
  std::vector<double> value;  ///< per pose (same length as the residuals)
};

struct LocalScanResult {
  std::string name;
  int n = 0;
  double runs_z = 0;  ///< most negative runs z over the three axes
  double runs_p = 1;  ///< its one-sided p, Bonferroni x 3
  double scan_chi2 = 0;
  double scan_p = 1;                                         ///< permutation p over this factor's windows and widths
  double lo = 0, hi = 0;                                     ///< factor range of the window with the largest S
  int window_n = 0;                                          ///< poses in it
  Eigen::Vector3d window_mean_um = Eigen::Vector3d::Zero();  ///< its mean residual minus the overall mean
};

struct LocalScanReport {
  std::vector<LocalScanResult> factors;
  int permutations = 0;
  double family_p = 1;       ///< permutation p of the largest S over every factor
  int worst = -1;            ///< factor with the largest S
  double runs_family_p = 1;  ///< smallest runs_p x number of factors (Bonferroni), capped at 1
  /// Flagged when family_p or runs_family_p is below alpha.
  bool flagged = false;
};

struct LocalScanOptions {
  int permutations = 999;
  std::uint64_t seed = 1;
  double alpha = 0.01;
  std::vector<double> window_fractions = {0.025, 0.05, 0.10, 0.20};
  int min_window = 5;
};

/// The two tests above for every factor; fewer than 20 poses gives an
/// unflagged, empty report.
LocalScanReport local_scan(const std::vector<LocalFactor>& factors, const std::vector<Eigen::Vector3d>& residual_mm,
                           const LocalScanOptions& options = {});

}  // namespace pivot::calib

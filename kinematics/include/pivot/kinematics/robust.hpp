#pragma once
// Robust losses for the one least-squares solver (least_squares.hpp): the
// observation weights of iteratively reweighted least squares (IRLS). A
// problem minimises sum w_i r_i^2 with kin::lsq::solve, each weight
// recomputed from its standardized residual u = r / scale (scale: a robust
// sigma, e.g. 1.4826 x the median absolute residual) until the weights
// settle (calibration/calibrate.cpp, pivot calibrate --robust).

#include <cmath>

namespace pivot::kin::lsq {

/// The weight of an observation of standardized residual u:
///   Huber:  w = 1 for |u| <= k, else k / |u|  (linear loss beyond k)
///   Tukey:  w = (1 - (u/k)^2)^2 for |u| < k, else 0  (biweight: rejects)
enum class RobustLoss { None, Huber, Tukey };
/// The tuning constants of 95 % efficiency at the normal distribution
/// (Huber 1981; Holland & Welsch 1977), in units of the standardized residual.
inline constexpr double kHuberK = 1.345, kTukeyK = 4.685;

inline double robust_weight(RobustLoss loss, double u, double k) {
  const double a = std::abs(u);
  switch (loss) {
    case RobustLoss::None:
      return 1.0;
    case RobustLoss::Huber:
      return a <= k ? 1.0 : k / a;
    case RobustLoss::Tukey: {
      if (a >= k) return 0.0;
      const double t = 1.0 - (a / k) * (a / k);
      return t * t;
    }
  }
  return 1.0;
}

}  // namespace pivot::kin::lsq

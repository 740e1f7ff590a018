#pragma once
// Least-squares fits for probing and rotary-axis error maps. Pure math on
// Eigen, no I/O; numeric trouble is reported by `ok` / std::optional, never by
// an exception. Units: mm and rad. Every point set is in one frame chosen by
// the caller (usually the machine or table frame); the results are in it.

#include <optional>
#include <vector>

#include <Eigen/Core>

namespace pivot::probe {

/// Free-radius sphere through touched points.
struct SphereFit {
  bool ok = false;                                   // false: < 4 points, coplanar or degenerate
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // mm, frame of the points
  double radius_mm = 0.0;
  double rms_mm = 0.0;  // rms of the geometric residuals |p - centre| - radius
  int iterations = 0;   // Gauss-Newton iterations used
};

/// Sphere fit: algebraic (linear) solution, then geometric Gauss-Newton
/// refinement minimising sum (|p_i - c| - r)^2. Needs >= 4 points not all in
/// one plane (ok = false otherwise).
SphereFit fit_sphere(const std::vector<Eigen::Vector3d>& pts);

/// Circle in a plane.
struct CircleFit {
  bool ok = false;  // false: < 3 points, collinear after projection, or degenerate
  /// Centre (mm), in the plane normal to `normal` through the points' mean.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit normal used
  double radius_mm = 0.0;
  double rms_mm = 0.0;  // rms radial residual in the plane
  int iterations = 0;
};

/// LSE eccentric circle (the seed's Table 6 radius) of `pts` projected into
/// the plane normal to `normal` (any length > 0; e.g. the moving axis'
/// direction): algebraic (Kasa) fit, then geometric Gauss-Newton refinement.
/// Works for a partial arc (a half circle from a B sweep -90..+90).
/// Throws std::invalid_argument for a zero `normal`.
CircleFit fit_circle(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& normal);

/// One estimated location error.
struct Estimated {
  double value_mm = 0.0;
  /// Standard uncertainty from the residual, sqrt(sigma^2 [(A^T A)^+]_jj),
  /// sigma^2 = RSS / (3N - rank); nullopt when there are no degrees of
  /// freedom left.
  std::optional<double> std_uncertainty_mm;
};

/// Positional location errors of a BC table (SCIENCE.md section 1), mm.
/// Each is nullopt when this map cannot identify it (e.g. a pure C sweep at
/// B = 0 does not see δx0b, δz0b; a B sweep at C = 0 does not see δx0c, δy0c;
/// a C sweep at B = 90 deg sees ΔB only as a constant, absorbed by `offset`).
struct LocationEstimate {
  bool ok = false;  // false: no points (or non-finite input)
  std::optional<Estimated> dx0b, dz0b, dx0c, dy0c;
  /// The free constant k (machine frame, mm): tool-length / setup errors;
  /// the minimum-norm value when not unique.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  double residual_rms_mm = 0.0;  // rms over all 3N components
  int rank = 0;                  // numeric rank of the 3N x 7 design matrix
  int dof = 0;                   // 3N - rank
};

/// Linear least squares for the error vectors e_i (machine frame, mm; probed
/// true minus believed position of a table point) measured at (b_i, c_i)
/// (rad) with the model of SCIENCE.md section 1
///   e = (I - Ry(b)) ΔB + Ry(b) (I - Rz(c)) ΔC + k,
/// ΔB = (δx0b, 0, δz0b), ΔC = (δx0c, δy0c, 0) (true - believed pivot), k a
/// free constant vector. Ry(b): rotation about +Y by b, right-handed
/// ([cos b, 0, sin b; 0, 1, 0; -sin b, 0, cos b]); Rz(c): about +Z by c,
/// right-handed ([cos c, -sin c, 0; sin c, cos c, 0; 0, 0, 1]) — the table
/// senses +1 of the shipped machines. Identifiability: columns scaled to unit
/// norm, singular values below 1e-9 of the largest count as null; a parameter
/// is identifiable when its unit vector is orthogonal (to 1e-6) to that null
/// space. Throws std::invalid_argument when the three sizes differ.
LocationEstimate estimate_bc_location(const std::vector<double>& b_rad, const std::vector<double>& c_rad,
                                      const std::vector<Eigen::Vector3d>& e);

/// The seed's Figure 4 metric: |e_i - mean(e)| for each i (mm; same frame as
/// e, the value is frame-independent). Empty for empty input.
std::vector<double> distance_from_mean(const std::vector<Eigen::Vector3d>& e);

/// The rotations used above (rad), exposed for callers and tests.
Eigen::Matrix3d rot_y(double b_rad);
Eigen::Matrix3d rot_z(double c_rad);

}  // namespace pivot::probe

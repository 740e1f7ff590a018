#include "pivot/interp/twp.hpp"

#include "pivot/kinematics/euler.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace pivot::interp::twp {
namespace {

Eigen::Matrix3d rot(int axis, double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::Unit(axis)).toRotationMatrix(); }

}  // namespace

Eigen::Matrix3d euler_zxz(double i, double j, double k) { return kin::euler_zxz_matrix(i, j, k); }

bool roll_pitch_yaw(int order, double i, double j, double k, Eigen::Matrix3d& R, std::string& error) {
  if (order != 123 && order != 132 && order != 213 && order != 231 && order != 312 && order != 321) {
    // Built in a local and swapped in: GCC 12 warns (-Wrestrict, a false
    // positive) on assigning a literal to a possibly non-empty string here.
    std::string msg("Q");
    msg += std::to_string(order);
    msg += " is not a rotation order (123 132 213 231 312 321)";
    error.swap(msg);
    return false;
  }
  const int a0 = order / 100 - 1, a1 = order / 10 % 10 - 1, a2 = order % 10 - 1;
  // I about the first named axis, then J about the second, then K about the
  // third, all about the fixed axes: later rotations multiply from the left.
  R = rot(a2, k) * rot(a1, j) * rot(a0, i);
  return true;
}

bool three_points(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2, const Eigen::Vector3d& p3,
                  double min_distance_mm, Eigen::Matrix3d& R, std::string& error) {
  if ((p2 - p1).norm() < min_distance_mm || (p3 - p1).norm() < min_distance_mm || (p3 - p2).norm() < min_distance_mm) {
    error = "G68.2 P2: two of the three points are closer than " + std::to_string(min_distance_mm) + " mm";
    return false;
  }
  Eigen::Vector3d x = (p2 - p1).normalized();
  Eigen::Vector3d z = x.cross(p3 - p1);
  if (z.norm() < 1e-6 * (p3 - p1).norm()) {
    error = "G68.2 P2: the three points are collinear";
    return false;
  }
  z.normalize();
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return true;
}

bool two_vectors(const Eigen::Vector3d& x_dir, const Eigen::Vector3d& z_dir, Eigen::Matrix3d& R, std::string& error) {
  if (x_dir.norm() < 1e-12 || z_dir.norm() < 1e-12) {
    error = "G68.2 P3: a direction vector is zero";
    return false;
  }
  Eigen::Vector3d x = x_dir.normalized(), z = z_dir.normalized();
  const double angle = std::acos(std::clamp(x.dot(z), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  if (angle < 85.0 || angle > 95.0) {
    error = "G68.2 P3: the X and Z vectors are " + std::to_string(angle) + " deg apart (85..95 allowed)";
    return false;
  }
  Eigen::Vector3d y = z.cross(x).normalized();
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  return true;
}

bool from_tool_axis(const Eigen::Vector3d& tool_axis, int vertical_axis, int reference_axis, double parallel_tol_rad,
                    Eigen::Matrix3d& R, std::string& error) {
  int p = vertical_axis == 0 ? reference_axis : vertical_axis;
  if (p < 1 || p > 3) {
    error = "G68.3: No. 12321 / No. 19697 must name X, Y or Z (1..3)";
    return false;
  }
  if (tool_axis.norm() < 1e-12) {
    error = "G68.3: the tool axis is zero";
    return false;
  }
  const Eigen::Vector3d z = tool_axis.normalized();
  const Eigen::Vector3d P = Eigen::Vector3d::Unit(p - 1);
  Eigen::Vector3d x = P.cross(z);
  if (std::asin(std::min(1.0, x.norm())) < parallel_tol_rad || x.norm() < 1e-12) {
    // Zc (nearly) along P: take the workpiece axis after P (X for Z) projected
    // normal to Zc, so the frame stays defined and continuous.
    Eigen::Vector3d a = Eigen::Vector3d::Unit(p % 3);
    x = a - z * z.dot(a);
  }
  x.normalize();
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return true;
}

}  // namespace pivot::interp::twp

#include "pivot/kinematics/euler.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace pivot::kin {

Eigen::Matrix3d euler_zxz_matrix(double a, double b, double c) {
  return (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(b, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(c, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

Eigen::Vector3d euler_zxz_angles(const Eigen::Matrix3d& R) {
  const double czz = std::clamp(R(2, 2), -1.0, 1.0);
  const double s = std::hypot(R(0, 2), R(1, 2));  // sin b >= 0
  if (s < 1e-12) {
    // b = 0: R = Rz(a + c); b = pi: R = Rz(a - c) Rx(pi). Take a = 0 and give
    // c the whole rotation phi = atan2(Ryx, Rxx).
    const double phi = std::atan2(R(1, 0), R(0, 0));
    return czz > 0 ? Eigen::Vector3d(0.0, 0.0, phi) : Eigen::Vector3d(0.0, std::numbers::pi, -phi);
  }
  const double b = std::atan2(s, czz);  // = acos(Rzz), better conditioned near 0 and pi
  const double a = std::atan2(R(0, 2), -R(1, 2));
  const double c = std::atan2(R(2, 0), R(2, 1));
  return Eigen::Vector3d(a, b, c);
}

}  // namespace pivot::kin

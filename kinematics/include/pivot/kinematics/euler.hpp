#pragma once
// Euler angles Z-X-Z (rotating axes), the convention of Fanuc's G68.2 I J K
// and of the CL "euler" records: R = Rz(a) * Rx(b) * Rz(c). Angles in rad.
// One definition for the interpreter and the post-processor.

#include <Eigen/Core>

namespace pivot::kin {

/// R = Rz(a) * Rx(b) * Rz(c): the columns are the rotated frame's X, Y, Z
/// axes expressed in the fixed frame.
Eigen::Matrix3d euler_zxz_matrix(double a, double b, double c);
inline Eigen::Matrix3d euler_zxz_matrix(const Eigen::Vector3d& abc) { return euler_zxz_matrix(abc(0), abc(1), abc(2)); }

/// The inverse for a rotation matrix R: (a, b, c) with b in [0, pi] and
/// a, c in (-pi, pi]. At the singular b = 0 (R = Rz(a + c)) and b = pi
/// (R = Rz(a - c) Rx(pi)) it returns a = 0 and puts the whole turn in c.
/// euler_zxz_matrix(euler_zxz_angles(R)) == R for every rotation R.
Eigen::Vector3d euler_zxz_angles(const Eigen::Matrix3d& R);

}  // namespace pivot::kin

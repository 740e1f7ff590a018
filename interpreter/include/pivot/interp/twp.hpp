#pragma once
// Tilted working plane math (G68.2 / G68.3 / G68.4): feature-frame
// orientations from the different definitions Fanuc accepts. Pure functions
// on Eigen; angles in rad; frames are right-handed rotation matrices whose
// columns are the feature X, Y, Z axes expressed in the workpiece frame.

#include <Eigen/Core>
#include <string>

namespace pivot::interp::twp {

/// G68.2 X Y Z I J K: Euler angles about the rotating axes, Z-X-Z:
/// R = Rz(i) * Rx(j) * Rz(k).
Eigen::Matrix3d euler_zxz(double i, double j, double k);

/// G68.2 P1 Q<order> I J K: roll-pitch-yaw, `order` one of 123, 132, 213,
/// 231, 312, 321 naming the axes (1 = X, 2 = Y, 3 = Z) in the order the
/// rotations I, J, K are applied about the fixed (workpiece) axes: for 123,
/// R = Rz(k) * Ry(j) * Rx(i). Returns false (and a message) for another order.
bool roll_pitch_yaw(int order, double i, double j, double k, Eigen::Matrix3d& R, std::string& error);

/// G68.2 P2: three points. p1 -> p2 is +X, p3 lies on the +Y side; the
/// origin is p1. False if two points coincide or are closer than
/// `min_distance_mm`, or the points are collinear.
bool three_points(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2, const Eigen::Vector3d& p3,
                  double min_distance_mm, Eigen::Matrix3d& R, std::string& error);

/// G68.2 P3: two vectors, the feature X direction and the Z direction; the
/// angle between them must be 85..95 deg; X is then made exactly normal to Z
/// (Y = Z x X, X = Y x Z).
bool two_vectors(const Eigen::Vector3d& x_dir, const Eigen::Vector3d& z_dir, Eigen::Matrix3d& R, std::string& error);

/// G68.3: Zc = the current tool axis; Xc normal to the plane of Zc and the
/// vertical axis P (No. 12321: 1 +X, 2 +Y, 3 +Z; 0 = the reference tool
/// axis No. 19697, same numbering); Yc = Zc x Xc. When Zc is within
/// `parallel_tol_rad` (No. 12322) of P, X is taken as the workpiece +X
/// projected normal to Zc (documented substitute for Fanuc's fixed table).
bool from_tool_axis(const Eigen::Vector3d& tool_axis, int vertical_axis, int reference_axis, double parallel_tol_rad,
                    Eigen::Matrix3d& R, std::string& error);

}  // namespace pivot::interp::twp

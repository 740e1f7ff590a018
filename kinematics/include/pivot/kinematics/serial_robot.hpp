#pragma once
// A six-revolute serial robot (ABB IRB 120 class) for laser-tracker
// calibration: classic (distal) Denavit-Hartenberg links with the Hayati
// extra rotation beta about the link's y axis (needed where two consecutive
// joint axes are parallel, J2 || J3: there the DH d / alpha errors alone
// cannot describe a small tilt), a tracker-to-base registration and up to
// three reflectors (SMRs) fixed in the flange frame.
//
//   T_tracker_flange(q) = T_tracker_base * prod_i A_i(q_i)
//   A_i = Rz(q_i + theta_offset_i + dtheta_i) Tz(d_i + dd_i) Tx(a_i + da_i)
//         Rx(alpha_i + dalpha_i) Ry(dbeta_i)
//   T_tracker_base = Trans(tx, ty, tz) Rz(rz) Ry(ry) Rx(rx)
//   p_tracker(reflector k) = T_tracker_flange(q) * tool_k      [mm]
//
// All parameters live in one flat vector (RobotParams, layout below) so the
// calibration can free any subset; everything is templated on the scalar
// like the rest of kinematics/ (double, or an autodiff type). Units: mm,
// rad. No I/O, no allocation.

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <string>

namespace pivot::kin {

inline constexpr int kRobotJoints = 6;
inline constexpr int kRobotReflectors = 3;

/// Nominal distal DH link (what the controller believes).
struct DhLink {
  double d_mm = 0.0;
  double a_mm = 0.0;
  double alpha_rad = 0.0;
  double theta_offset_rad = 0.0;  ///< joint reading 0 -> DH theta = offset
};

/// Nominal robot: six links (base frame = DH frame 0: z along J1, up).
struct SerialRobot {
  std::string name;
  std::array<DhLink, kRobotJoints> links{};
  /// Gravity direction in the base frame (unit; default -z).
  Eigen::Vector3d gravity_base{0.0, 0.0, -1.0};
};

/// Flat parameter layout.
namespace robot_param {
inline constexpr int kBase = 0;  ///< tx, ty, tz [mm], rx, ry, rz [rad]
inline constexpr int kLink = 6;  ///< per joint: dtheta, dd, da, dalpha, dbeta
inline constexpr int kPerLink = 5;
inline constexpr int kTool = kLink + kPerLink * kRobotJoints;  ///< 36: reflector k x y z [mm], flange frame
inline constexpr int kCount = kTool + 3 * kRobotReflectors;    ///< 45 geometric parameters
inline constexpr int link(int joint0, int which) { return kLink + kPerLink * joint0 + which; }
inline constexpr int tool(int k, int axis) { return kTool + 3 * k + axis; }
enum LinkParam { kDTheta = 0, kDd = 1, kDa = 2, kDAlpha = 3, kDBeta = 4 };
}  // namespace robot_param

template <class S>
using RobotParams = Eigen::Matrix<S, robot_param::kCount, 1>;

/// Name of parameter i ("base.tx", "J2.dtheta", "tool2.y"; joints and tools 1-based).
std::string robot_param_name(int i);
/// True for parameters in rad (else mm).
bool robot_param_is_angle(int i);

/// T_tracker_base from the first six parameters.
template <class S>
Eigen::Transform<S, 3, Eigen::Isometry> robot_base(const RobotParams<S>& p) {
  using std::cos;
  using std::sin;
  using V3 = Eigen::Matrix<S, 3, 1>;
  Eigen::Transform<S, 3, Eigen::Isometry> T = Eigen::Transform<S, 3, Eigen::Isometry>::Identity();
  T.translation() = V3(p(0), p(1), p(2));
  T.linear() = (Eigen::AngleAxis<S>(p(5), V3::UnitZ()) * Eigen::AngleAxis<S>(p(4), V3::UnitY()) *
                Eigen::AngleAxis<S>(p(3), V3::UnitX()))
                   .toRotationMatrix();
  return T;
}

/// Link transform A_i for joint i (0-based) at joint angle q [rad].
template <class S>
Eigen::Transform<S, 3, Eigen::Isometry> robot_link(const SerialRobot& r, const RobotParams<S>& p, int i, const S& q) {
  using std::cos;
  using std::sin;
  namespace rp = robot_param;
  const DhLink& L = r.links[static_cast<size_t>(i)];
  const S th = q + S(L.theta_offset_rad) + p(rp::link(i, rp::kDTheta));
  const S d = S(L.d_mm) + p(rp::link(i, rp::kDd));
  const S a = S(L.a_mm) + p(rp::link(i, rp::kDa));
  const S al = S(L.alpha_rad) + p(rp::link(i, rp::kDAlpha));
  const S be = p(rp::link(i, rp::kDBeta));
  const S ct = cos(th), st = sin(th), ca = cos(al), sa = sin(al), cb = cos(be), sb = sin(be);
  // Rz(th) Tz(d) Tx(a) Rx(al) Ry(be), multiplied out.
  Eigen::Matrix<S, 3, 3> Rza;  // Rz(th) Rx(al)
  Rza << ct, -st * ca, st * sa, st, ct * ca, -ct * sa, S(0), sa, ca;
  Eigen::Matrix<S, 3, 3> Ry;
  Ry << cb, S(0), sb, S(0), S(1), S(0), -sb, S(0), cb;
  Eigen::Transform<S, 3, Eigen::Isometry> A = Eigen::Transform<S, 3, Eigen::Isometry>::Identity();
  A.linear() = Rza * Ry;
  A.translation() << a * ct, a * st, d;
  return A;
}

/// T_tracker_flange at joints q [rad] (q: any 6-vector-like with operator()).
template <class S, class Q>
Eigen::Transform<S, 3, Eigen::Isometry> robot_flange(const SerialRobot& r, const RobotParams<S>& p, const Q& q) {
  Eigen::Transform<S, 3, Eigen::Isometry> T = robot_base(p);
  for (int i = 0; i < kRobotJoints; ++i) T = T * robot_link(r, p, i, S(q(i)));
  return T;
}

/// Position of reflector k (0-based) in the tracker frame [mm].
template <class S, class Q>
Eigen::Matrix<S, 3, 1> robot_reflector(const SerialRobot& r, const RobotParams<S>& p, const Q& q, int k) {
  namespace rp = robot_param;
  const Eigen::Matrix<S, 3, 1> t(p(rp::tool(k, 0)), p(rp::tool(k, 1)), p(rp::tool(k, 2)));
  return robot_flange(r, p, q) * t;
}

/// Analytic derivative of a point fixed in the flange frame (reflector k at
/// tool offset t_k) with respect to the 45 parameters, at joints q [rad]:
/// `J` (3 x 45) = d p_tracker / d params [mm per mm or per rad]; `dq`
/// (3 x 6) = d p_tracker / d q_i [mm/rad] (equal to the J_i.dtheta columns:
/// a joint reading and its offset error enter the chain as one sum). Only
/// reflector k's three tool columns are non-zero. Returns p_tracker [mm].
/// Closed form from the chain's world frames (each parameter is a small
/// translation along, or rotation about, a known world axis), checked against
/// central differences of robot_reflector in tests/robot/serial_robot_test.cpp.
Eigen::Vector3d robot_reflector_jacobian(const SerialRobot& r, const RobotParams<double>& p,
                                         const Eigen::Matrix<double, 6, 1>& q_rad, int k,
                                         Eigen::Matrix<double, 3, robot_param::kCount>& J,
                                         Eigen::Matrix<double, 3, kRobotJoints>& dq);

/// The same for several reflectors at one pose (the chain is walked once):
/// J[k] and dq[k] for every k with want[k]; returns false when none is wanted.
struct RobotPointJacobians {
  std::array<Eigen::Vector3d, kRobotReflectors> p{};
  std::array<Eigen::Matrix<double, 3, robot_param::kCount>, kRobotReflectors> J{};
  std::array<Eigen::Matrix<double, 3, kRobotJoints>, kRobotReflectors> dq{};
};
void robot_reflector_jacobians(const SerialRobot& r, const RobotParams<double>& p,
                               const Eigen::Matrix<double, 6, 1>& q_rad, const std::array<bool, kRobotReflectors>& want,
                               RobotPointJacobians& out);

/// Joint frames at q (frames 0..6 in the base frame, nominal geometry, no
/// registration): origin o_i and z axis z_i of DH frame i. Joint i+1 turns
/// about z_i through o_i.
struct RobotFrames {
  std::array<Eigen::Vector3d, kRobotJoints + 1> origin{};
  std::array<Eigen::Vector3d, kRobotJoints + 1> z{};
};
RobotFrames robot_frames(const SerialRobot& r, const Eigen::Matrix<double, 6, 1>& q_rad);

/// Gravity torque about joint i (0-based) of a unit weight at point `at`
/// (base frame, mm): z_i-1 . ((at - o_i-1) x g)  [mm, i.e. N mm per N].
double gravity_lever_mm(const SerialRobot& r, const RobotFrames& f, int joint0, const Eigen::Vector3d& at);

}  // namespace pivot::kin

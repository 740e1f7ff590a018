#include "pivot/kinematics/serial_robot.hpp"

namespace pivot::kin {

std::string robot_param_name(int i) {
  namespace rp = robot_param;
  static const char* kBaseNames[6] = {"base.tx", "base.ty", "base.tz", "base.rx", "base.ry", "base.rz"};
  static const char* kLinkNames[rp::kPerLink] = {"dtheta", "dd", "da", "dalpha", "dbeta"};
  static const char* kAxis[3] = {"x", "y", "z"};
  if (i < 0 || i >= rp::kCount) return "?";
  if (i < rp::kLink) return kBaseNames[i];
  if (i < rp::kTool) {
    const int j = (i - rp::kLink) / rp::kPerLink, w = (i - rp::kLink) % rp::kPerLink;
    return "J" + std::to_string(j + 1) + "." + kLinkNames[w];
  }
  const int k = (i - rp::kTool) / 3, a = (i - rp::kTool) % 3;
  return "tool" + std::to_string(k + 1) + "." + kAxis[a];
}

bool robot_param_is_angle(int i) {
  namespace rp = robot_param;
  if (i >= 3 && i < 6) return true;
  if (i >= rp::kLink && i < rp::kTool) {
    const int w = (i - rp::kLink) % rp::kPerLink;
    return w == rp::kDTheta || w == rp::kDAlpha || w == rp::kDBeta;
  }
  return false;
}

RobotFrames robot_frames(const SerialRobot& r, const Eigen::Matrix<double, 6, 1>& q_rad) {
  RobotFrames f;
  const RobotParams<double> zero = RobotParams<double>::Zero();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  f.origin[0] = T.translation();
  f.z[0] = T.linear().col(2);
  for (int i = 0; i < kRobotJoints; ++i) {
    T = T * robot_link(r, zero, i, q_rad(i));
    f.origin[static_cast<size_t>(i + 1)] = T.translation();
    f.z[static_cast<size_t>(i + 1)] = T.linear().col(2);
  }
  return f;
}

double gravity_lever_mm(const SerialRobot& r, const RobotFrames& f, int joint0, const Eigen::Vector3d& at) {
  const size_t i = static_cast<size_t>(joint0);
  return f.z[i].dot((at - f.origin[i]).cross(r.gravity_base));
}

void robot_reflector_jacobians(const SerialRobot& r, const RobotParams<double>& p,
                               const Eigen::Matrix<double, 6, 1>& q_rad, const std::array<bool, kRobotReflectors>& want,
                               RobotPointJacobians& out) {
  namespace rp = robot_param;
  // World frames of the chain: F[0] = T_tracker_base, F[i+1] = F[i] A_i.
  std::array<Eigen::Isometry3d, kRobotJoints + 1> F;
  F[0] = robot_base(p);
  std::array<Eigen::Vector3d, kRobotJoints> x_after_rz;  // x axis of F[i] Rz(theta_i): the a / alpha direction
  for (int i = 0; i < kRobotJoints; ++i) {
    const size_t u = static_cast<size_t>(i);
    const DhLink& L = r.links[u];
    const double th = q_rad(i) + L.theta_offset_rad + p(rp::link(i, rp::kDTheta));
    x_after_rz[u] = F[u].linear() * Eigen::Vector3d(std::cos(th), std::sin(th), 0.0);
    F[u + 1] = F[u] * robot_link(r, p, i, q_rad(i));
  }
  const Eigen::Vector3d t_base = F[0].translation();
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(p(5), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(p(4), Eigen::Vector3d::UnitY()).toRotationMatrix();
  // R = Rz Ry Rx: d/drz about z, d/dry about Rz y, d/drx about Rz Ry x (all through the base origin).
  const Eigen::Vector3d ax_rx = Rz * Ry * Eigen::Vector3d::UnitX(), ax_ry = Rz * Eigen::Vector3d::UnitY(),
                        ax_rz = Eigen::Vector3d::UnitZ();
  const Eigen::Isometry3d& Tf = F[kRobotJoints];
  for (int k = 0; k < kRobotReflectors; ++k) {
    const size_t uk = static_cast<size_t>(k);
    if (!want[uk]) continue;
    const Eigen::Vector3d t(p(rp::tool(k, 0)), p(rp::tool(k, 1)), p(rp::tool(k, 2)));
    const Eigen::Vector3d pt = Tf * t;
    Eigen::Matrix<double, 3, rp::kCount>& J = out.J[uk];
    J.setZero();
    J.block<3, 3>(0, 0).setIdentity();
    J.col(3) = ax_rx.cross(pt - t_base);
    J.col(4) = ax_ry.cross(pt - t_base);
    J.col(5) = ax_rz.cross(pt - t_base);
    for (int i = 0; i < kRobotJoints; ++i) {
      const size_t u = static_cast<size_t>(i);
      const Eigen::Vector3d z = F[u].linear().col(2), o = F[u].translation();
      const Eigen::Vector3d o_next = F[u + 1].translation(), y_next = F[u + 1].linear().col(1);
      J.col(rp::link(i, rp::kDTheta)) = z.cross(pt - o);
      J.col(rp::link(i, rp::kDd)) = z;
      J.col(rp::link(i, rp::kDa)) = x_after_rz[u];
      J.col(rp::link(i, rp::kDAlpha)) = x_after_rz[u].cross(pt - o_next);
      // Ry(beta) is the link's last factor: its axis is the next frame's y, through its origin.
      J.col(rp::link(i, rp::kDBeta)) = y_next.cross(pt - o_next);
      out.dq[uk].col(i) = J.col(rp::link(i, rp::kDTheta));
    }
    J.block<3, 3>(0, rp::tool(k, 0)) = Tf.linear();
    out.p[uk] = pt;
  }
}

Eigen::Vector3d robot_reflector_jacobian(const SerialRobot& r, const RobotParams<double>& p,
                                         const Eigen::Matrix<double, 6, 1>& q_rad, int k,
                                         Eigen::Matrix<double, 3, robot_param::kCount>& J,
                                         Eigen::Matrix<double, 3, kRobotJoints>& dq) {
  std::array<bool, kRobotReflectors> want{};
  want[static_cast<size_t>(k)] = true;
  RobotPointJacobians out;
  robot_reflector_jacobians(r, p, q_rad, want, out);
  J = out.J[static_cast<size_t>(k)];
  dq = out.dq[static_cast<size_t>(k)];
  return out.p[static_cast<size_t>(k)];
}

}  // namespace pivot::kin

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

}  // namespace pivot::kin

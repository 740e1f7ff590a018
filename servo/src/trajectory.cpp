#include "pivot/servo/trajectory.hpp"

#include <algorithm>
#include <cmath>

namespace pivot::servo {

PathPoint HelixPath::at(double l) const {
  const double s = std::sin(l), c = std::cos(l);
  const double r5 = std::sqrt(5.0);
  PathPoint p;
  p.P = {15 * c + 5 * s, 15 * s - 5 * c, 15 * l};
  p.P_l = {-15 * s + 5 * c, 15 * c + 5 * s, 15};
  p.P_ll = {-15 * c - 5 * s, -15 * s + 5 * c, 0};
  p.O = Eigen::Vector3d(-c, 2, s) / r5;
  p.O_l = Eigen::Vector3d(s, 0, c) / r5;
  p.O_ll = Eigen::Vector3d(c, 0, -s) / r5;
  // a = -asin(u), u = sin l / sqrt 5
  const double u = s / r5, u_l = c / r5, u_ll = -s / r5;
  const double w = 1.0 - u * u;
  p.a = -std::asin(u);
  p.a_l = -u_l / std::sqrt(w);
  p.a_ll = -(u_ll * w + u * u_l * u_l) / (w * std::sqrt(w));
  // c = -atan(v), v = cos l / 2
  const double v = c / 2, v_l = -s / 2, v_ll = -c / 2;
  const double z = 1.0 + v * v;
  p.c = -std::atan(v);
  p.c_l = -v_l / z;
  p.c_ll = -(v_ll * z - 2.0 * v * v_l * v_l) / (z * z);
  return p;
}

double HelixPath::speed_l() const { return std::sqrt(475.0); }

FeedPlan::FeedPlan(double length_mm, double feed_mm_per_s, double accel_mm_per_s2, machines::FeedProfile profile,
                   double jerk_mm_per_s3)
    : length_(length_mm), v_(feed_mm_per_s), a_(accel_mm_per_s2), j_(jerk_mm_per_s3), profile_(profile) {
  // Accelerate + decelerate cover v * ta (each half of it).
  if (v_ * transition_time(v_) > length_) {
    double lo = 0.0, hi = v_;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (mid * transition_time(mid) > length_ ? hi : lo) = mid;
    }
    v_ = lo;
  }
  ta_ = transition_time(v_);
  tc_ = v_ > 0 ? std::max(0.0, (length_ - v_ * ta_) / v_) : 0.0;
}

double FeedPlan::transition_time(double v) const {
  if (profile_ == machines::FeedProfile::Cubic) return 1.5 * v / a_;
  if (v >= a_ * a_ / j_) return v / a_ + a_ / j_;  // trapezoid: 2 Tj + Tc with Tj = A/J
  return 2.0 * std::sqrt(v / j_);                  // triangle: peak sqrt(vJ) below A
}

FeedState FeedPlan::accel(double t) const {
  FeedState f;
  if (profile_ == machines::FeedProfile::Cubic) {
    const double tau = t / ta_;
    f.sd = v_ * (3 * tau * tau - 2 * tau * tau * tau);
    f.sdd = v_ / ta_ * (6 * tau - 6 * tau * tau);
    f.s = v_ * ta_ * (tau * tau * tau - 0.5 * tau * tau * tau * tau);
    return f;
  }
  double tj, ap;
  if (v_ >= a_ * a_ / j_) {
    tj = a_ / j_;
    ap = a_;
  } else {
    tj = std::sqrt(v_ / j_);
    ap = j_ * tj;
  }
  const double tcon = ta_ - 2 * tj;
  const double v1 = 0.5 * j_ * tj * tj, s1 = j_ * tj * tj * tj / 6.0;
  const double v2 = v1 + ap * tcon, s2 = s1 + v1 * tcon + 0.5 * ap * tcon * tcon;
  if (t <= tj) {
    f.sdd = j_ * t;
    f.sd = 0.5 * j_ * t * t;
    f.s = j_ * t * t * t / 6.0;
  } else if (t <= tj + tcon) {
    const double d = t - tj;
    f.sdd = ap;
    f.sd = v1 + ap * d;
    f.s = s1 + v1 * d + 0.5 * ap * d * d;
  } else {
    const double d = t - tj - tcon;
    f.sdd = ap - j_ * d;
    f.sd = v2 + ap * d - 0.5 * j_ * d * d;
    f.s = s2 + v2 * d + 0.5 * ap * d * d - j_ * d * d * d / 6.0;
  }
  return f;
}

FeedState FeedPlan::at(double t) const {
  if (t <= 0.0) return {};
  const double total = duration_s();
  if (t >= total) return {length_, 0.0, 0.0};
  if (t < ta_) return accel(t);
  if (t <= ta_ + tc_) return {0.5 * v_ * ta_ + v_ * (t - ta_), v_, 0.0};
  const FeedState m = accel(total - t);  // mirror of the acceleration
  return {length_ - m.s, m.sd, -m.sdd};
}

RefSample reference_at(const HelixPath& path, const FeedPlan& plan, const AcGeometry& g, double t) {
  const FeedState f = plan.at(t);
  const double k = path.speed_l();
  const double l = std::clamp(f.s / k, 0.0, path.l_end);
  const double ld = f.sd / k, ldd = f.sdd / k;  // |dP/dl| constant
  const PathPoint p = path.at(l);
  RefSample r;
  r.t = t;
  r.l = l;
  r.sd = f.sd;
  r.P = p.P;
  r.Pd = p.P_l * ld;
  r.Pdd = p.P_ll * ld * ld + p.P_l * ldd;
  r.O = p.O;
  const Eigen::Vector3d ac(p.a, p.a_l * ld, p.a_ll * ld * ld + p.a_l * ldd);
  const Eigen::Vector3d cc(p.c, p.c_l * ld, p.c_ll * ld * ld + p.c_l * ldd);
  r.ad = ac(1);
  r.cd = cc(1);
  const JointKinematics jk = joints_from_pose(g, r.P, r.Pd, r.Pdd, ac, cc);
  r.q = jk.q;
  r.qd = jk.qd;
  r.qdd = jk.qdd;
  return r;
}

std::vector<RefSample> sample_reference(const HelixPath& path, const FeedPlan& plan, const AcGeometry& g,
                                        double period_s) {
  const int n = static_cast<int>(std::ceil(plan.duration_s() / period_s - 1e-9)) + 1;
  std::vector<RefSample> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) out.push_back(reference_at(path, plan, g, k * period_s));
  return out;
}

double feed_within_axis_limits(const HelixPath& path, const AcGeometry& g, const machines::Drives& d) {
  double feed = d.feed_mm_per_s;
  const int n = 2000;
  for (int i = 0; i <= n; ++i) {
    const double l = path.l_end * i / n;
    const PathPoint p = path.at(l);
    const double k = path.speed_l();
    // joint velocity per unit path speed (ds/dt = 1 mm/s)
    const JointKinematics jk = joints_from_pose(g, p.P, p.P_l / k, Eigen::Vector3d::Zero(),
                                                Eigen::Vector3d(p.a, p.a_l / k, 0), Eigen::Vector3d(p.c, p.c_l / k, 0));
    for (int j = 0; j < 5 && j < static_cast<int>(d.axes.size()); ++j) {
      const double per = std::abs(jk.qd(j));
      if (per > 0) feed = std::min(feed, d.axes[static_cast<std::size_t>(j)].vmax / per);
    }
  }
  return feed;
}

}  // namespace pivot::servo

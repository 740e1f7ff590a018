#include "pivot/servo/drive.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace pivot::servo {
namespace {

// Closed form over dt with constant force w (no sign change assumed).
PlantState free_motion(const PlantState& s, double w, double dt, double m, double c) {
  PlantState o;
  if (c <= 0.0) {
    o.v = s.v + w / m * dt;
    o.q = s.q + s.v * dt + 0.5 * w / m * dt * dt;
    return o;
  }
  const double tau = m / c, vinf = w / c;
  const double e = std::exp(-dt / tau);
  o.v = vinf + (s.v - vinf) * e;
  o.q = s.q + vinf * dt + (s.v - vinf) * tau * (1.0 - e);
  return o;
}

// Time until the velocity reaches zero under force w, or +inf.
double time_to_zero(double v0, double w, double m, double c) {
  if (v0 == 0.0) return 0.0;
  if (c <= 0.0) {
    const double acc = w / m;
    if (acc * v0 >= 0.0) return INFINITY;
    return -v0 / acc;
  }
  const double vinf = w / c;
  if (vinf * v0 >= 0.0) return INFINITY;  // decays towards a same-sign velocity
  return (m / c) * std::log((v0 - vinf) / (-vinf));
}

// ZOH discretisation of [q; v]' = [0 1; 0 -c/m][q; v] + [0; 1/m] u.
void zoh(double m, double c, double T, Eigen::Matrix2d& A, Eigen::Vector2d& B) {
  if (c <= 0.0) {
    A << 1, T, 0, 1;
    B << T * T / (2 * m), T / m;
    return;
  }
  const double tau = m / c, e = std::exp(-T / tau);
  A << 1, tau * (1 - e), 0, e;
  B << (T - tau * (1 - e)) / c, (1 - e) / c;
}

// Of the leading n x n block: the fourth state (d_hat, the integral) does
// not act on the loop when its gain is 0; its eigenvalue 1 is then a
// constant (or an unused sum), not an instability.
double spectral_radius(const Eigen::Matrix4d& M, int n = 4) {
  const Eigen::MatrixXd B = M.topLeftCorner(n, n);
  Eigen::EigenSolver<Eigen::MatrixXd> es(B, false);
  double r = 0.0;
  for (int i = 0; i < n; ++i) r = std::max(r, std::abs(es.eigenvalues()(i)));
  return r;
}

}  // namespace

PlantState step_plant(const PlantState& s0, double u, double dt, double m, double c, double coulomb, double bias) {
  PlantState s = s0;
  double left = dt;
  const double drive = u - bias;
  for (int pass = 0; pass < 4 && left > 0.0; ++pass) {
    if (s.v == 0.0) {
      if (std::abs(drive) <= coulomb) return {s.q, 0.0};  // sticks for the rest of the step
      const double w = drive - std::copysign(coulomb, drive);
      return free_motion(s, w, left, m, c);  // leaves towards drive; cannot reverse under constant w
    }
    const double w = drive - std::copysign(coulomb, s.v);
    const double tz = time_to_zero(s.v, w, m, c);
    if (tz >= left) return free_motion(s, w, left, m, c);
    s = free_motion(s, w, tz, m, c);
    s.v = 0.0;
    left -= tz;
  }
  return s;
}

double smc_control(const machines::AxisDrive& a, double ks, double period, SmcState& st, double q_ref, double qd_ref,
                   double qdd_ref, double y) {
  if (!st.started) {
    st.y_prev = y;
    st.started = true;
  }
  const double v_hat = (y - st.y_prev) / period;
  st.y_prev = y;
  const double e = q_ref - y, ed = qd_ref - v_hat;
  const double S = a.wn * e + ed;
  st.d_hat += a.gamma * period * S;
  return a.m * (qdd_ref + a.wn * ed) + a.c * v_hat + ks * S + st.d_hat;
}

double ppi_control(const machines::AxisDrive& a, double period, PpiState& st, double q_ref, double qd_ref, double y) {
  if (!st.started) {
    st.y_prev = y;
    st.started = true;
  }
  const double v_hat = (y - st.y_prev) / period;
  st.y_prev = y;
  const double verr = qd_ref + a.kp * (q_ref - y) - v_hat;
  st.integral += verr * period;
  return a.kv * (verr + a.ki * st.integral) + a.c * qd_ref;
}

double smc_spectral_radius(const machines::AxisDrive& a, double ks, double T) {
  // State z = [q, v, y_prev, d_hat_prev]; reference 0, y = q.
  Eigen::Matrix2d A;
  Eigen::Vector2d B;
  zoh(a.m, a.c, T, A, B);
  // v_hat = (q - y_prev)/T; e = -q; ed = -v_hat; S = -wn q - v_hat
  // d_hat = d_hat_prev + gamma T S; u = m wn ed + c v_hat + ks S + d_hat
  Eigen::RowVector4d vhat(1 / T, 0, -1 / T, 0);
  Eigen::RowVector4d q(1, 0, 0, 0);
  Eigen::RowVector4d S = -a.wn * q - vhat;
  Eigen::RowVector4d dhat = Eigen::RowVector4d(0, 0, 0, 1) + a.gamma * T * S;
  Eigen::RowVector4d u = -a.m * a.wn * vhat + a.c * vhat + ks * S + dhat;
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  M.block<2, 2>(0, 0) = A;
  M.block<2, 4>(0, 0) += B * u;
  M.row(2) = q;
  M.row(3) = dhat;
  return spectral_radius(M, a.gamma == 0.0 ? 3 : 4);
}

double ppi_spectral_radius(const machines::AxisDrive& a, double T) {
  Eigen::Matrix2d A;
  Eigen::Vector2d B;
  zoh(a.m, a.c, T, A, B);
  // z = [q, v, y_prev, integral_prev]
  Eigen::RowVector4d vhat(1 / T, 0, -1 / T, 0);
  Eigen::RowVector4d verr = -a.kp * Eigen::RowVector4d(1, 0, 0, 0) - vhat;
  Eigen::RowVector4d integ = Eigen::RowVector4d(0, 0, 0, 1) + T * verr;
  Eigen::RowVector4d u = a.kv * (verr + a.ki * integ);
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  M.block<2, 2>(0, 0) = A;
  M.block<2, 4>(0, 0) += B * u;
  M.row(2) = Eigen::RowVector4d(1, 0, 0, 0);
  M.row(3) = integ;
  return spectral_radius(M, a.ki == 0.0 ? 3 : 4);
}

double used_ks(const machines::AxisDrive& a, const machines::Drives& d) {
  if (d.ks_policy == machines::KsPolicy::Printed) return a.ks;
  return std::min(a.ks, d.ks_clamp_ratio * a.m / d.period_s);
}

}  // namespace pivot::servo

namespace pivot::servo {
namespace {

double quantise(double x, double res) { return res > 0 ? std::round(x / res) * res : x; }

}  // namespace

DriveSet::DriveSet(const machines::Drives& d, const Vec5& q0, double rotary_coulomb_V, bool friction_feedforward)
    : d_(d), friction_ff_(friction_feedforward) {
  for (std::size_t i = 0; i < 5; ++i) {
    const machines::AxisDrive& a = d.axes[i];
    ks_[i] = used_ks(a, d);
    fc_[i] = (i >= 3 && rotary_coulomb_V >= 0) ? rotary_coulomb_V : a.coulomb_V;
    plant_[i].q = q0(static_cast<int>(i));
  }
  before_ = plant_;
}

Vec5 DriveSet::position() const {
  Vec5 q;
  for (int i = 0; i < 5; ++i) q(i) = plant_[static_cast<std::size_t>(i)].q;
  return q;
}

Vec5 DriveSet::step(const Vec5& q_ref, const Vec5& qd_ref, const Vec5& qdd_ref) {
  const double T = d_.period_s;
  before_ = plant_;
  for (int i = 0; i < 5; ++i) {
    const std::size_t iu = static_cast<std::size_t>(i);
    const machines::AxisDrive& a = d_.axes[iu];
    const double y = d_.encoder_quantisation ? quantise(plant_[iu].q, a.encoder) : plant_[iu].q;
    double u = d_.controller == machines::ServoController::Smc
                   ? smc_control(a, ks_[iu], T, smc_[iu], q_ref(i), qd_ref(i), qdd_ref(i), y)
                   : ppi_control(a, T, ppi_[iu], q_ref(i), qd_ref(i), y);
    if (friction_ff_ && qd_ref(i) != 0.0) u += std::copysign(fc_[iu], qd_ref(i)) + a.bias_V;
    u_(i) = u;
    plant_[iu] = step_plant(plant_[iu], u, T, a.m, a.c, fc_[iu], a.bias_V);
  }
  return u_;
}

Vec5 DriveSet::position_in_last_period(double dt) const {
  Vec5 q;
  for (int i = 0; i < 5; ++i) {
    const std::size_t iu = static_cast<std::size_t>(i);
    const machines::AxisDrive& a = d_.axes[iu];
    q(i) = dt <= 0.0 ? before_[iu].q : step_plant(before_[iu], u_(i), dt, a.m, a.c, fc_[iu], a.bias_V).q;
  }
  return q;
}

}  // namespace pivot::servo

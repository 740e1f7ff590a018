#pragma once
// One feed drive: the rigid-body plant m q'' + c q' = u - d (seed eq. 12,
// Table 1) with Coulomb friction and a constant bias in d, integrated
// exactly under zero-order hold (sticking at zero velocity included), and
// its digital controllers sampled at T: the sliding-mode controller of the
// paper (Table 2; Altintas, Erkorkmaz & Zhu's adaptive SMC) and a P-PI
// cascade with velocity feed-forward. Plus the sampled-loop stability
// check of a gain set (the linear loop: plant ZOH + controller, friction
// off), as a spectral radius.

#include <Eigen/Core>
#include <array>

#include "pivot/machines/drives.hpp"

namespace pivot::servo {

struct PlantState {
  double q = 0.0;  // mm or rad
  double v = 0.0;  // mm/s or rad/s
};

/// Advance the plant by `dt` with the control voltage `u` held constant,
/// exactly: between velocity zero crossings the motion is the closed form
/// of m v' + c v = u - bias - Fc sign(v); at a crossing the drive sticks
/// while |u - bias| <= Fc, otherwise it leaves in the direction of u - bias.
/// m > 0, c >= 0, Fc >= 0.
PlantState step_plant(const PlantState& s, double u, double dt, double m, double c, double coulomb, double bias);

/// Sliding-mode controller of one axis, surface S = wn e + e' with
/// e = q_ref - q_meas, e' = qd_ref - v_hat (v_hat by backward difference of
/// the measured position), adaptive disturbance estimate d_hat += gamma T S:
///   u = m (qdd_ref + wn e') + c v_hat + ks S + d_hat.
struct SmcState {
  double y_prev = 0.0;
  double d_hat = 0.0;
  bool started = false;
};
double smc_control(const machines::AxisDrive& a, double ks, double period, SmcState& st, double q_ref, double qd_ref,
                   double qdd_ref, double y);

/// P-PI cascade with velocity feed-forward: v_cmd = qd_ref + kp e,
/// u = kv (v_cmd - v_hat) + kv ki integral(v_cmd - v_hat) + c qd_ref.
struct PpiState {
  double y_prev = 0.0;
  double integral = 0.0;
  bool started = false;
};
double ppi_control(const machines::AxisDrive& a, double period, PpiState& st, double q_ref, double qd_ref, double y);

/// Spectral radius of the sampled closed loop (plant exact ZOH, controller
/// as above, friction and quantisation off). < 1: stable.
double smc_spectral_radius(const machines::AxisDrive& a, double ks, double period);
double ppi_spectral_radius(const machines::AxisDrive& a, double period);

/// The ks the simulation uses under `policy`: the printed one, or
/// min(ks, ratio * m / T) (clamp).
double used_ks(const machines::AxisDrive& a, const machines::Drives& d);

using Vec5 = Eigen::Matrix<double, 5, 1>;  // as sencer_ac.hpp

/// The five drives X Y Z A C with their controllers, one servo period at a
/// time: what every servo run (the experiment, an NC program, `pivot run
/// --servo`) advances. Encoder quantisation (Drives::encoder_quantisation)
/// acts on the measured position only.
class DriveSet {
 public:
  /// Drives at rest at `q0`; `rotary_coulomb_V` >= 0 overrides the rotary
  /// axes' Coulomb friction; `friction_feedforward` adds Fc sign(qd_ref).
  DriveSet(const machines::Drives& d, const Vec5& q0, double rotary_coulomb_V, bool friction_feedforward);
  /// Actual positions now (true, not quantised).
  Vec5 position() const;
  /// One period T: the control voltages for the reference (q_ref, qd_ref,
  /// qdd_ref) and the measured positions, then the plant advanced by T
  /// under zero-order hold. Returns the voltages held over the period.
  Vec5 step(const Vec5& q_ref, const Vec5& qd_ref, const Vec5& qdd_ref);
  /// Actual positions `dt` (0..T) into the period of the last step: the
  /// exact ZOH motion from the state before it with its voltages.
  Vec5 position_in_last_period(double dt) const;
  /// The Coulomb friction in use on axis i (V).
  double coulomb(int i) const { return fc_[static_cast<std::size_t>(i)]; }

 private:
  const machines::Drives& d_;
  bool friction_ff_ = false;
  std::array<double, 5> ks_{}, fc_{};
  std::array<PlantState, 5> plant_{}, before_{};
  std::array<SmcState, 5> smc_{};
  std::array<PpiState, 5> ppi_{};
  Vec5 u_ = Vec5::Zero();
};

}  // namespace pivot::servo

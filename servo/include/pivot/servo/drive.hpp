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

}  // namespace pivot::servo

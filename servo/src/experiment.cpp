#include "pivot/servo/experiment.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "pivot/servo/drive.hpp"

namespace pivot::servo {
namespace {

constexpr double kUmPerMm = 1000.0;
constexpr double kUradPerRad = 1e6;

}  // namespace

std::vector<AxisStability> check_stability(const machines::Drives& d) {
  std::vector<AxisStability> out;
  for (const machines::AxisDrive& a : d.axes) {
    AxisStability s;
    s.axis = a.axis;
    if (d.controller == machines::ServoController::Smc) {
      s.printed_ks = a.ks;
      s.used_ks = used_ks(a, d);
      s.printed_rho = smc_spectral_radius(a, a.ks, d.period_s);
      s.used_rho = smc_spectral_radius(a, s.used_ks, d.period_s);
    } else {
      s.printed_rho = s.used_rho = ppi_spectral_radius(a, d.period_s);
    }
    s.printed_stable = s.printed_rho < 1.0;
    s.used_stable = s.used_rho < 1.0;
    out.push_back(s);
  }
  return out;
}

double guarded_delay(const RefSample& ref, const Eigen::Vector3d& tip, const RunOptions& opt) {
  if (opt.td_min_speed_mm_s > 0.0 && !(ref.Pd.norm() >= opt.td_min_speed_mm_s)) return 0.0;
  const double td = tangential_delay(ref, tip);
  return opt.td_max_s > 0.0 ? std::clamp(td, -opt.td_max_s, opt.td_max_s) : td;
}

void run_experiment(const machines::Drives& d, const RunOptions& opt, std::vector<ServoSample>& out) {
  const HelixReference ref(d, opt.geometry);
  run_reference(d, opt, ref, out);
}

void run_reference(const machines::Drives& d, const RunOptions& opt, const Reference& ref,
                   std::vector<ServoSample>& out) {
  const double T = d.period_s;
  const double duration = ref.duration_s();
  const int n = static_cast<int>(std::ceil(duration / T - 1e-9)) + 1;
  out.resize(static_cast<std::size_t>(n));
  const bool differenced = ref.differenced_feedforward();

  RefSample prev = ref.at(0.0), next = ref.at(0.0);
  DriveSet drives(d, prev.q, opt.rotary_coulomb_V, opt.friction_feedforward);

  Vec5 correction = Vec5::Zero();  // cross-coupled contour correction of the joint reference
  for (int k = 0; k < n; ++k) {
    ServoSample& s = out[static_cast<std::size_t>(k)];
    s.ref = next;  // the reference at t_k
    next = ref.at((k + 1) * T);
    if (differenced) {
      differenced_feedforward(s.ref, prev.q, next.q, T);
      prev = s.ref;
    }
    const RefSample& r = s.ref;
    s.q = drives.position();

    // Analysis of the actual pose at t_k (what a real-time estimator sees).
    s.tip = tip_from_drives(opt.geometry, s.q);
    const ClosestPoint cp = ref.closest_tip(s.tip, r.l);
    s.true_um = cp.distance_mm * kUmPerMm;
    s.interior = cp.interior;
    EstimateInput in{&r, s.tip, Eigen::Vector2d(s.q(3), s.q(4))};
    const double td = guarded_delay(r, s.tip, opt);
    const RefSample sh = ref.at(std::clamp(r.t - td, 0.0, duration));
    s.est = estimate(in, sh, opt.printed_normal);
    s.est.t_d = td;  // the delay used (guarded)
    s.true_orient = ref.orientation_error(in.ac, r.l);

    if (opt.contour_gain != 0.0) {
      Eigen::Matrix<double, 5, 1> x = Eigen::Matrix<double, 5, 1>::Zero();
      x.head<3>() = s.est.compensated_vec;
      correction = opt.contour_gain * pose_jacobian(opt.geometry, s.q).partialPivLu().solve(x);
    }
    s.u = drives.step(r.q + correction, r.qd, r.qdd);
  }
}

void differenced_feedforward(RefSample& r, const Vec5& q_prev, const Vec5& q_next, double T) {
  r.qd = (q_next - q_prev) / (2.0 * T);
  r.qdd = (q_next - 2.0 * r.q + q_prev) / (T * T);
  r.ad = r.qd(3);
  r.cd = r.qd(4);
}

std::vector<double> reversal_times(const std::vector<double>& t, const std::vector<double>& v) {
  std::vector<double> out;
  int last = -1;  // index of the last non-zero sample
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (v[i] == 0.0) continue;
    if (last >= 0 && (v[i] > 0) != (v[static_cast<std::size_t>(last)] > 0)) {
      const double v0 = v[static_cast<std::size_t>(last)], v1 = v[i];
      const double t0 = t[static_cast<std::size_t>(last)], t1 = t[i];
      out.push_back(t0 + (t1 - t0) * v0 / (v0 - v1));
    }
    last = static_cast<int>(i);
  }
  return out;
}

std::vector<Peak> prominent_peaks(const std::vector<double>& t, const std::vector<double>& y, double min_prom) {
  std::vector<Peak> out;
  const std::size_t n = y.size();
  for (std::size_t i = 0; i < n; ++i) {
    const bool left_ok = i == 0 || y[i] > y[i - 1];
    // plateaus: the first sample of a flat top counts
    std::size_t j = i;
    while (j + 1 < n && y[j + 1] == y[i]) ++j;
    const bool right_ok = j + 1 == n || y[j + 1] < y[i];
    if (!(left_ok && right_ok) || n < 2) continue;
    double lmin = y[i], rmin = y[i];
    std::size_t k = i;
    while (k > 0 && y[k - 1] <= y[i]) lmin = std::min(lmin, y[--k]);
    if (k == 0) lmin = std::min(lmin, y[0]);
    k = j;
    while (k + 1 < n && y[k + 1] <= y[i]) rmin = std::min(rmin, y[++k]);
    const double prom = y[i] - std::max(lmin, rmin);
    if (prom > min_prom) out.push_back({t[i], y[i]});
  }
  return out;
}

Summary summarise(const machines::Drives& d, const RunOptions& opt, const std::vector<ServoSample>& run,
                  double prominence_um) {
  Summary s;
  s.samples = static_cast<int>(run.size());
  std::vector<double> t(run.size()), y(run.size()), va(run.size()), vc(run.size());
  double sb = 0, ss = 0, sc = 0, sq = 0;
  int moving = 0;
  for (std::size_t k = 0; k < run.size(); ++k) {
    const ServoSample& x = run[k];
    t[k] = x.ref.t;
    y[k] = x.true_um;
    va[k] = x.ref.ad;
    vc[k] = x.ref.cd;
    s.peak_um = std::max(s.peak_um, x.true_um);
    s.feed_mm_per_s = std::max(s.feed_mm_per_s, x.ref.sd);  // the cruise feed reached
    sq += x.true_um * x.true_um;
    // "over the motion": the reference is moving and the tip's foot point is
    // inside the path (at the end the tip still lags behind the end point).
    if (!(x.ref.sd > 0.0) || !x.interior) continue;
    ++moving;
    const double eb = std::abs(x.est.basic * kUmPerMm - x.true_um);
    const double es = std::abs(x.est.shifted * kUmPerMm - x.true_um);
    const double ec = std::abs(x.est.compensated * kUmPerMm - x.true_um);
    sb += eb;
    ss += es;
    sc += ec;
    s.basic.max_abs_err_um = std::max(s.basic.max_abs_err_um, eb);
    s.shifted.max_abs_err_um = std::max(s.shifted.max_abs_err_um, es);
    s.compensated.max_abs_err_um = std::max(s.compensated.max_abs_err_um, ec);
    const Eigen::Vector2d dev = (x.est.orient - x.true_orient) * kUradPerRad;
    const Eigen::Vector2d devm = (x.est.orient_metric - x.true_orient) * kUradPerRad;
    s.max_dev_a_urad = std::max(s.max_dev_a_urad, std::abs(dev(0)));
    s.max_dev_c_urad = std::max(s.max_dev_c_urad, std::abs(dev(1)));
    s.max_dev_metric_a_urad = std::max(s.max_dev_metric_a_urad, std::abs(devm(0)));
    s.max_dev_metric_c_urad = std::max(s.max_dev_metric_c_urad, std::abs(devm(1)));
  }
  if (moving > 0) {
    s.basic.mean_abs_err_um = sb / moving;
    s.shifted.mean_abs_err_um = ss / moving;
    s.compensated.mean_abs_err_um = sc / moving;
  }
  s.rms_um = run.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(run.size()));
  s.peaks = prominent_peaks(t, y, prominence_um);
  s.a_reversals_s = reversal_times(t, va);
  s.c_reversals_s = reversal_times(t, vc);
  s.linear_friction_V = d.axes.empty() ? 0.0 : d.axes[0].coulomb_V;
  s.rotary_friction_V =
      opt.rotary_coulomb_V >= 0 ? opt.rotary_coulomb_V : (d.axes.size() > 3 ? d.axes[3].coulomb_V : 0.0);
  s.stable = check_stability(d);
  s.duration_s = run.empty() ? 0.0 : run.back().ref.t;
  return s;
}

TuneResult tune_rotary_friction(const machines::Drives& d, RunOptions opt, double target_um,
                                std::vector<ServoSample>& scratch) {
  auto peak = [&](double fc) {
    opt.rotary_coulomb_V = fc;
    run_experiment(d, opt, scratch);
    double p = 0;
    for (const ServoSample& s : scratch) p = std::max(p, s.true_um);
    return p;
  };
  TuneResult r;
  double lo = 0.0, hi = 0.05;
  double plo = peak(lo), phi = peak(hi);
  r.iterations = 2;
  if (plo > target_um) {  // even without rotary friction the peak is above the target
    r.rotary_coulomb_V = 0.0;
    r.peak_um = plo;
    return r;
  }
  while (phi < target_um && hi < 100.0) {
    lo = hi;
    plo = phi;
    hi *= 2.0;
    phi = peak(hi);
    ++r.iterations;
  }
  if (phi < target_um) {
    r.rotary_coulomb_V = hi;
    r.peak_um = phi;
    return r;
  }
  // Bisection on a bracket [lo, hi] with peak(lo) < target <= peak(hi).
  for (int i = 0; i < 60 && hi - lo > 1e-12; ++i) {
    const double mid = 0.5 * (lo + hi);
    const double pm = peak(mid);
    ++r.iterations;
    (pm < target_um ? lo : hi) = mid;
    (pm < target_um ? plo : phi) = pm;
    if (std::abs(pm - target_um) < 1e-4) {
      lo = hi = mid;
      plo = phi = pm;
      break;
    }
  }
  // With encoder quantisation the peak is not continuous in the friction:
  // the bracket then closes on a jump; report the side nearer the target.
  const bool converged = hi - lo <= 1e-9;
  r.rotary_coulomb_V = std::abs(plo - target_um) < std::abs(phi - target_um) ? lo : hi;
  r.peak_um = peak(r.rotary_coulomb_V);
  ++r.iterations;
  r.ok = std::abs(r.peak_um - target_um) < 1e-2 || converged;
  return r;
}

}  // namespace pivot::servo

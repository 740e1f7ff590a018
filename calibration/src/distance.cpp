// Distance-based calibration of the hybrid machine: synthesis, the paper's
// iterated least squares (and an LM variant) through kin::lsq,
// identifiability from the Jacobian, the undeclared-effect loop, a
// Monte-Carlo of repeated trials and the hole-pattern test piece.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "pivot/calibration/distance.hpp"
#include "pivot/kinematics/least_squares.hpp"

namespace pivot::calib {

namespace lsq = pivot::kin::lsq;

/// Lever that turns an angular sigma into a tool-point motion for the weak
/// test: O_M to the tool tip at home (150 + 150 mm).
constexpr double kWeakLever_mm = 300.0;
using hyb::HybridModel;
using hyb::Params;

// ------------------------------------------------------------ random numbers
GaussianSource::GaussianSource(std::uint64_t seed) : rng_(seed) {}

double GaussianSource::uniform() { return static_cast<double>(rng_() >> 11) * (1.0 / 9007199254740992.0); }

double GaussianSource::gaussian() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2.0 * M_PI * u2);
  has_spare_ = true;
  return r * std::cos(2.0 * M_PI * u2);
}

std::uint64_t GaussianSource::below(std::uint64_t n) {
  // Rejection of the top partial block keeps the draw unbiased.
  const std::uint64_t limit = (~std::uint64_t{0}) - (~std::uint64_t{0}) % n;
  std::uint64_t v = rng_();
  while (v >= limit) v = rng_();
  return v % n;
}

// ------------------------------------------------------------ synthesis
bool synthesize_aacmm(const HybridModel& truth, const AacmmPlan& plan, AacmmData& out, std::string& error,
                      const HybridModel* design_model, DesignSummary* design) {
  out = AacmmData{};
  const long long all = static_cast<long long>(plan.poses) * (plan.poses - 1) / 2;
  if (plan.poses < 2 || plan.distances < 1 || plan.distances > all) {
    error = "plan: need poses >= 2 and 1 <= distances <= poses (poses - 1) / 2 = " + std::to_string(all);
    return false;
  }
  if (!(plan.accuracy_mm >= 0.0)) {
    error = "plan: accuracy_mm must be >= 0";
    return false;
  }
  GaussianSource rng(plan.seed);
  // The arm's unknown placement: a uniform random rotation (normalised
  // Gaussian quaternion) and a translation within +-1 m.
  Eigen::Quaterniond qa(rng.gaussian(), rng.gaussian(), rng.gaussian(), rng.gaussian());
  qa.normalize();
  const Eigen::Matrix3d R_arm = qa.toRotationMatrix();
  const Eigen::Vector3d t_arm((rng.uniform() - 0.5) * 2000.0, (rng.uniform() - 0.5) * 2000.0,
                              (rng.uniform() - 0.5) * 2000.0);
  const double sigma = plan.accuracy_mm / std::sqrt(3.0);
  const double d2r = M_PI / 180.0;
  const bool optimal = plan.design != AacmmPlan::Design::Random;
  if (optimal && plan.candidates < plan.poses) {
    error = "plan: candidates (" + std::to_string(plan.candidates) + ") must be >= poses (" +
            std::to_string(plan.poses) + ")";
    return false;
  }
  const int draw = optimal ? plan.candidates : plan.poses;
  int attempts = 0;
  while (static_cast<int>(out.poses.size()) < draw) {
    if (++attempts > 200 * draw) {
      error = "plan: could not draw " + std::to_string(draw) + " poses inside the workspace";
      return false;
    }
    hyb::HybridJoints q;
    q << plan.leg_min_mm + rng.uniform() * (plan.leg_max_mm - plan.leg_min_mm),
        plan.leg_min_mm + rng.uniform() * (plan.leg_max_mm - plan.leg_min_mm),
        plan.leg_min_mm + rng.uniform() * (plan.leg_max_mm - plan.leg_min_mm),
        (plan.a_min_deg + rng.uniform() * (plan.a_max_deg - plan.a_min_deg)) * d2r,
        (plan.c_min_deg + rng.uniform() * (plan.c_max_deg - plan.c_min_deg)) * d2r;
    // Readings as the file stores them (6 decimals mm, 9 decimals deg).
    for (int k = 0; k < 3; ++k) q(k) = std::round(q(k) * 1e6) / 1e6;
    for (int k = 3; k < 5; ++k) q(k) = std::round(q(k) / d2r * 1e9) / 1e9 * d2r;
    const hyb::HybridFk f = hyb::forward(truth, q);
    if (f.status != hyb::HybridStatus::Ok) continue;
    AacmmPose p;
    p.q = q;
    const Eigen::Vector3d noise(rng.gaussian(), rng.gaussian(), rng.gaussian());
    p.point_mm = R_arm.transpose() * (f.tip - t_arm) + sigma * noise;
    out.poses.push_back(p);
  }
  if (optimal) {
    std::vector<hyb::HybridJoints> cand;
    cand.reserve(out.poses.size());
    for (const AacmmPose& p : out.poses) cand.push_back(p.q);
    DesignSummary summary;
    const HybridModel& dm = design_model ? *design_model : truth;
    const std::vector<int> chosen = plan.design == AacmmPlan::Design::EOptimal
                                        ? e_optimal_poses(dm, cand, plan.poses, summary)
                                        : d_optimal_poses(dm, cand, plan.poses, summary);
    if (chosen.empty()) {
      error = "plan: the optimal selection failed (a candidate pose does not close on the design model)";
      return false;
    }
    std::vector<AacmmPose> kept;
    kept.reserve(chosen.size());
    for (int i : chosen) kept.push_back(out.poses[static_cast<std::size_t>(i)]);
    out.poses = std::move(kept);
    if (design) *design = summary;
  }
  std::vector<std::pair<int, int>> pairs = all_pairs(plan.poses);
  if (plan.distances < static_cast<int>(pairs.size())) {
    // Partial Fisher-Yates: the first `distances` of a random permutation.
    for (int k = 0; k < plan.distances; ++k) {
      const std::uint64_t j = static_cast<std::uint64_t>(k) + rng.below(pairs.size() - static_cast<std::size_t>(k));
      std::swap(pairs[static_cast<std::size_t>(k)], pairs[j]);
    }
    pairs.resize(static_cast<std::size_t>(plan.distances));
    std::sort(pairs.begin(), pairs.end());
  }
  out.pairs = std::move(pairs);
  return true;
}

// ------------------------------------------------------------ distances
bool model_distances(const HybridModel& m, const AacmmData& data, std::vector<hyb::Passive>& seeds,
                     Eigen::VectorXd& d) {
  const std::size_t n = data.poses.size();
  if (seeds.size() != n) seeds.assign(n, m.home_passive);
  std::vector<Eigen::Vector3d> tips(n);
  bool ok = true;
  for (std::size_t i = 0; i < n; ++i) {
    hyb::HybridFk f = hyb::forward_unchecked(m, data.poses[i].q, seeds[i]);
    if (f.status != hyb::HybridStatus::Ok) f = hyb::forward_unchecked(m, data.poses[i].q, m.home_passive);
    if (f.status != hyb::HybridStatus::Ok) {
      ok = false;
      tips[i].setConstant(std::nan(""));
      continue;
    }
    seeds[i] = f.passive;
    tips[i] = f.tip;
  }
  d.resize(static_cast<Eigen::Index>(data.pairs.size()));
  for (std::size_t k = 0; k < data.pairs.size(); ++k)
    d(static_cast<Eigen::Index>(k)) =
        (tips[static_cast<std::size_t>(data.pairs[k].first)] - tips[static_cast<std::size_t>(data.pairs[k].second)])
            .norm();
  return ok;
}

Eigen::VectorXd measured_distances(const AacmmData& data) {
  Eigen::VectorXd d(static_cast<Eigen::Index>(data.pairs.size()));
  for (std::size_t k = 0; k < data.pairs.size(); ++k)
    d(static_cast<Eigen::Index>(k)) = (data.poses[static_cast<std::size_t>(data.pairs[k].first)].point_mm -
                                       data.poses[static_cast<std::size_t>(data.pairs[k].second)].point_mm)
                                          .norm();
  return d;
}

Eigen::MatrixXd distance_jacobian(const HybridModel& m, const AacmmData& data, const std::vector<int>& cols,
                                  double step) {
  std::vector<hyb::Passive> seeds;
  Eigen::VectorXd d0, dp, dm;
  model_distances(m, data, seeds, d0);
  Eigen::MatrixXd J(d0.size(), static_cast<Eigen::Index>(cols.size()));
  for (std::size_t c = 0; c < cols.size(); ++c) {
    HybridModel mp = m, mm = m;
    const double h = step;
    mp.p(cols[c]) += h;
    mm.p(cols[c]) -= h;
    std::vector<hyb::Passive> sp = seeds, sm = seeds;
    model_distances(mp, data, sp, dp);
    model_distances(mm, data, sm, dm);
    J.col(static_cast<Eigen::Index>(c)) = (dp - dm) / (2.0 * h);
  }
  return J;
}

namespace {

// Residual of the fit: model - measured distances for deviations x of the
// parameters `cols` (internal units) added to the nominal.
struct DistanceProblem {
  const HybridModel& nominal;
  const AacmmData& data;
  const Eigen::VectorXd& measured;
  const std::vector<int>& cols;
  mutable std::vector<hyb::Passive> seeds;
  int num_residuals() const { return static_cast<int>(measured.size()); }
  HybridModel model(const Eigen::VectorXd& x) const {
    HybridModel m = nominal;
    for (std::size_t c = 0; c < cols.size(); ++c) m.p(cols[c]) += x(static_cast<Eigen::Index>(c));
    return m;
  }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    Eigen::VectorXd d;
    if (!model_distances(model(x), data, seeds, d)) return false;
    r = d - measured;
    return true;
  }
};

double rms_um(const Eigen::VectorXd& r) {
  return r.size() ? std::sqrt(r.squaredNorm() / static_cast<double>(r.size())) * 1000.0 : 0.0;
}

Params to_file_units(const Params& internal_dev) {
  Params out;
  for (int i = 0; i < hyb::kParams; ++i) out(i) = internal_dev(i) / hyb::unit_factor(i);
  return out;
}

std::string name(int i) { return std::string(hyb::kParamNames[static_cast<std::size_t>(i)]); }

std::string num(double v, int decimals = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// Fits the deviations of `cols` from x (updated); appends iterations.
lsq::Summary fit(const HybridModel& nominal, const AacmmData& data, const Eigen::VectorXd& measured,
                 const std::vector<int>& cols, const DistanceOptions& opt, Eigen::VectorXd& x,
                 std::vector<DistanceIteration>* iterations, std::string& termination) {
  DistanceProblem prob{nominal, data, measured, cols, {}};
  lsq::Options o;
  o.differences = lsq::Differences::Forward;  // the paper's eq. (3)
  o.difference_step = opt.difference_step;
  o.function_tolerance = 1e-10;
  o.parameter_tolerance = 1e-10;
  o.linear_solver = lsq::LinearSolver::Svd;
  o.rank_tolerance = 1e-10;
  auto record = [&](int it, double rms, double step) {
    if (!iterations) return;
    DistanceIteration d;
    d.iteration = it;
    d.rms_um = rms;
    d.step_norm = step;
    Params dev = Params::Zero();
    for (std::size_t c = 0; c < cols.size(); ++c) dev(cols[c]) = x(static_cast<Eigen::Index>(c));
    d.deviation = to_file_units(dev);
    iterations->push_back(d);
  };
  Eigen::VectorXd r;
  if (!prob.residual(x, r)) {
    termination = "not_evaluable";
    return {};
  }
  const double m = static_cast<double>(r.size());
  record(0, rms_um(r), 0.0);
  lsq::Summary total;
  total.initial_cost = 0.5 * r.squaredNorm();
  total.final_cost = total.initial_cost;
  total.termination = lsq::Termination::MaxIterations;
  if (opt.method == DistanceMethod::GaussNewton) {
    // E_P = (J^T J)^-1 J^T E_r, one undamped step at a time (so that each
    // iteration's parameters can be tabulated like the paper's Table 3).
    o.method = lsq::Method::GaussNewton;
    o.max_iterations = 1;
    for (int it = 1; it <= opt.max_iterations; ++it) {
      const double before = total.final_cost;
      const Eigen::VectorXd x_before = x;
      const lsq::Summary s = lsq::solve(prob, x, o);
      total.residual_evaluations += s.residual_evaluations;
      if (s.iterations == 0) {
        x = x_before;
        total.termination = lsq::Termination::Converged;
        break;
      }
      total.iterations = it;
      total.final_cost = s.final_cost;
      const double step = (x - x_before).norm();
      record(it, std::sqrt(2.0 * s.final_cost / m) * 1000.0, step);
      if (std::abs(before - s.final_cost) <= 1e-9 * before || step <= 1e-12) {
        total.termination = lsq::Termination::Converged;
        break;
      }
    }
  } else {
    o.method = lsq::Method::LevenbergMarquardt;
    o.max_iterations = opt.max_iterations;
    o.on_iteration = [&](const lsq::Iteration& it) {
      if (!iterations) return;
      DistanceIteration d;
      d.iteration = it.iteration;
      d.rms_um = std::sqrt(2.0 * it.cost / m) * 1000.0;
      d.step_norm = it.step_norm;
      iterations->push_back(d);
    };
    total = lsq::solve(prob, x, o);
  }
  termination = lsq::termination_name(total.termination);
  return total;
}

}  // namespace

bool identify_distances(const HybridModel& nominal, const AacmmData& data_in, const DistanceOptions& opt,
                        DistanceReport& rep, std::vector<Diagnostic>& diags) {
  rep = DistanceReport{};
  AacmmData data = data_in;
  if (data.pairs.empty()) data.pairs = all_pairs(static_cast<int>(data.poses.size()));
  const std::size_t before = diags.size();
  for (std::size_t i = 0; i < data.poses.size(); ++i) {
    const hyb::HybridFk f = hyb::forward_unchecked(nominal, data.poses[i].q, nominal.home_passive);
    if (f.status != hyb::HybridStatus::Ok) {
      Diagnostic d;
      d.where = SourceLocation{data.file, data.poses[i].line, 1};
      d.message = "pose " + std::to_string(i) + ": the closure of the tripod does not converge on the nominal model (" +
                  "residual " + num(f.closure_residual_mm, 6) + " mm): not a pose of this machine";
      diags.push_back(d);
    }
  }
  if (diags.size() != before) return false;
  const Eigen::Index m = static_cast<Eigen::Index>(data.pairs.size());
  rep.poses = static_cast<int>(data.poses.size());
  rep.distances = static_cast<int>(m);
  rep.noise_floor_um = opt.accuracy_mm * std::sqrt(2.0 / 3.0) * 1000.0;
  const Eigen::VectorXd measured = measured_distances(data);

  // 1. Identifiability of the 26 from the Jacobian at the nominal model:
  // unit-norm columns, greedy Gram-Schmidt in the paper's order.
  std::vector<int> all(hyb::kPaperParams);
  std::iota(all.begin(), all.end(), 0);
  const Eigen::MatrixXd J26 = distance_jacobian(nominal, data, all, 1e-4);
  Eigen::MatrixXd Jn = J26;
  for (Eigen::Index c = 0; c < Jn.cols(); ++c) {
    const double nc = Jn.col(c).norm();
    if (nc > 0) Jn.col(c) /= nc;
  }
  rep.singular_values = Eigen::JacobiSVD<Eigen::MatrixXd>(Jn).singularValues();
  std::vector<int> kept;
  Eigen::MatrixXd Q(m, 0);
  for (int c = 0; c < hyb::kPaperParams; ++c) {
    Eigen::VectorXd v = Jn.col(c);
    if (J26.col(c).norm() <= 1e-12) {
      rep.not_identifiable.push_back(
          NotIdentifiable{{}, "redundant: it does not move any tool point (zero Jacobian column)", c});
      continue;
    }
    if (Q.cols() > 0) {
      v -= Q * (Q.transpose() * v);
      v -= Q * (Q.transpose() * v);
    }
    if (v.norm() > opt.rank_tolerance) {
      kept.push_back(c);
      Q.conservativeResize(m, Q.cols() + 1);
      Q.col(Q.cols() - 1) = v / v.norm();
      continue;
    }
    // Express the column by the kept ones: the null vector names the partners.
    Eigen::MatrixXd K(m, static_cast<Eigen::Index>(kept.size()));
    for (std::size_t k = 0; k < kept.size(); ++k) K.col(static_cast<Eigen::Index>(k)) = Jn.col(kept[k]);
    const Eigen::VectorXd coef = K.colPivHouseholderQr().solve(Eigen::VectorXd(Jn.col(c)));
    std::vector<std::pair<double, int>> partners;
    for (std::size_t k = 0; k < kept.size(); ++k)
      if (std::abs(coef(static_cast<Eigen::Index>(k))) > 0.05)
        partners.emplace_back(coef(static_cast<Eigen::Index>(k)), kept[k]);
    std::sort(partners.begin(), partners.end(),
              [](const auto& a, const auto& b) { return std::abs(a.first) > std::abs(b.first); });
    std::string reason = "tied: its tool-point motion is reproduced exactly (residual " + num(v.norm(), 9) + ") by ";
    if (partners.size() == 1 && std::abs(std::abs(partners[0].first) - 1.0) < 1e-3) {
      reason = std::string(partners[0].first > 0 ? "redundant with " : "redundant against ") +
               name(partners[0].second) + ": the same motion of every tool point (unit-scaled columns equal up to " +
               num(v.norm(), 9) + "); only their combination is observable";
    } else {
      for (std::size_t k = 0; k < partners.size(); ++k)
        reason += (k ? " + " : "") + num(partners[k].first, 3) + " " + name(partners[k].second);
      reason += " (unit-scaled columns); it is fixed at nominal and they absorb it";
    }
    rep.not_identifiable.push_back(NotIdentifiable{{}, reason, c});
  }

  // 2. Fit the identifiable ones.
  std::vector<int> cols = kept;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(cols.size()));
  {
    std::vector<hyb::Passive> seeds;
    Eigen::VectorXd d0;
    model_distances(nominal, data, seeds, d0);
    rep.residual_before_um = (d0 - measured) * 1000.0;
    rep.rms_before_um = rms_um(d0 - measured);
  }
  fit(nominal, data, measured, cols, opt, x, &rep.iterations, rep.termination);
  auto residual_at = [&](const std::vector<int>& cs, const Eigen::VectorXd& xs) {
    DistanceProblem prob{nominal, data, measured, cs, {}};
    Eigen::VectorXd r;
    prob.residual(xs, r);
    return r;
  };
  Eigen::VectorXd r = residual_at(cols, x);
  rep.rms_23_um = rms_um(r);

  // 3. The undeclared-effect loop: an effect enters when the residual's
  // projection on its (unexplained) column lowers BIC by > bic_threshold.
  if (opt.effect_loop) {
    std::vector<int> pool = opt.candidate_effects;
    // The noise lives in the 3N point coordinates, not in the m (> 3N)
    // correlated distances: BIC counts the independent observations.
    const double m_eff = std::min<double>(static_cast<double>(m), 3.0 * static_cast<double>(data.poses.size()));
    while (!pool.empty()) {
      HybridModel cur = nominal;
      for (std::size_t c = 0; c < cols.size(); ++c) cur.p(cols[c]) += x(static_cast<Eigen::Index>(c));
      const Eigen::MatrixXd Jf = distance_jacobian(cur, data, cols, 1e-4);
      const Eigen::MatrixXd Je = distance_jacobian(cur, data, pool, 1e-4);
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Jf);
      const Eigen::MatrixXd Qf = qr.householderQ() * Eigen::MatrixXd::Identity(m, Jf.cols());
      const double ssr = r.squaredNorm();
      double best_bic = 0.0, best_corr = 0.0;
      int best = -1;
      for (Eigen::Index k = 0; k < Je.cols(); ++k) {
        Eigen::VectorXd c = Je.col(k);
        c -= Qf * (Qf.transpose() * c);
        const double cn = c.norm();
        if (cn <= 1e-9 * std::max(1.0, Je.col(k).norm())) continue;
        const double proj = r.dot(c) / cn;
        const double ssr_new = std::max(ssr - proj * proj, 1e-300);
        const double dbic = m_eff * std::log(ssr_new / ssr) + std::log(m_eff);
        if (dbic < best_bic) {
          best_bic = dbic;
          best = static_cast<int>(k);
          best_corr = proj / std::sqrt(ssr);
        }
      }
      if (best < 0 || best_bic > -opt.bic_threshold) break;
      EffectStep st;
      st.index = pool[static_cast<std::size_t>(best)];
      st.rms_before_um = rms_um(r);
      st.delta_bic = best_bic;
      st.correlation = best_corr;
      cols.push_back(st.index);
      x.conservativeResize(x.size() + 1);
      x(x.size() - 1) = 0.0;
      std::string term;
      fit(nominal, data, measured, cols, opt, x, nullptr, term);
      r = residual_at(cols, x);
      st.rms_after_um = rms_um(r);
      rep.effects.push_back(st);
      pool.erase(pool.begin() + best);
    }
  }
  rep.identified = cols;
  rep.rms_after_um = rms_um(r);
  rep.residual_after_um = r * 1000.0;
  rep.unexplained = rep.rms_after_um > opt.unexplained_factor * rep.noise_floor_um;

  // 4. Statistics at the solution.
  HybridModel fin = nominal;
  for (std::size_t c = 0; c < cols.size(); ++c) fin.p(cols[c]) += x(static_cast<Eigen::Index>(c));
  rep.identified_params = fin.p;
  const Eigen::MatrixXd J = distance_jacobian(fin, data, cols, 1e-4);
  const Eigen::Index n = J.cols();
  Eigen::VectorXd norms(n);
  Eigen::MatrixXd Js = J;
  for (Eigen::Index c = 0; c < n; ++c) {
    norms(c) = J.col(c).norm();
    Js.col(c) /= norms(c);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  rep.condition_number = sv(n - 1) > 0 ? sv(0) / sv(n - 1) : INFINITY;
  Eigen::VectorXd inv_s2 = sv.array().square().inverse();
  const Eigen::MatrixXd Ns_inv = svd.matrixV() * inv_s2.asDiagonal() * svd.matrixV().transpose();
  // Distances that share a pose share its point error, so the residuals are
  // correlated: Sigma = sigma_c^2 B B^T with B (m x 3N) holding +-u_k (the
  // unit pair directions). Sandwich covariance (J^T J)^-1 J^T Sigma J
  // (J^T J)^-1; sigma_c^2 from E[SSR] = sigma_c^2 trace((I - H) B B^T).
  const Eigen::Index np = static_cast<Eigen::Index>(data.poses.size());
  Eigen::MatrixXd JtB = Eigen::MatrixXd::Zero(n, 3 * np);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qrJ(Js);
  const Eigen::MatrixXd Qj = qrJ.householderQ() * Eigen::MatrixXd::Identity(m, n);
  Eigen::MatrixXd QtB = Eigen::MatrixXd::Zero(n, 3 * np);
  for (Eigen::Index k = 0; k < m; ++k) {
    const auto [i, j] = data.pairs[static_cast<std::size_t>(k)];
    const Eigen::Vector3d dv =
        data.poses[static_cast<std::size_t>(i)].point_mm - data.poses[static_cast<std::size_t>(j)].point_mm;
    const Eigen::Vector3d u = dv / std::max(dv.norm(), 1e-300);
    const Eigen::MatrixXd js = Js.row(k).transpose() * u.transpose();
    const Eigen::MatrixXd qs = Qj.row(k).transpose() * u.transpose();
    JtB.middleCols(3 * i, 3) += js;
    JtB.middleCols(3 * j, 3) -= js;
    QtB.middleCols(3 * i, 3) += qs;
    QtB.middleCols(3 * j, 3) -= qs;
  }
  const double denom = std::max(1.0, 2.0 * static_cast<double>(m) - QtB.squaredNorm());
  const double sc2 = r.squaredNorm() / denom;
  rep.point_sigma_mm = std::sqrt(sc2);
  const Eigen::MatrixXd Ainv = Ns_inv * JtB;
  const Eigen::MatrixXd cov = sc2 * norms.cwiseInverse().asDiagonal() * (Ainv * Ainv.transpose()) *
                              norms.cwiseInverse().asDiagonal();  // internal units
  rep.correlation.resize(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) rep.correlation(i, j) = cov(i, j) / std::sqrt(cov(i, i) * cov(j, j));

  const Params dev_file = to_file_units(fin.p - nominal.p);
  for (int i = 0; i < hyb::kPaperParams; ++i) {
    ParameterResult pr;
    pr.index = i;
    pr.value = dev_file(i);
    rep.parameters.push_back(pr);
  }
  for (const EffectStep& e : rep.effects) {
    ParameterResult pr;
    pr.index = e.index;
    pr.value = dev_file(e.index);
    rep.parameters.push_back(pr);
  }
  for (Eigen::Index c = 0; c < n; ++c) {
    const int idx = cols[static_cast<std::size_t>(c)];
    for (ParameterResult& pr : rep.parameters)
      if (pr.index == idx) {
        pr.estimated = true;
        pr.sigma = std::sqrt(cov(c, c)) / hyb::unit_factor(idx);
        pr.vif = Ns_inv(c, c);
      }
    const double vif = Ns_inv(c, c);
    // Weak: known worse than the instrument measures, i.e. its 1-sigma
    // uncertainty moves a tool point by more than the arm's accuracy
    // (angles through the wrist lever kWeakLever_mm).
    const double sig_mm = std::sqrt(cov(c, c)) * (hyb::param_unit(idx) == hyb::Unit::Deg   ? kWeakLever_mm
                                                  : hyb::param_unit(idx) == hyb::Unit::Ppm ? 700.0
                                                                                           : 1.0);
    if (sig_mm > opt.accuracy_mm) {
      std::vector<std::pair<double, int>> partners;
      for (Eigen::Index k = 0; k < n; ++k)
        if (k != c) partners.emplace_back(rep.correlation(c, k), cols[static_cast<std::size_t>(k)]);
      std::sort(partners.begin(), partners.end(),
                [](const auto& a, const auto& b) { return std::abs(a.first) > std::abs(b.first); });
      std::string reason = "1-sigma " + num(sig_mm, 4) + " mm at the tool point > the arm's " +
                           num(opt.accuracy_mm, 3) + " mm; VIF " + num(vif, 1) + ": only " +
                           num(100.0 / std::sqrt(vif), 1) +
                           " % of the tool-point motion it produces is its own, the rest is reproduced by others; "
                           "most correlated with ";
      for (std::size_t k = 0; k < std::min<std::size_t>(2, partners.size()); ++k)
        reason += (k ? ", " : "") + name(partners[k].second) + " (r = " + num(partners[k].first, 3) + ")";
      rep.weak.push_back({idx, reason});
    }
  }
  return true;
}

// ------------------------------------------------------------ Monte-Carlo
MonteCarloResult monte_carlo(const HybridModel& nominal, const HybridModel& truth, const AacmmPlan& plan, int trials,
                             const DistanceOptions& opt_in) {
  MonteCarloResult mc;
  DistanceOptions opt = opt_in;
  opt.effect_loop = false;
  std::vector<Params> values;
  for (int t = 0; t < trials; ++t) {
    AacmmPlan p = plan;
    p.seed = plan.seed + static_cast<std::uint64_t>(t);
    AacmmData data;
    std::string err;
    if (!synthesize_aacmm(truth, p, data, err)) continue;
    DistanceReport rep;
    std::vector<Diagnostic> diags;
    if (!identify_distances(nominal, data, opt, rep, diags)) continue;
    values.push_back(to_file_units(rep.identified_params - nominal.p));
  }
  mc.trials = static_cast<int>(values.size());
  mc.mean.assign(hyb::kPaperParams, 0.0);
  mc.stddev.assign(hyb::kPaperParams, 0.0);
  if (values.empty()) return mc;
  const Params truth_dev = to_file_units(truth.p - nominal.p);
  for (int i = 0; i < hyb::kPaperParams; ++i) {
    double s = 0.0, s2 = 0.0;
    for (const Params& v : values) s += v(i);
    const double mean = s / static_cast<double>(values.size());
    for (const Params& v : values) s2 += (v(i) - mean) * (v(i) - mean);
    const double sd = values.size() > 1 ? std::sqrt(s2 / static_cast<double>(values.size() - 1)) : 0.0;
    mc.mean[static_cast<std::size_t>(i)] = mean;
    mc.stddev[static_cast<std::size_t>(i)] = sd;
    const double floor = hyb::param_unit(i) == hyb::Unit::Deg ? 0.0005 : 0.005;
    if (sd > std::max(0.1 * std::abs(truth_dev(i)), floor)) mc.non_reproducing.push_back(i);
  }
  return mc;
}

// ------------------------------------------------------------ test piece
double HolePitches::max_abs_mm() const {
  double m = 0.0;
  for (int k = 0; k < 4; ++k) m = std::max({m, std::abs(d_error_mm[k]), std::abs(e_error_mm[k])});
  return m;
}

HolePitches drill_hole_pattern(const HybridModel& controller, const HybridModel& truth, const HolePattern& pat) {
  HolePitches out;
  const double h = pat.pitch_mm / 2.0;
  const Eigen::Vector2d corner[4] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
  Eigen::Vector3d drilled[2][4];
  for (int level = 0; level < 2; ++level)
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d target =
          pat.centre_mm + Eigen::Vector3d(corner[k].x(), corner[k].y(), level ? -pat.e_depth_mm : 0.0);
      const hyb::HybridIk ik = hyb::inverse(controller, target, 0.0, 0.0, controller.home);
      if (ik.status != hyb::HybridStatus::Ok) return out;
      const hyb::HybridFk f = hyb::forward(truth, ik.q);
      if (f.status != hyb::HybridStatus::Ok) return out;
      drilled[level][k] = f.tip;
    }
  for (int k = 0; k < 4; ++k) {
    const int j = (k + 1) % 4;
    out.d_error_mm[k] = (drilled[0][j] - drilled[0][k]).head<2>().norm() - pat.pitch_mm;
    out.e_error_mm[k] = (drilled[1][j] - drilled[1][k]).head<2>().norm() - pat.pitch_mm;
  }
  out.ok = true;
  return out;
}

// ------------------------------------------------------------ D-optimal design
namespace {

double log_det_spd(const Eigen::MatrixXd& M) {
  const Eigen::LLT<Eigen::MatrixXd> llt(M);
  if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

double min_eigenvalue(const Eigen::MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M, Eigen::EigenvaluesOnly).eigenvalues()(0);
}

// An exchange's state: the chosen candidates, membership, information matrix.
struct Exchange {
  std::vector<int> chosen;
  std::vector<char> in;
  Eigen::MatrixXd M;
};

// Starts from the first n candidates (the random plan); fills the summary's "first" figures.
Exchange start_exchange(const std::vector<Eigen::MatrixXd>& R, int n, int p, DesignSummary& summary) {
  Exchange x;
  x.chosen.resize(static_cast<std::size_t>(n));
  std::iota(x.chosen.begin(), x.chosen.end(), 0);
  x.in.assign(R.size(), 0);
  for (int i : x.chosen) x.in[static_cast<std::size_t>(i)] = 1;
  x.M = Eigen::MatrixXd::Identity(p, p) * 1e-10;  // a ridge: n < p stays finite
  for (int i : x.chosen) x.M.noalias() += R[static_cast<std::size_t>(i)].transpose() * R[static_cast<std::size_t>(i)];
  summary.log_det_first = log_det_spd(x.M);
  summary.min_eig_first = min_eigenvalue(x.M);
  return x;
}

// The chosen poses in increasing order; the summary's "selected" figures.
std::vector<int> finish_exchange(Exchange& x, int K, int p, DesignSummary& summary) {
  summary.candidates = K;
  summary.selected = static_cast<int>(x.chosen.size());
  summary.log_det_selected = log_det_spd(x.M);
  summary.d_efficiency_gain = std::exp((summary.log_det_selected - summary.log_det_first) / p);
  summary.min_eig_selected = min_eigenvalue(x.M);
  std::sort(x.chosen.begin(), x.chosen.end());
  return x.chosen;
}

// The design's rows: per candidate R_k = d tool point_k / d (identifiable
// parameters, arm placement), 3 x p, columns scaled to unit norm over the
// candidates (summary.identifiable filled). False when a candidate does not
// close on m.
bool design_rows(const HybridModel& m, const std::vector<hyb::HybridJoints>& candidates, DesignSummary& summary,
                 std::vector<Eigen::MatrixXd>& R) {
  const int K = static_cast<int>(candidates.size());
  constexpr int kArm = 6;  // the arm's unknown rigid placement: rotation, translation
  constexpr int kCols = hyb::kPaperParams + kArm;
  // Point Jacobians: central differences of the tool point per parameter
  // (mm per internal unit), the placement columns -[tip]x and I.
  std::vector<Eigen::Matrix<double, 3, kCols>> A(static_cast<std::size_t>(K));
  std::vector<hyb::Passive> seeds(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const hyb::HybridFk f = hyb::forward_unchecked(m, candidates[static_cast<std::size_t>(k)], m.home_passive);
    if (f.status != hyb::HybridStatus::Ok) return false;
    seeds[static_cast<std::size_t>(k)] = f.passive;
    Eigen::Matrix<double, 3, kCols>& a = A[static_cast<std::size_t>(k)];
    a.setZero();
    const Eigen::Vector3d t = f.tip;
    a.block<3, 3>(0, hyb::kPaperParams) << 0, t.z(), -t.y(), -t.z(), 0, t.x(), t.y(), -t.x(), 0;
    a.block<3, 3>(0, hyb::kPaperParams + 3).setIdentity();
  }
  constexpr double h = 1e-5;
  for (int j = 0; j < hyb::kPaperParams; ++j) {
    Params pp = m.p, pm = m.p;
    pp(j) += h;
    pm(j) -= h;
    const HybridModel mp = hyb::make_model(pp, m.limits), mm = hyb::make_model(pm, m.limits);
    for (int k = 0; k < K; ++k) {
      const hyb::HybridJoints& q = candidates[static_cast<std::size_t>(k)];
      const hyb::HybridFk fp = hyb::forward_unchecked(mp, q, seeds[static_cast<std::size_t>(k)]);
      const hyb::HybridFk fm = hyb::forward_unchecked(mm, q, seeds[static_cast<std::size_t>(k)]);
      if (fp.status != hyb::HybridStatus::Ok || fm.status != hyb::HybridStatus::Ok) return false;
      A[static_cast<std::size_t>(k)].col(j) = (fp.tip - fm.tip) / (2.0 * h);
    }
  }
  // Unit columns over the candidates; the identifiable subset by greedy
  // Gram-Schmidt: the placement first (always estimated), then the paper order.
  Eigen::MatrixXd big(3 * K, kCols);
  for (int k = 0; k < K; ++k) big.middleRows(3 * k, 3) = A[static_cast<std::size_t>(k)];
  Eigen::VectorXd scale(kCols);
  for (int c = 0; c < kCols; ++c) scale(c) = big.col(c).norm() > 1e-12 ? 1.0 / big.col(c).norm() : 0.0;
  std::vector<int> order;
  for (int c = hyb::kPaperParams; c < kCols; ++c) order.push_back(c);
  for (int c = 0; c < hyb::kPaperParams; ++c) order.push_back(c);
  std::vector<int> cols;
  Eigen::MatrixXd Q(3 * K, 0);
  for (int c : order) {
    if (scale(c) == 0.0) continue;
    Eigen::VectorXd v = big.col(c) * scale(c);
    if (Q.cols() > 0) {
      v -= Q * (Q.transpose() * v);
      v -= Q * (Q.transpose() * v);
    }
    if (v.norm() <= 1e-6) continue;
    cols.push_back(c);
    Q.conservativeResize(Eigen::NoChange, Q.cols() + 1);
    Q.col(Q.cols() - 1) = v / v.norm();
    if (c < hyb::kPaperParams) summary.identifiable.push_back(c);
  }
  const int p = static_cast<int>(cols.size());
  R.assign(static_cast<std::size_t>(K), Eigen::MatrixXd(3, p));
  for (int k = 0; k < K; ++k)
    for (int c = 0; c < p; ++c)
      R[static_cast<std::size_t>(k)].col(c) = A[static_cast<std::size_t>(k)].col(cols[static_cast<std::size_t>(c)]) *
                                              scale(cols[static_cast<std::size_t>(c)]);
  return true;
}

// The exchange of both designs: from the first n candidates (the random
// plan), each chosen pose in turn is replaced by the candidate
// `best_swap(x, Mi, i)` returns (Mi: the information without pose i; -1:
// keep it), until a pass swaps nothing or after max_passes passes.
template <class BestSwap>
std::vector<int> exchange_design(const HybridModel& m, const std::vector<hyb::HybridJoints>& candidates, int n,
                                 DesignSummary& summary, int max_passes, std::vector<Eigen::MatrixXd>& R,
                                 BestSwap&& best_swap) {
  summary = DesignSummary{};
  const int K = static_cast<int>(candidates.size());
  if (n < 1 || n > K || !design_rows(m, candidates, summary, R)) return {};
  const int p = static_cast<int>(R.front().cols());
  Exchange x = start_exchange(R, n, p, summary);
  for (int pass = 0; pass < max_passes; ++pass) {
    ++summary.passes;
    bool improved = false;
    for (int s = 0; s < n; ++s) {
      const int i = x.chosen[static_cast<std::size_t>(s)];
      const Eigen::MatrixXd Mi = x.M - R[static_cast<std::size_t>(i)].transpose() * R[static_cast<std::size_t>(i)];
      const int k = best_swap(x, Mi, i);
      if (k < 0) continue;
      x.in[static_cast<std::size_t>(i)] = 0;
      x.in[static_cast<std::size_t>(k)] = 1;
      x.chosen[static_cast<std::size_t>(s)] = k;
      x.M = Mi + R[static_cast<std::size_t>(k)].transpose() * R[static_cast<std::size_t>(k)];
      ++summary.exchanges;
      improved = true;
    }
    if (!improved) break;
  }
  return finish_exchange(x, K, p, summary);
}

}  // namespace

std::vector<int> d_optimal_poses(const HybridModel& m, const std::vector<hyb::HybridJoints>& candidates, int n,
                                 DesignSummary& summary, int max_passes) {
  std::vector<Eigen::MatrixXd> R;
  Eigen::MatrixXd B;
  auto gain = [&](const Eigen::LLT<Eigen::MatrixXd>& llt, int k) {
    // log det(M + R_k^T R_k) - log det(M) = log det(I3 + R_k M^-1 R_k^T)
    B = llt.matrixL().solve(R[static_cast<std::size_t>(k)].transpose());
    const Eigen::Matrix3d S = Eigen::Matrix3d::Identity() + B.transpose() * B;
    return std::log(S.determinant());
  };
  return exchange_design(m, candidates, n, summary, max_passes, R,
                         [&](const Exchange& x, const Eigen::MatrixXd& Mi, int i) {
                           const Eigen::LLT<Eigen::MatrixXd> llt(Mi);
                           if (llt.info() != Eigen::Success) return -1;
                           double best = gain(llt, i) + 1e-9;
                           int best_k = -1;
                           for (int k = 0; k < static_cast<int>(R.size()); ++k) {
                             if (x.in[static_cast<std::size_t>(k)]) continue;
                             const double g = gain(llt, k);
                             if (g > best) best = g, best_k = k;
                           }
                           return best_k;
                         });
}

std::vector<int> e_optimal_poses(const HybridModel& m, const std::vector<hyb::HybridJoints>& candidates, int n,
                                 DesignSummary& summary, int max_passes) {
  constexpr int kTry = 8;  // candidates tried exactly per chosen pose
  std::vector<Eigen::MatrixXd> R;
  std::vector<std::pair<double, int>> score;
  return exchange_design(
      m, candidates, n, summary, max_passes, R, [&](const Exchange& x, const Eigen::MatrixXd& Mi, int) {
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(x.M);
        const Eigen::VectorXd v = es.eigenvectors().col(0);
        score.clear();
        for (int k = 0; k < static_cast<int>(R.size()); ++k)
          if (!x.in[static_cast<std::size_t>(k)])
            score.emplace_back(-(R[static_cast<std::size_t>(k)] * v).squaredNorm(), k);
        const int tries = std::min(kTry, static_cast<int>(score.size()));
        std::partial_sort(score.begin(), score.begin() + tries, score.end());
        double best = es.eigenvalues()(0) * (1.0 + 1e-9);
        int best_k = -1;
        for (int t = 0; t < tries; ++t) {
          const int k = score[static_cast<std::size_t>(t)].second;
          const double e =
              min_eigenvalue(Mi + R[static_cast<std::size_t>(k)].transpose() * R[static_cast<std::size_t>(k)]);
          if (e > best) best = e, best_k = k;
        }
        return best_k;
      });
}

}  // namespace pivot::calib

#pragma once
// One nonlinear least-squares solver for the whole project (numeric IK,
// probing fits, calibration, axis tracks, distance calibration, robot
// calibration): minimise 0.5 |r(x)|^2 by Levenberg-Marquardt, or by plain
// iterated Gauss-Newton (the "iterated least squares" of the calibration
// papers, E_P = (J^T J)^-1 J^T E_r). Shaped like Ceres: Options in, Summary
// out. Header-only and templated on the sizes, so a fixed-size problem (IK:
// 6 residuals, <= 8 unknowns) runs without heap allocation.
//
// A problem is any object with
//   int num_residuals() const;
//   bool residual(const Vector& x, ResidualVector& r) const;   // false: not evaluable at x
// and optionally
//   bool jacobian(const Vector& x, JacobianMatrix& J) const;    // analytic dr/dx
// without jacobian(), the Jacobian is formed by forward or central
// differences with step Options::difference_step * max(1, |x_j|).
// A problem whose unknowns live on a manifold (a unit direction, a frame)
// may also have
//   int tangent_size(const Vector& x) const;                     // local parameters at x
//   bool plus(const Vector& x, const Vector& delta, Vector& out) const;  // x "+" delta
// (Ceres' Manifold): steps and the Jacobian's columns are then in the
// tangent space at the current x, and x moves by plus(); jacobian(x, J) must
// give dr/d delta at delta = 0.
//
// A problem too tall to hold its Jacobian (10^6 calibration rows) may
// instead provide the normal equations, accumulated as it likes (blocks of
// rows):
//   bool cost(const Vector& x, double& c) const;                 // 0.5 |r(x)|^2
//   bool normal_equations(const Vector& x, Square& JtJ, Vector& Jtr, double& c) const;
// (J = dr/dx at x, c = 0.5 |r(x)|^2); num_residuals() still gives m (for
// nothing but the problem's own bookkeeping), residual() and jacobian() are
// then not called and no m-sized storage is held. The steps are the ones of
// the dense path: Cholesky solves the same damped system; Svd takes the
// eigen-decomposition of the scaled JtJ (its eigenvalues are the squared
// singular values of the scaled J and its eigenvectors V), which squares
// the condition number: for problems that are not near rank deficient.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <type_traits>
#include <utility>

namespace pivot::kin::lsq {

enum class Method {
  LevenbergMarquardt,  ///< damped steps, damping raised until the cost drops
  GaussNewton          ///< undamped full steps (the papers' iterated least squares)
};

enum class LinearSolver {
  Cholesky,  ///< LDLT of the (scaled, damped) normal equations: fast, fixed-size friendly
  Svd,       ///< SVD of the scaled Jacobian, singular values below rank_tolerance dropped:
             ///< for near rank-deficient problems (calibration candidate sets)
  Qr         ///< column-pivoting Householder QR of the scaled Jacobian itself (no normal
             ///< equations: the squared condition number is avoided; probing fits); a
             ///< damped step solves [J_s; sqrt(lambda) s0 I] z = [-r; 0]
};

enum class Differences { Forward, Central };

enum class Termination {
  Converged,      ///< a tolerance was met
  MaxIterations,  ///< stopped at Options::max_iterations
  NoProgress,     ///< no damping made the cost drop (at a minimum, or stuck)
  NotEvaluable    ///< the residual could not be evaluated at the start point
};

inline const char* termination_name(Termination t) {
  switch (t) {
    case Termination::Converged:
      return "converged";
    case Termination::MaxIterations:
      return "max_iterations";
    case Termination::NoProgress:
      return "no_progress";
    case Termination::NotEvaluable:
      return "not_evaluable";
  }
  return "?";
}

/// One accepted iteration, for per-iteration tables (calibration reports).
struct Iteration {
  int iteration = 0;  ///< 1-based
  double cost = 0.0;  ///< 0.5 |r|^2 after the step
  double step_norm = 0.0;
  double lambda = 0.0;            ///< damping used (relative; 0 for Gauss-Newton)
  double cost_drop = 0.0;         ///< cost before the step minus cost after (>= 0 when damped)
  double scaled_step_norm = 0.0;  ///< |D step|, the step in column-scaled units
  double x_norm = 0.0;            ///< |x| after the step
};

struct Options {
  Method method = Method::LevenbergMarquardt;
  LinearSolver linear_solver = LinearSolver::Cholesky;
  Differences differences = Differences::Central;
  int max_iterations = 50;
  double initial_lambda = 1e-3;
  double lambda_up = 8.0, lambda_down = 3.0;
  double max_lambda = 1e12;
  /// Smallest damping a successful step lowers lambda to; with
  /// zero_below_min_lambda, a lambda that would fall below it becomes 0
  /// (pure Gauss-Newton steps again, as calibration's fit wants).
  double min_lambda = 1e-15;
  bool zero_below_min_lambda = false;
  /// At most this many damped trials per iteration (0: until max_lambda).
  int max_damping_tries = 0;
  /// Accept a damped step only if it lowers the cost (true), or also if it
  /// leaves it unchanged (false).
  bool strict_decrease = false;
  /// Gauss-Newton with a backtracking line search: a step that raises the
  /// cost is halved, up to this many trials in all (the full step counted),
  /// until the cost does not rise; none does: NoProgress. 0: every full step
  /// is taken (the papers' iterated least squares).
  int backtracking_tries = 0;
  /// Columns whose norm is at or below this are not scaled (D = 1).
  double min_column_norm = 1e-300;
  /// Converged when the cost drops by less than function_tolerance * cost,
  /// or the step is below parameter_tolerance * (|x| + parameter_tolerance),
  /// or the cost itself is below absolute_cost.
  double function_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;
  double absolute_cost = 0.0;
  /// Extra accepted steps after a tolerance is first met (polish to rounding).
  int polish_steps = 0;
  double difference_step = 1e-6;
  /// Svd: singular values below rank_tolerance * largest are dropped.
  double rank_tolerance = 1e-12;
  /// Marquardt scaling: columns scaled by their norms (parameters of very
  /// different units); off -> unscaled Levenberg damping.
  bool scale_columns = true;
  /// Called after every accepted iteration (may be empty).
  std::function<void(const Iteration&)> on_iteration;
  /// When set, replaces the built-in tolerance test above: called after every
  /// accepted step, true when the caller's own convergence rule is met.
  std::function<bool(const Iteration&)> converged;
};

struct Summary {
  Termination termination = Termination::NotEvaluable;
  int iterations = 0;  ///< accepted steps
  int residual_evaluations = 0;
  double initial_cost = 0.0;  ///< 0.5 |r(x0)|^2
  double final_cost = 0.0;    ///< 0.5 |r(x)|^2
  bool usable() const { return termination != Termination::NotEvaluable; }
};

namespace detail {
template <class P, class X, class J>
auto has_jacobian(int)
    -> decltype(std::declval<const P&>().jacobian(std::declval<const X&>(), std::declval<J&>()), std::true_type{});
template <class P, class X, class J>
std::false_type has_jacobian(...);
template <class P, class X>
auto has_plus(int)
    -> decltype(std::declval<const P&>().plus(std::declval<const X&>(), std::declval<const X&>(), std::declval<X&>()),
                std::declval<const P&>().tangent_size(std::declval<const X&>()), std::true_type{});
template <class P, class X>
std::false_type has_plus(...);
template <class P, class X, class Q>
auto has_normal(int) -> decltype(std::declval<const P&>().normal_equations(std::declval<const X&>(), std::declval<Q&>(),
                                                                           std::declval<X&>(), std::declval<double&>()),
                                 std::true_type{});
template <class P, class X, class Q>
std::false_type has_normal(...);
}  // namespace detail

/// Residual and Jacobian types for a problem of NR residuals and NX unknowns
/// (Eigen::Dynamic for runtime sizes; MaxNR / MaxNX bound dynamic sizes
/// without heap, as kin::Joints does).
template <int NR, int NX, int MaxNR = NR, int MaxNX = NX>
struct Sizes {
  using Vector = Eigen::Matrix<double, NX, 1, 0, MaxNX, 1>;
  using Residual = Eigen::Matrix<double, NR, 1, 0, MaxNR, 1>;
  using Jacobian = Eigen::Matrix<double, NR, NX, 0, MaxNR, MaxNX>;
  using Square = Eigen::Matrix<double, NX, NX, 0, MaxNX, MaxNX>;
};

/// Minimise 0.5 |r(x)|^2 from x (updated in place).
template <class S = Sizes<Eigen::Dynamic, Eigen::Dynamic>, class Problem>
Summary solve(const Problem& problem, typename S::Vector& x, const Options& o = {}) {
  using Vector = typename S::Vector;
  using Residual = typename S::Residual;
  using Jacobian = typename S::Jacobian;
  using Square = typename S::Square;
  constexpr bool kAnalytic = decltype(detail::has_jacobian<Problem, Vector, Jacobian>(0))::value;
  constexpr bool kManifold = decltype(detail::has_plus<Problem, Vector>(0))::value;
  constexpr bool kNormal = decltype(detail::has_normal<Problem, Vector, Square>(0))::value;
  // x "+" delta: plain addition, or the problem's own plus().
  auto plus = [&](const Vector& at, const Vector& delta, Vector& out) {
    if constexpr (kManifold) {
      return problem.plus(at, delta, out);
    } else {
      out = at + delta;
      return true;
    }
  };

  Summary s;
  Eigen::Index n = x.size();
  if constexpr (kManifold) n = problem.tangent_size(x);
  const Eigen::Index m = kNormal ? 0 : problem.num_residuals();
  Residual r(m), r_try(m);
  auto eval = [&](const Vector& at, Residual& out) {
    ++s.residual_evaluations;
    if constexpr (kNormal) {
      (void)at;
      (void)out;
      return false;  // not called: eval_cost() instead
    } else {
      if (!problem.residual(at, out)) return false;
      return out.allFinite();
    }
  };
  // 0.5 |r(at)|^2, into `out` (and the residual into `res` on the dense path).
  auto eval_cost = [&](const Vector& at, Residual& res, double& out) {
    if constexpr (kNormal) {
      ++s.residual_evaluations;
      return problem.cost(at, out) && std::isfinite(out);
    } else {
      if (!eval(at, res)) return false;
      out = 0.5 * res.squaredNorm();
      return true;
    }
  };
  double cost = 0.0;
  if (!eval_cost(x, r, cost)) return s;
  s.initial_cost = s.final_cost = cost;
  s.termination = Termination::MaxIterations;
  if (n == 0) {
    s.termination = Termination::Converged;
    return s;
  }

  Jacobian J(m, kNormal ? 0 : n);
  Residual rp(m), rm(m);
  auto jacobian = [&](const Vector& at) {
    if constexpr (kNormal) {
      (void)at;
      return true;
    } else if constexpr (kAnalytic) {
      if (problem.jacobian(at, J)) return J.allFinite();
      return false;
    } else {
      for (Eigen::Index j = 0; j < n; ++j) {
        const double h = o.difference_step * (kManifold ? 1.0 : std::max(1.0, std::abs(at(j))));
        Vector e = Vector::Zero(n), xp, xm;
        e(j) = h;
        if (!plus(at, e, xp) || !eval(xp, rp)) return false;
        if (o.differences == Differences::Central) {
          e(j) = -h;
          if (!plus(at, e, xm) || !eval(xm, rm)) return false;
          J.col(j) = (rp - rm) / (2.0 * h);
        } else {
          J.col(j) = (rp - r) / h;
        }
      }
      return true;
    }
  };

  const bool damped = o.method == Method::LevenbergMarquardt;
  double lambda = damped ? o.initial_lambda : 0.0;
  int polish = 0;
  bool met = false;
  Vector step(n), x_try(n), D(n);
  Iteration last;
  // The normal-equations path has no Jacobian to factor: Qr there is Cholesky.
  const LinearSolver solver = kNormal && o.linear_solver == LinearSolver::Qr ? LinearSolver::Cholesky : o.linear_solver;
  for (int it = 0; it < o.max_iterations; ++it) {
    if (!jacobian(x)) {
      s.termination = Termination::NoProgress;
      break;
    }
    Square JtJ(n, n);
    Vector g(n);
    if constexpr (kNormal) {
      double c_lin = 0.0;
      if (!problem.normal_equations(x, JtJ, g, c_lin) || !JtJ.allFinite() || !g.allFinite()) {
        s.termination = Termination::NoProgress;
        break;
      }
      for (Eigen::Index j = 0; j < n; ++j) {
        const double c = std::sqrt(std::max(JtJ(j, j), 0.0));
        D(j) = (o.scale_columns && c > o.min_column_norm) ? c : 1.0;
      }
      // Scaled: D^-1 JtJ D^-1, D^-1 J^T r.
      JtJ = D.cwiseInverse().asDiagonal() * JtJ * D.cwiseInverse().asDiagonal();
      g = D.cwiseInverse().asDiagonal() * g;
    } else {
      for (Eigen::Index j = 0; j < n; ++j) {
        const double c = J.col(j).norm();
        D(j) = (o.scale_columns && c > o.min_column_norm) ? c : 1.0;
      }
      // Scaled problem: J_s = J D^-1, z = D step; scaled in place (J is formed
      // again at the next iteration), so no m x n copy per iteration.
      J = J * D.cwiseInverse().asDiagonal();
      g = J.transpose() * r;
    }
    const Jacobian& Js = J;
    bool accepted = false;
    double step_norm = 0.0;
    // Svd mode works on dynamic copies (it is for calibration-sized problems,
    // where an allocation per iteration does not matter). A tall Jacobian
    // (m > n, every calibration) is first reduced by Householder QR,
    // Js = Q [R; 0], and the SVD is taken of the n x n R: the same singular
    // values and V, with U^T r = U_R^T (Q^T r)_(0..n), and no m x n U is
    // ever formed (the Jacobi sweeps then touch n, not m, rows). The
    // normal-equations path takes the eigen-decomposition of JtJ instead
    // (the same V and squared singular values; the condition number squared).
    Eigen::JacobiSVD<Eigen::MatrixXd> svd;
    Eigen::VectorXd Utr, nsv;  // nsv, nV: the normal-equations path's S and V
    Eigen::MatrixXd nV;
    if (kNormal && solver == LinearSolver::Svd) {
      // JtJ_s = V S^2 V^T (descending, as the SVD's): U^T r = S^-1 V^T g.
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(JtJ)};
      const Eigen::Index k = eig.eigenvalues().size();
      nsv.resize(k);
      nV.resize(n, k);
      for (Eigen::Index i = 0; i < k; ++i) {
        nsv(i) = std::sqrt(std::max(eig.eigenvalues()(k - 1 - i), 0.0));
        nV.col(i) = eig.eigenvectors().col(k - 1 - i);
      }
      const Eigen::VectorXd Vtg = nV.transpose() * Eigen::VectorXd(g);
      Utr = Eigen::VectorXd::Zero(k);
      for (Eigen::Index i = 0; i < k; ++i)
        if (nsv(i) > 0) Utr(i) = Vtg(i) / nsv(i);
    } else if (solver == LinearSolver::Svd) {
      if (Js.rows() > Js.cols()) {
        // In place: the scaled J is not needed again in this iteration.
        const Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(J);
        const Eigen::VectorXd Qtr = qr.householderQ().adjoint() * Eigen::VectorXd(r);
        const Eigen::MatrixXd R = qr.matrixQR().topRows(n).template triangularView<Eigen::Upper>();
        svd.compute(R, Eigen::ComputeThinU | Eigen::ComputeThinV);
        Utr = svd.matrixU().transpose() * Qtr.head(n);
      } else {
        svd.compute(Eigen::MatrixXd(Js), Eigen::ComputeThinU | Eigen::ComputeThinV);
        Utr = svd.matrixU().transpose() * Eigen::VectorXd(r);
      }
    }
    // Qr: the undamped step once per iteration (it does not change between
    // backtracking trials; J is intact in this mode).
    Eigen::VectorXd z_qr;
    if (solver == LinearSolver::Qr) z_qr = Eigen::MatrixXd(Js).colPivHouseholderQr().solve(-Eigen::VectorXd(r));
    // The normal matrix for Cholesky and Qr (in Svd mode J now holds the QR);
    // the normal-equations path has it already.
    const Eigen::VectorXd& svals = kNormal ? nsv : svd.singularValues();
    double s0 = 1.0;
    if (solver == LinearSolver::Svd) {
      if (svals.size() > 0) s0 = svals(0);
    } else {
      if (!kNormal) JtJ = Js.transpose() * Js;
      s0 = std::sqrt(std::max(JtJ.diagonal().maxCoeff(), 1e-300));
    }
    double t = 1.0;  // backtracking: fraction of the step tried
    for (int tries = 0;; ++tries) {
      if (o.max_damping_tries > 0 && tries >= o.max_damping_tries) break;
      Vector z(n);
      if (solver == LinearSolver::Qr) {
        if (lambda == 0.0) {
          z = z_qr;
        } else {
          Eigen::MatrixXd A(m + n, n);
          A << Eigen::MatrixXd(Js), std::sqrt(lambda) * s0 * Eigen::MatrixXd::Identity(n, n);
          Eigen::VectorXd b = Eigen::VectorXd::Zero(m + n);
          b.head(m) = -Eigen::VectorXd(r);
          z = A.colPivHouseholderQr().solve(b);
        }
      } else if (solver == LinearSolver::Svd) {
        Eigen::VectorXd w = Eigen::VectorXd::Zero(svals.size());
        for (Eigen::Index k = 0; k < svals.size(); ++k)
          if (svals(k) > o.rank_tolerance * s0) w(k) = -svals(k) / (svals(k) * svals(k) + lambda * s0 * s0) * Utr(k);
        if (kNormal)
          z = nV * w;
        else
          z = svd.matrixV() * w;
      } else {
        Square A = JtJ;
        A.diagonal().array() += lambda * s0 * s0;
        z = A.ldlt().solve(-g);
      }
      step = D.cwiseInverse().asDiagonal() * z;
      if (t != 1.0) step *= t;
      double cost_try = 0.0;
      const bool ok = step.allFinite() && plus(x, step, x_try) && eval_cost(x_try, r_try, cost_try);
      const bool downhill = cost_try < cost || (!o.strict_decrease && cost_try == cost);
      if (ok && (damped ? downhill : (o.backtracking_tries == 0 || cost_try <= cost))) {
        const double drop = cost - cost_try;
        step_norm = step.norm();
        x = x_try;
        r = r_try;
        cost = cost_try;
        if (damped) {
          const double down = lambda / o.lambda_down;
          lambda = down >= o.min_lambda ? down : (o.zero_below_min_lambda ? 0.0 : o.min_lambda);
        }
        accepted = true;
        last = Iteration{s.iterations + 1, cost, step_norm, lambda, drop, z.norm(), x.norm()};
        if (o.converged)
          met = met || o.converged(last);
        else
          met = met || drop <= o.function_tolerance * std::max(cost, 1e-300) ||
                step_norm <= o.parameter_tolerance * (last.x_norm + o.parameter_tolerance) || cost <= o.absolute_cost;
        break;
      }
      if (!damped) {
        if (tries + 1 >= o.backtracking_tries) break;
        t *= 0.5;
        continue;
      }
      lambda = lambda == 0.0 ? 1e-9 : lambda * o.lambda_up;
      if (lambda > o.max_lambda) break;
    }
    if (!accepted) {
      s.termination = met || cost <= o.absolute_cost ? Termination::Converged : Termination::NoProgress;
      break;
    }
    ++s.iterations;
    if (o.on_iteration) o.on_iteration(last);
    if (met && polish++ >= o.polish_steps) {
      s.termination = Termination::Converged;
      break;
    }
  }
  s.final_cost = cost;
  return s;
}

}  // namespace pivot::kin::lsq

// The shared least-squares solver against closed forms: a linear fit (one
// Gauss-Newton step is exact), Rosenbrock's valley (known minimum), a
// fixed-size circle fit (no heap), a rank-deficient problem under SVD.
#include "pivot/kinematics/least_squares.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace lsq = pivot::kin::lsq;

namespace {

// y = a + b t, 20 points: the least-squares line has a closed form.
struct Line {
  std::vector<double> t, y;
  int num_residuals() const { return static_cast<int>(t.size()); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    for (size_t i = 0; i < t.size(); ++i) r(static_cast<Eigen::Index>(i)) = x(0) + x(1) * t[i] - y[i];
    return true;
  }
  bool jacobian(const Eigen::VectorXd&, Eigen::MatrixXd& J) const {
    for (size_t i = 0; i < t.size(); ++i) J.row(static_cast<Eigen::Index>(i)) << 1.0, t[i];
    return true;
  }
};

struct Rosenbrock {
  int num_residuals() const { return 2; }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    r(0) = 10.0 * (x(1) - x(0) * x(0));
    r(1) = 1.0 - x(0);
    return true;
  }
  bool jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    J << -20.0 * x(0), 10.0, -1.0, 0.0;
    return true;
  }
};

using CircleSizes = lsq::Sizes<8, 3>;
struct Circle {  // 8 points on a circle of centre (3, -2), radius 5
  int num_residuals() const { return 8; }
  bool residual(const CircleSizes::Vector& x, CircleSizes::Residual& r) const {
    for (int i = 0; i < 8; ++i) {
      const double a = i * 0.7853981633974483;
      const double px = 3.0 + 5.0 * std::cos(a), py = -2.0 + 5.0 * std::sin(a);
      r(i) = std::hypot(px - x(0), py - x(1)) - x(2);
    }
    return true;
  }
};

// r = (x0 + x1 - 2): only the sum is identifiable.
struct Tied {
  int num_residuals() const { return 3; }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    r.setConstant(x(0) + x(1) - 2.0);
    return true;
  }
};

struct NotEvaluable {
  int num_residuals() const { return 1; }
  bool residual(const Eigen::VectorXd&, Eigen::VectorXd&) const { return false; }
};

}  // namespace

TEST(LeastSquares, GaussNewtonSolvesALinearFitInOneStep) {
  Line p;
  for (int i = 0; i < 20; ++i) {
    p.t.push_back(i * 0.5);
    p.y.push_back(1.5 - 0.25 * i * 0.5 + ((i % 3) - 1) * 0.01);
  }
  // closed form
  double st = 0, sy = 0, stt = 0, sty = 0;
  for (size_t i = 0; i < p.t.size(); ++i) {
    st += p.t[i], sy += p.y[i], stt += p.t[i] * p.t[i], sty += p.t[i] * p.y[i];
  }
  const double n = 20, b = (n * sty - st * sy) / (n * stt - st * st), a = (sy - b * st) / n;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  lsq::Options o;
  o.method = lsq::Method::GaussNewton;
  o.max_iterations = 1;
  lsq::solve(p, x, o);
  EXPECT_NEAR(x(0), a, 1e-12);
  EXPECT_NEAR(x(1), b, 1e-12);
}

// The Svd solver reduces a tall Jacobian by QR before its SVD: one
// Gauss-Newton step must still land on the closed-form line (Q^T r right).
TEST(LeastSquares, SvdOfATallJacobianGivesTheClosedFormLine) {
  Line p;
  for (int i = 0; i < 50; ++i) {
    p.t.push_back(i * 0.2 - 3.0);
    p.y.push_back(-0.75 + 2.5 * (i * 0.2 - 3.0) + ((i % 5) - 2) * 0.003);
  }
  double st = 0, sy = 0, stt = 0, sty = 0;
  for (size_t i = 0; i < p.t.size(); ++i) {
    st += p.t[i], sy += p.y[i], stt += p.t[i] * p.t[i], sty += p.t[i] * p.y[i];
  }
  const double n = 50, b = (n * sty - st * sy) / (n * stt - st * st), a = (sy - b * st) / n;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  lsq::Options o;
  o.method = lsq::Method::GaussNewton;
  o.linear_solver = lsq::LinearSolver::Svd;
  o.max_iterations = 1;
  lsq::solve(p, x, o);
  EXPECT_NEAR(x(0), a, 1e-12);
  EXPECT_NEAR(x(1), b, 1e-12);
}

TEST(LeastSquares, LevenbergMarquardtFindsRosenbrocksMinimum) {
  Eigen::VectorXd x(2);
  x << -1.2, 1.0;
  lsq::Options o;
  o.max_iterations = 200;
  o.absolute_cost = 1e-30;
  int calls = 0;
  o.on_iteration = [&](const lsq::Iteration& it) { EXPECT_EQ(it.iteration, ++calls); };
  const lsq::Summary s = lsq::solve(Rosenbrock{}, x, o);
  EXPECT_EQ(s.termination, lsq::Termination::Converged);
  EXPECT_NEAR(x(0), 1.0, 1e-9);
  EXPECT_NEAR(x(1), 1.0, 1e-9);
  EXPECT_GT(s.initial_cost, s.final_cost);
  EXPECT_EQ(calls, s.iterations);
}

TEST(LeastSquares, FixedSizeNumericJacobian) {
  CircleSizes::Vector x(0.0, 0.0, 1.0);
  const lsq::Summary s = lsq::solve<CircleSizes>(Circle{}, x);
  EXPECT_NE(s.termination, lsq::Termination::NotEvaluable);
  EXPECT_NEAR(x(0), 3.0, 1e-8);
  EXPECT_NEAR(x(1), -2.0, 1e-8);
  EXPECT_NEAR(x(2), 5.0, 1e-8);
}

TEST(LeastSquares, SvdTakesTheMinimumNormStepOnATiedPair) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  lsq::Options o;
  o.linear_solver = lsq::LinearSolver::Svd;
  o.rank_tolerance = 1e-8;
  lsq::solve(Tied{}, x, o);
  EXPECT_NEAR(x(0) + x(1), 2.0, 1e-9);
  EXPECT_NEAR(x(0), x(1), 1e-9);  // no motion along the null space
}

TEST(LeastSquares, ReportsAProblemItCannotEvaluate) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(1);
  const lsq::Summary s = lsq::solve(NotEvaluable{}, x);
  EXPECT_EQ(s.termination, lsq::Termination::NotEvaluable);
  EXPECT_FALSE(s.usable());
}

namespace {

// The unit direction u nearest (least squares) to five directions d_i:
// minimise sum |u - d_i|^2 subject to |u| = 1; the closed form is the
// normalised mean. u lives on the sphere: plus() moves it in the tangent
// plane and normalises (a 2-parameter step on a 3-vector state).
struct Direction {
  std::vector<Eigen::Vector3d> d;
  int num_residuals() const { return static_cast<int>(3 * d.size()); }
  int tangent_size(const Eigen::VectorXd&) const { return 2; }
  static void basis(const Eigen::Vector3d& u, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
    e1 = u.unitOrthogonal();
    e2 = u.cross(e1);
  }
  bool plus(const Eigen::VectorXd& x, const Eigen::VectorXd& delta, Eigen::VectorXd& out) const {
    const Eigen::Vector3d u = x;
    Eigen::Vector3d e1, e2;
    basis(u, e1, e2);
    out = (u + delta(0) * e1 + delta(1) * e2).normalized();
    return true;
  }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    for (size_t i = 0; i < d.size(); ++i) r.segment<3>(static_cast<Eigen::Index>(3 * i)) = x - d[i];
    return true;
  }
};

}  // namespace

TEST(LeastSquares, ManifoldStepsKeepTheStateOnTheSphere) {
  Direction p;
  p.d = {Eigen::Vector3d(1, 0.1, 0.2).normalized(), Eigen::Vector3d(0.9, -0.2, 0.1).normalized(),
         Eigen::Vector3d(1, 0.3, -0.1).normalized(), Eigen::Vector3d(0.8, 0.0, 0.3).normalized(),
         Eigen::Vector3d(1.1, -0.1, 0.0).normalized()};
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : p.d) mean += v;
  const Eigen::Vector3d expected = mean.normalized();
  Eigen::VectorXd x = Eigen::Vector3d(0.2, 0.9, 0.1).normalized();  // far from the answer
  int calls = 0;
  lsq::Options o;
  o.max_iterations = 100;
  o.function_tolerance = 0.0;  // run until no step lowers the cost: rounding level
  o.parameter_tolerance = 0.0;
  o.on_iteration = [&](const lsq::Iteration& it) {
    ++calls;
    EXPECT_GE(it.cost_drop, 0.0);
  };
  const lsq::Summary s = lsq::solve(p, x, o);
  EXPECT_EQ(s.termination, lsq::Termination::Converged);
  ASSERT_EQ(x.size(), 3);  // the state keeps its ambient size
  EXPECT_NEAR(x.norm(), 1.0, 1e-15);
  // Not rounding: the residual at the minimum is not zero (|u - d_i| ~ 0.2), so
  // the central-difference Jacobian's O(h^2) error moves the fixed point by
  // ~1e-11 (measured 4e-11).
  EXPECT_LT((Eigen::Vector3d(x) - expected).norm(), 1e-10);
  EXPECT_EQ(calls, s.iterations);
}

// The caller's own convergence rule replaces the built-in tolerances. At the
// exact minimum the zero step is cost-neutral and accepted: the built-in
// rule (no cost drop) stops after that one step, a rule that is never met
// runs on to max_iterations.
TEST(LeastSquares, CallersConvergenceRuleDecidesTheStop) {
  Rosenbrock p;
  lsq::Options o;
  o.max_iterations = 7;
  Eigen::VectorXd x(2);
  x << 1.0, 1.0;
  lsq::Summary s = lsq::solve(p, x, o);
  EXPECT_EQ(s.termination, lsq::Termination::Converged);
  EXPECT_EQ(s.iterations, 1);
  o.converged = [](const lsq::Iteration&) { return false; };
  s = lsq::solve(p, x, o);
  EXPECT_EQ(s.termination, lsq::Termination::MaxIterations);
  EXPECT_EQ(s.iterations, 7);
  o.converged = [](const lsq::Iteration& it) { return it.iteration >= 3; };
  s = lsq::solve(p, x, o);
  EXPECT_EQ(s.termination, lsq::Termination::Converged);
  EXPECT_EQ(s.iterations, 3);
}

// strict_decrease: at the exact minimum no step lowers the cost, so none is
// taken (the cost-neutral zero step is refused) and the solver ends converged.
TEST(LeastSquares, StrictDecreaseTakesNoStepAtTheMinimum) {
  Rosenbrock p;
  lsq::Options o;
  o.strict_decrease = true;
  Eigen::VectorXd x(2);
  x << 1.0, 1.0;
  const lsq::Summary s = lsq::solve(p, x, o);
  EXPECT_EQ(s.iterations, 0);
  EXPECT_EQ(s.termination, lsq::Termination::Converged);
  EXPECT_EQ(x(0), 1.0);
  EXPECT_EQ(x(1), 1.0);
}

namespace {

// Lauchli's matrix: J = [1 1; e 0; 0 e]. Its normal equations J^T J =
// [1+e^2 1; 1 1+e^2] round to a singular matrix for e = 1e-8 (1 + 1e-16 ==
// 1); QR of J itself keeps the full rank. r = J x - y with y = J (1, 2).
struct Lauchli {
  double e = 1e-8;
  int num_residuals() const { return 3; }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    r << x(0) + x(1) - 3.0, e * x(0) - e * 1.0, e * x(1) - e * 2.0;
    return true;
  }
  bool jacobian(const Eigen::VectorXd&, Eigen::MatrixXd& J) const {
    J << 1.0, 1.0, e, 0.0, 0.0, e;
    return true;
  }
};

// r(x) = atan(x): a Gauss-Newton (here Newton) step from |x| > 1.39 lands
// farther out on the other side, so full steps diverge; halving converges.
struct Atan {
  int num_residuals() const { return 1; }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    r(0) = std::atan(x(0));
    return true;
  }
  bool jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    J(0, 0) = 1.0 / (1.0 + x(0) * x(0));
    return true;
  }
};

}  // namespace

TEST(LeastSquares, QrSolvesWhatTheNormalEquationsLose) {
  lsq::Options o;
  o.method = lsq::Method::GaussNewton;
  o.scale_columns = false;
  o.max_iterations = 1;
  o.linear_solver = lsq::LinearSolver::Qr;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  lsq::solve(Lauchli{}, x, o);
  EXPECT_NEAR(x(0), 1.0, 1e-6);
  EXPECT_NEAR(x(1), 2.0, 1e-6);
  // The normal equations see J^T J as singular and cannot resolve x0 - x1.
  o.linear_solver = lsq::LinearSolver::Cholesky;
  Eigen::VectorXd xc = Eigen::VectorXd::Zero(2);
  lsq::solve(Lauchli{}, xc, o);
  EXPECT_FALSE(std::abs(xc(0) - 1.0) < 1e-6 && std::abs(xc(1) - 2.0) < 1e-6) << xc.transpose();
}

TEST(LeastSquares, DampedQrStepsFindRosenbrocksMinimum) {
  lsq::Options o;
  o.linear_solver = lsq::LinearSolver::Qr;
  o.max_iterations = 200;
  o.absolute_cost = 1e-30;
  Eigen::VectorXd x(2);
  x << -1.2, 1.0;
  const lsq::Summary s = lsq::solve(Rosenbrock{}, x, o);
  EXPECT_EQ(s.termination, lsq::Termination::Converged);
  EXPECT_NEAR(x(0), 1.0, 1e-8);
  EXPECT_NEAR(x(1), 1.0, 1e-8);
}

TEST(LeastSquares, BacktrackingKeepsGaussNewtonFromDiverging) {
  lsq::Options o;
  o.method = lsq::Method::GaussNewton;
  o.linear_solver = lsq::LinearSolver::Qr;
  o.max_iterations = 5;
  Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 2.0);
  const lsq::Summary full = lsq::solve(Atan{}, x, o);
  EXPECT_GT(full.final_cost, full.initial_cost);  // full steps: |x| grows
  EXPECT_GT(std::abs(x(0)), 2.0);

  o.backtracking_tries = 30;
  o.max_iterations = 100;
  double last_cost = 0.5 * std::atan(2.0) * std::atan(2.0);
  bool rose = false;
  o.on_iteration = [&](const lsq::Iteration& it) {
    rose = rose || it.cost > last_cost;
    last_cost = it.cost;
  };
  x(0) = 2.0;
  const lsq::Summary s = lsq::solve(Atan{}, x, o);
  EXPECT_FALSE(rose);
  EXPECT_NEAR(x(0), 0.0, 1e-12);
  EXPECT_LT(s.final_cost, 1e-24);
}

namespace {

// y = a exp(-b t) + c, 203 points with a little deterministic "noise": the
// dense problem (residual + analytic Jacobian) and the same problem giving
// only its normal equations, accumulated in blocks of 16 rows.
struct Decay {
  std::vector<double> t, y;
  Decay() {
    for (int i = 0; i < 203; ++i) {
      const double ti = 0.05 * i;
      t.push_back(ti);
      y.push_back(2.0 * std::exp(-0.7 * ti) + 0.3 + 0.01 * std::sin(7.0 * i));
    }
  }
  int num_residuals() const { return static_cast<int>(t.size()); }
  double row(const Eigen::VectorXd& x, size_t i, Eigen::RowVector3d* J) const {
    const double e = std::exp(-x(1) * t[i]);
    if (J) *J << e, -x(0) * t[i] * e, 1.0;
    return x(0) * e + x(2) - y[i];
  }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    for (size_t i = 0; i < t.size(); ++i) r(static_cast<Eigen::Index>(i)) = row(x, i, nullptr);
    return true;
  }
  bool jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    Eigen::RowVector3d g;
    for (size_t i = 0; i < t.size(); ++i) {
      row(x, i, &g);
      J.row(static_cast<Eigen::Index>(i)) = g;
    }
    return true;
  }
};

struct DecayNormal {
  Decay d;
  int num_residuals() const { return d.num_residuals(); }
  bool cost(const Eigen::VectorXd& x, double& c) const {
    c = 0.0;
    for (size_t i = 0; i < d.t.size(); ++i) c += 0.5 * std::pow(d.row(x, i, nullptr), 2);
    return true;
  }
  bool normal_equations(const Eigen::VectorXd& x, Eigen::MatrixXd& JtJ, Eigen::VectorXd& Jtr, double& c) const {
    JtJ = Eigen::MatrixXd::Zero(3, 3);
    Jtr = Eigen::VectorXd::Zero(3);
    c = 0.0;
    Eigen::MatrixXd Jb(16, 3);
    Eigen::VectorXd rb(16);
    for (size_t i0 = 0; i0 < d.t.size(); i0 += 16) {
      const size_t i1 = std::min(d.t.size(), i0 + 16);
      const Eigen::Index k = static_cast<Eigen::Index>(i1 - i0);
      Eigen::RowVector3d g;
      for (size_t i = i0; i < i1; ++i) {
        rb(static_cast<Eigen::Index>(i - i0)) = d.row(x, i, &g);
        Jb.row(static_cast<Eigen::Index>(i - i0)) = g;
      }
      JtJ += Jb.topRows(k).transpose() * Jb.topRows(k);
      Jtr += Jb.topRows(k).transpose() * rb.head(k);
      c += 0.5 * rb.head(k).squaredNorm();
    }
    return true;
  }
};

}  // namespace

TEST(LeastSquares, NormalEquationsFromACallbackMatchTheDensePath) {
  for (const lsq::LinearSolver ls : {lsq::LinearSolver::Svd, lsq::LinearSolver::Cholesky}) {
    for (const lsq::Method m : {lsq::Method::LevenbergMarquardt, lsq::Method::GaussNewton}) {
      lsq::Options o;
      o.linear_solver = ls;
      o.method = m;
      Eigen::VectorXd xd(3), xn(3);
      xd << 1.0, 0.5, 0.0;
      xn = xd;
      std::vector<double> costs_d, costs_n;
      o.on_iteration = [&](const lsq::Iteration& it) { costs_d.push_back(it.cost); };
      const lsq::Summary sd = lsq::solve(Decay{}, xd, o);
      o.on_iteration = [&](const lsq::Iteration& it) { costs_n.push_back(it.cost); };
      const lsq::Summary sn = lsq::solve(DecayNormal{}, xn, o);
      ASSERT_EQ(sd.termination, lsq::Termination::Converged);
      EXPECT_EQ(sn.termination, sd.termination);
      EXPECT_EQ(sn.iterations, sd.iterations);
      EXPECT_NEAR(sn.final_cost, sd.final_cost, 1e-12);
      for (Eigen::Index j = 0; j < 3; ++j) EXPECT_NEAR(xn(j), xd(j), 1e-10) << j;
      ASSERT_EQ(costs_n.size(), costs_d.size());
      for (size_t k = 0; k < costs_d.size(); ++k) EXPECT_NEAR(costs_n[k], costs_d[k], 1e-10 * (1.0 + costs_d[k]));
      EXPECT_NEAR(xd(1), 0.7, 0.01);  // the generator's rate
    }
  }
}

// The shared least-squares solver against closed forms: a linear fit (one
// Gauss-Newton step is exact), Rosenbrock's valley (known minimum), a
// fixed-size circle fit (no heap), a rank-deficient problem under SVD.
#include "pivot/kinematics/least_squares.hpp"

#include <gtest/gtest.h>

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

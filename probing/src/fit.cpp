#include "pivot/probing/fit.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "pivot/kinematics/least_squares.hpp"

namespace pivot::probe {

namespace {

constexpr int kMaxIterations = 100;
constexpr int kBacktrackingTries = 30;  // the full step and 29 halvings
// Points spanning less than this fraction of their largest extent in some
// direction count as coplanar (sphere) / collinear (circle).
constexpr double kFlatRatio = 1e-9;

Eigen::Vector3d mean_of(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : pts) m += p;
  return m / static_cast<double>(pts.size());
}

/// The geometric fit of a hypersphere of dimension D (2: circle, 3: sphere)
/// through points x (already centred, D x n), unknowns (c, r): residuals
/// |x_i - c| - r.
template <int D>
struct HypersphereProblem {
  const Eigen::Matrix<double, D, Eigen::Dynamic>& x;
  mutable bool degenerate = false;  // a point at the centre: no Jacobian there

  int num_residuals() const { return static_cast<int>(x.cols()); }
  bool residual(const Eigen::VectorXd& p, Eigen::VectorXd& f) const {
    f.resize(x.cols());
    for (Eigen::Index i = 0; i < x.cols(); ++i) f(i) = (x.col(i) - p.template head<D>()).norm() - p(D);
    return true;
  }
  bool jacobian(const Eigen::VectorXd& p, Eigen::MatrixXd& J) const {
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      const Eigen::Matrix<double, D, 1> d = x.col(i) - p.template head<D>();
      const double rho = d.norm();
      if (!(rho > 0.0)) {
        degenerate = true;
        return false;
      }
      J.block(i, 0, 1, D) = -d.transpose() / rho;
      J(i, D) = -1.0;
    }
    return true;
  }
};

/// Minimises sum (|x_i - c| - r)^2 from (c, r) on the shared solver
/// (kin::lsq): Gauss-Newton steps by QR of the Jacobian, halved until the
/// cost does not rise; stops when a step is below 1e-15 max(1, r).
/// `iterations`: the steps computed (the last may have been refused).
/// Returns false on a degenerate configuration (a point at the centre).
template <int D>
bool refine(const Eigen::Matrix<double, D, Eigen::Dynamic>& x, Eigen::Matrix<double, D, 1>& c, double& r,
            int& iterations, double& rms) {
  HypersphereProblem<D> problem{x};
  Eigen::VectorXd p(D + 1);
  p << c, r;
  kin::lsq::Options o;
  o.method = kin::lsq::Method::GaussNewton;
  o.linear_solver = kin::lsq::LinearSolver::Qr;
  o.scale_columns = false;
  o.max_iterations = kMaxIterations;
  o.backtracking_tries = kBacktrackingTries;
  const double scale = std::max(1.0, r);
  o.converged = [scale](const kin::lsq::Iteration& it) { return it.step_norm <= 1e-15 * scale; };
  const kin::lsq::Summary s = kin::lsq::solve(problem, p, o);
  if (problem.degenerate || !s.usable()) return false;
  iterations = s.iterations + (s.termination == kin::lsq::Termination::NoProgress ? 1 : 0);
  c = p.template head<D>();
  r = p(D);
  rms = std::sqrt(2.0 * s.final_cost / static_cast<double>(x.cols()));
  return r > 0.0 && std::isfinite(r) && c.allFinite();
}

}  // namespace

Eigen::Matrix3d rot_y(double b_rad) {
  const double cb = std::cos(b_rad), sb = std::sin(b_rad);
  Eigen::Matrix3d R;
  R << cb, 0.0, sb, 0.0, 1.0, 0.0, -sb, 0.0, cb;
  return R;
}

Eigen::Matrix3d rot_z(double c_rad) {
  const double cc = std::cos(c_rad), sc = std::sin(c_rad);
  Eigen::Matrix3d R;
  R << cc, -sc, 0.0, sc, cc, 0.0, 0.0, 0.0, 1.0;
  return R;
}

SphereFit fit_sphere(const std::vector<Eigen::Vector3d>& pts) {
  SphereFit out;
  const Eigen::Index n = static_cast<Eigen::Index>(pts.size());
  if (n < 4) return out;
  const Eigen::Vector3d m = mean_of(pts);
  Eigen::Matrix<double, 3, Eigen::Dynamic> x(3, n);
  for (Eigen::Index i = 0; i < n; ++i) x.col(i) = pts[static_cast<size_t>(i)] - m;
  if (!x.allFinite()) return out;
  const Eigen::JacobiSVD<Eigen::MatrixXd> spread(x.transpose());
  const Eigen::Vector3d sv = spread.singularValues();
  if (!(sv(0) > 0.0) || sv(2) <= kFlatRatio * sv(0)) return out;  // coplanar

  // Algebraic: |x|^2 = 2 c.x + k, k = r^2 - |c|^2 (centred coordinates).
  Eigen::MatrixXd A(n, 4);
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    A.block(i, 0, 1, 3) = 2.0 * x.col(i).transpose();
    A(i, 3) = 1.0;
    y(i) = x.col(i).squaredNorm();
  }
  const Eigen::Vector4d s = A.colPivHouseholderQr().solve(y);
  Eigen::Vector3d c = s.head<3>();
  const double r2 = s(3) + c.squaredNorm();
  if (!(r2 > 0.0) || !s.allFinite()) return out;
  double r = std::sqrt(r2);
  double rms = 0.0;
  if (!refine<3>(x, c, r, out.iterations, rms)) return out;
  out.ok = true;
  out.centre = m + c;
  out.radius_mm = r;
  out.rms_mm = rms;
  return out;
}

CircleFit fit_circle(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& normal) {
  const double nn = normal.norm();
  if (!(nn > 0.0) || !std::isfinite(nn))
    throw std::invalid_argument("fit_circle: normal must be a non-zero finite vector");
  CircleFit out;
  out.normal = normal / nn;
  const Eigen::Index n = static_cast<Eigen::Index>(pts.size());
  if (n < 3) return out;
  const Eigen::Vector3d m = mean_of(pts);
  const Eigen::Vector3d ax = out.normal.unitOrthogonal();
  const Eigen::Vector3d ay = out.normal.cross(ax);
  Eigen::Matrix<double, 2, Eigen::Dynamic> x(2, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d d = pts[static_cast<size_t>(i)] - m;
    x(0, i) = d.dot(ax);
    x(1, i) = d.dot(ay);
  }
  if (!x.allFinite()) return out;
  const Eigen::JacobiSVD<Eigen::MatrixXd> spread(x.transpose());
  const Eigen::Vector2d sv = spread.singularValues();
  if (!(sv(0) > 0.0) || sv(1) <= kFlatRatio * sv(0)) return out;  // collinear

  // Kasa: |x|^2 = 2 c.x + k.
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    A.block(i, 0, 1, 2) = 2.0 * x.col(i).transpose();
    A(i, 2) = 1.0;
    y(i) = x.col(i).squaredNorm();
  }
  const Eigen::Vector3d s = A.colPivHouseholderQr().solve(y);
  Eigen::Vector2d c = s.head<2>();
  const double r2 = s(2) + c.squaredNorm();
  if (!(r2 > 0.0) || !s.allFinite()) return out;
  double r = std::sqrt(r2);
  double rms = 0.0;
  if (!refine<2>(x, c, r, out.iterations, rms)) return out;
  out.ok = true;
  out.centre = m + c(0) * ax + c(1) * ay;
  out.radius_mm = r;
  out.rms_mm = rms;
  return out;
}

LocationEstimate estimate_bc_location(const std::vector<double>& b_rad, const std::vector<double>& c_rad,
                                      const std::vector<Eigen::Vector3d>& e) {
  if (b_rad.size() != e.size() || c_rad.size() != e.size())
    throw std::invalid_argument("estimate_bc_location: sizes differ: b " + std::to_string(b_rad.size()) + ", c " +
                                std::to_string(c_rad.size()) + ", e " + std::to_string(e.size()));
  LocationEstimate out;
  if (e.empty()) return out;
  const Eigen::Index n = static_cast<Eigen::Index>(e.size());
  constexpr int kP = 7;  // dx0b, dz0b, dx0c, dy0c, kx, ky, kz
  Eigen::MatrixXd A(3 * n, kP);
  Eigen::VectorXd y(3 * n);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (Eigen::Index i = 0; i < n; ++i) {
    const size_t k = static_cast<size_t>(i);
    const Eigen::Matrix3d Ry = rot_y(b_rad[k]);
    const Eigen::Matrix3d MB = I - Ry;
    const Eigen::Matrix3d MC = Ry * (I - rot_z(c_rad[k]));
    A.block(3 * i, 0, 3, 1) = MB.col(0);
    A.block(3 * i, 1, 3, 1) = MB.col(2);
    A.block(3 * i, 2, 3, 1) = MC.col(0);
    A.block(3 * i, 3, 3, 1) = MC.col(1);
    A.block(3 * i, 4, 3, 3) = I;
    y.segment<3>(3 * i) = e[k];
  }
  if (!A.allFinite() || !y.allFinite()) return out;

  // Column scaling makes the rank threshold independent of units/angles.
  Eigen::VectorXd norms = A.colwise().norm().transpose();
  Eigen::VectorXd inv(kP);
  for (int j = 0; j < kP; ++j) inv(j) = norms(j) > 0.0 ? 1.0 / norms(j) : 0.0;
  const Eigen::MatrixXd As = A * inv.asDiagonal();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(As, Eigen::ComputeThinU | Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  const Eigen::MatrixXd& V = svd.matrixV();
  const Eigen::MatrixXd& U = svd.matrixU();
  const double smax = s(0);
  int rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (smax > 0.0 && s(i) > 1e-9 * smax) ++rank;
  out.rank = rank;
  out.dof = static_cast<int>(3 * n) - rank;

  Eigen::VectorXd xs = Eigen::VectorXd::Zero(kP);
  for (int i = 0; i < rank; ++i) xs += V.col(i) * (U.col(i).dot(y) / s(i));
  const Eigen::VectorXd x = inv.asDiagonal() * xs;
  const Eigen::VectorXd res = y - A * x;
  const double rss = res.squaredNorm();
  out.residual_rms_mm = std::sqrt(rss / static_cast<double>(3 * n));
  const std::optional<double> sigma2 = out.dof > 0 ? std::optional<double>(rss / out.dof) : std::nullopt;

  auto estimate = [&](int j) -> std::optional<Estimated> {
    if (norms(j) == 0.0) return std::nullopt;
    double null_part = 0.0;
    for (int i = rank; i < kP; ++i) null_part += V(j, i) * V(j, i);
    if (std::sqrt(null_part) > 1e-6) return std::nullopt;
    Estimated est;
    est.value_mm = x(j);
    if (sigma2) {
      double v = 0.0;
      for (int i = 0; i < rank; ++i) v += (V(j, i) / s(i)) * (V(j, i) / s(i));
      est.std_uncertainty_mm = std::sqrt(*sigma2 * v) * inv(j);
    }
    return est;
  };
  out.dx0b = estimate(0);
  out.dz0b = estimate(1);
  out.dx0c = estimate(2);
  out.dy0c = estimate(3);
  out.offset = x.tail<3>();
  out.ok = true;
  return out;
}

std::vector<double> distance_from_mean(const std::vector<Eigen::Vector3d>& e) {
  std::vector<double> d;
  if (e.empty()) return d;
  const Eigen::Vector3d m = mean_of(e);
  d.reserve(e.size());
  for (const Eigen::Vector3d& v : e) d.push_back((v - m).norm());
  return d;
}

}  // namespace pivot::probe

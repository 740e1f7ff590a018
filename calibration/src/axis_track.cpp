// Axis-track fit: rigid-body circle model per joint, Levenberg-Marquardt on
// Eigen, leave-one-pose-out selection of effects (see axis_track.hpp).

#include "pivot/calibration/axis_track.hpp"
#include "pivot/kinematics/least_squares.hpp"
#include "pivot/kinematics/units.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

namespace pivot::calib {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDegPerRad = kin::units::kDegPerRad;

enum class Component { Angle, Axial, RadialBody, Tilt1, Tilt2, Elbow };
enum class Basis { Theta, Theta2, Sin, Cos, Gravity, ElbowGravity };

struct Term {
  EffectFamily family;
  Component component;
  Basis basis;
  std::string name;
  std::string unit;
  double to_unit;  // internal (mm, rad) -> unit
};

std::vector<Term> terms_of(EffectFamily f) {
  switch (f) {
    case EffectFamily::AngleScale:
      return {{f, Component::Angle, Basis::Theta, "angle.scale", "urad/rad", 1e6}};
    case EffectFamily::AngleQuadratic:
      return {{f, Component::Angle, Basis::Theta2, "angle.quadratic", "urad/rad^2", 1e6}};
    case EffectFamily::AngleHarmonic1:
      return {{f, Component::Angle, Basis::Sin, "angle.harmonic1.sin", "urad", 1e6},
              {f, Component::Angle, Basis::Cos, "angle.harmonic1.cos", "urad", 1e6}};
    case EffectFamily::AxialScale:
      return {{f, Component::Axial, Basis::Theta, "axial.scale", "um/rad", 1e3}};
    case EffectFamily::RadialScale:
      return {{f, Component::RadialBody, Basis::Theta, "radial.scale", "um/rad", 1e3}};
    case EffectFamily::TiltScale:
      return {{f, Component::Tilt1, Basis::Theta, "tilt.scale.e1", "urad/rad", 1e6},
              {f, Component::Tilt2, Basis::Theta, "tilt.scale.e2", "urad/rad", 1e6}};
    case EffectFamily::AngleGravity:
      return {{f, Component::Angle, Basis::Gravity, "angle.gravity", "urad", 1e6}};
    case EffectFamily::ElbowScale:
      return {{f, Component::Elbow, Basis::Theta, "elbow.scale", "urad/rad", 1e6}};
    case EffectFamily::ElbowGravity:
      return {{f, Component::Elbow, Basis::ElbowGravity, "elbow.gravity", "urad", 1e6}};
  }
  return {};
}

double basis_value(Basis b, double theta) {
  switch (b) {
    case Basis::Theta:
      return theta;
    case Basis::Theta2:
      return theta * theta;
    case Basis::Sin:
      return std::sin(theta);
    case Basis::Cos:
      return std::cos(theta);
    case Basis::Gravity:
    case Basis::ElbowGravity:
      return 0.0;  // needs the model; see predict()
  }
  return 0.0;
}

/// Deterministic unit vector normal to u: the world axis least aligned with
/// u, made orthogonal.
Eigen::Vector3d normal_to(const Eigen::Vector3d& u) {
  Eigen::Vector3d a = Eigen::Vector3d::UnitX();
  if (std::abs(u.y()) < std::abs(u.x()) && std::abs(u.y()) <= std::abs(u.z()))
    a = Eigen::Vector3d::UnitY();
  else if (std::abs(u.z()) < std::abs(u.x()) && std::abs(u.z()) < std::abs(u.y()))
    a = Eigen::Vector3d::UnitZ();
  return (a - a.dot(u) * u).normalized();
}

struct Model {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitZ();
  std::vector<Eigen::Vector3d> s;
  Eigen::VectorXd beta;                             // one per term, internal units
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();    // constant, not fitted
  Eigen::Vector3d elbow = Eigen::Vector3d::Zero();  // elbow axis point at theta = 0 (constant; elbow.* terms)
};

/// Unit radial direction of the SMR centroid at theta = 0 (normal to u).
Eigen::Vector3d centroid_radial(const Model& m) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : m.s) c += s - m.p;
  c -= c.dot(m.u) * m.u;
  return c.norm() > 1e-9 ? Eigen::Vector3d(c.normalized()) : normal_to(m.u);
}

// Unit radial of the SMR centroid about the elbow axis (through m.elbow, along u) at theta = 0.
Eigen::Vector3d elbow_radial(const Model& m) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : m.s) c += s - m.elbow;
  c -= c.dot(m.u) * m.u;
  return c.norm() > 1e-9 ? Eigen::Vector3d(c.normalized()) : normal_to(m.u);
}

Eigen::Vector3d predict(const Model& m, const std::vector<Term>& terms, size_t k, double theta) {
  double d_ang = 0, t_ax = 0, phi = 0;
  Eigen::Vector3d t_rad = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero();
  const Eigen::Vector3d e1 = normal_to(m.u);
  const Eigen::Vector3d e2 = m.u.cross(e1);
  Eigen::Vector3d rc = Eigen::Vector3d::Zero();
  if (!terms.empty()) rc = Eigen::AngleAxisd(theta, m.u) * centroid_radial(m);
  for (size_t j = 0; j < terms.size(); ++j) {
    double b = basis_value(terms[j].basis, theta);
    if (terms[j].basis == Basis::Gravity) b = -m.up.dot(m.u.cross(rc));
    if (terms[j].basis == Basis::ElbowGravity)
      b = -m.up.dot(m.u.cross(Eigen::Vector3d(Eigen::AngleAxisd(theta, m.u) * elbow_radial(m))));
    const double v = m.beta[static_cast<Eigen::Index>(j)] * b;
    switch (terms[j].component) {
      case Component::Angle:
        d_ang += v;
        break;
      case Component::Axial:
        t_ax += v;
        break;
      case Component::RadialBody:
        t_rad += v * rc;
        break;
      case Component::Tilt1:
        w += v * e1;
        break;
      case Component::Tilt2:
        w += v * e2;
        break;
      case Component::Elbow:
        phi += v;
        break;
    }
  }
  const Eigen::Vector3d q = Eigen::AngleAxisd(theta + d_ang, m.u) * (m.s[k] - m.p);
  const Eigen::Vector3d x = m.p + q + t_ax * m.u + w.cross(q) + t_rad;
  if (phi == 0.0) return x;
  // The elbow axis is on the upper arm: it turns with the joint.
  const Eigen::Vector3d pe = m.p + Eigen::AngleAxisd(theta, m.u) * (m.elbow - m.p);
  return pe + Eigen::AngleAxisd(phi, m.u) * (x - pe);
}

/// Parameter vector around a reference model: [du(2), dp(2), s(3K), beta].
struct Local {
  Eigen::Vector3d u0, p0, e1, e2;
  size_t smr_count = 0;
  size_t nterms = 0;
  Eigen::Index size() const { return static_cast<Eigen::Index>(4 + 3 * smr_count + nterms); }

  explicit Local(const Model& m) : u0(m.u), p0(m.p), smr_count(m.s.size()), nterms(static_cast<size_t>(m.beta.size())) {
    e1 = normal_to(u0);
    e2 = u0.cross(e1);
    up = m.up;
    elbow = m.elbow;
  }
  Eigen::VectorXd pack(const Model& m) const {
    Eigen::VectorXd x(size());
    x.head<4>().setZero();
    for (size_t k = 0; k < smr_count; ++k) x.segment<3>(static_cast<Eigen::Index>(4 + 3 * k)) = m.s[k];
    x.tail(static_cast<Eigen::Index>(nterms)) = m.beta;
    return x;
  }
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d elbow = Eigen::Vector3d::Zero();
  Model unpack(const Eigen::VectorXd& x) const {
    Model m;
    m.up = up;
    m.elbow = elbow;
    m.u = (u0 + x[0] * e1 + x[1] * e2).normalized();
    m.p = p0 + x[2] * e1 + x[3] * e2;
    m.s.resize(smr_count);
    for (size_t k = 0; k < smr_count; ++k) m.s[k] = x.segment<3>(static_cast<Eigen::Index>(4 + 3 * k));
    m.beta = x.tail(static_cast<Eigen::Index>(nterms));
    return m;
  }
};

struct Fit {
  Model model;
  Eigen::MatrixXd covariance;  // of the local parameters at the solution
  int iterations = 0;
  bool converged = false;
  double ssr = 0;
};

Eigen::VectorXd residual_vector(const Model& m, const std::vector<Term>& terms, const JointTrack& t,
                                const std::vector<size_t>& poses) {
  const size_t K = m.s.size();
  Eigen::VectorXd f(static_cast<Eigen::Index>(3 * K * poses.size()));
  Eigen::Index r = 0;
  for (size_t i : poses)
    for (size_t k = 0; k < K; ++k) {
      f.segment<3>(r) = predict(m, terms, k, t.angle_rad[i]) - t.smr_mm[i][k];
      r += 3;
    }
  return f;
}

/// The axis-track fit as a problem of the shared solver (kin::lsq) on a
/// manifold: the state is the model packed into one vector
/// [p(3), u(3), s(3K), beta], the step is Local's [du(2), dp(2), s, beta]
/// around the current model (u stays a unit vector).
struct TrackProblem {
  const Model& shape;  // sizes and the constant `up`
  const std::vector<Term>& terms;
  const JointTrack& t;
  const std::vector<size_t>& poses;
  int rows;

  Eigen::VectorXd to_vector(const Model& m) const {
    Eigen::VectorXd x(static_cast<Eigen::Index>(6 + 3 * m.s.size()) + m.beta.size());
    x.head<3>() = m.p;
    x.segment<3>(3) = m.u;
    for (size_t k = 0; k < m.s.size(); ++k) x.segment<3>(static_cast<Eigen::Index>(6 + 3 * k)) = m.s[k];
    x.tail(m.beta.size()) = m.beta;
    return x;
  }
  Model to_model(const Eigen::VectorXd& x) const {
    Model m;
    m.up = shape.up;
    m.elbow = shape.elbow;
    m.p = x.head<3>();
    m.u = x.segment<3>(3);
    m.s.resize(shape.s.size());
    for (size_t k = 0; k < m.s.size(); ++k) m.s[k] = x.segment<3>(static_cast<Eigen::Index>(6 + 3 * k));
    m.beta = x.tail(shape.beta.size());
    return m;
  }
  int num_residuals() const { return rows; }
  int tangent_size(const Eigen::VectorXd&) const { return static_cast<int>(Local(shape).size()); }
  bool plus(const Eigen::VectorXd& x, const Eigen::VectorXd& delta, Eigen::VectorXd& out) const {
    const Model m = to_model(x);
    const Local loc(m);
    out = to_vector(loc.unpack(loc.pack(m) + delta));
    return true;
  }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    r = residual_vector(to_model(x), terms, t, poses);
    return true;
  }
  /// d residual / d local parameters at x: central differences, h = 1e-6.
  bool jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    J = local_jacobian(to_model(x));
    return true;
  }
  Eigen::MatrixXd local_jacobian(const Model& m) const {
    const Local loc(m);
    const Eigen::VectorXd x0 = loc.pack(m);
    Eigen::MatrixXd J(rows, x0.size());
    for (Eigen::Index j = 0; j < x0.size(); ++j) {
      const double h = 1e-6;
      Eigen::VectorXd xp = x0, xm = x0;
      xp[j] += h;
      xm[j] -= h;
      J.col(j) = (residual_vector(loc.unpack(xp), terms, t, poses) - residual_vector(loc.unpack(xm), terms, t, poses)) /
                 (2 * h);
    }
    return J;
  }
};

/// Levenberg-Marquardt (Marquardt damping, lambda 1e-3, x10 / /10) on the
/// shared solver; the covariance of the local parameters from the final
/// Jacobian.
Fit levenberg_marquardt(Model m, const std::vector<Term>& terms, const JointTrack& t,
                        const std::vector<size_t>& poses) {
  Fit fit;
  const TrackProblem problem{m, terms, t, poses, static_cast<int>(3 * m.s.size() * poses.size())};
  Eigen::VectorXd state = problem.to_vector(m);
  kin::lsq::Options o;
  o.max_iterations = 200;
  o.initial_lambda = 1e-3;
  o.lambda_up = o.lambda_down = 10.0;
  o.min_lambda = 1e-12;
  o.max_damping_tries = 30;
  o.max_lambda = 1e300;
  o.min_column_norm = 1e-6;  // |column|^2 below 1e-12
  // Converged when the SSR gain is below 1e-14 of the SSR or the step below
  // 1e-12 (cost = SSR / 2); when no damping lowers the SSR it is at a minimum
  // to machine precision.
  o.converged = [](const kin::lsq::Iteration& it) {
    return 2.0 * it.cost_drop <= 1e-14 * std::max(2.0 * it.cost, 1e-18) || it.step_norm < 1e-12;
  };
  const kin::lsq::Summary sum = kin::lsq::solve(problem, state, o);
  fit.converged = sum.termination != kin::lsq::Termination::MaxIterations;
  // Iterations tried, as before: the accepted steps plus the one that found no descent.
  fit.iterations = sum.iterations + (sum.termination == kin::lsq::Termination::NoProgress ? 1 : 0);
  m = problem.to_model(state);
  const double ssr = 2.0 * sum.final_cost;
  const Eigen::VectorXd f = residual_vector(m, terms, t, poses);
  // Covariance at the solution (local parameters), from the final Jacobian.
  const Local loc(m);
  const Eigen::VectorXd x = loc.pack(m);
  const Eigen::MatrixXd J = problem.local_jacobian(m);
  const double dof = static_cast<double>(f.size() - x.size());
  const double s2 = dof > 0 ? ssr / dof : kNaN;
  Eigen::MatrixXd info = J.transpose() * J;
  fit.covariance = s2 * info.completeOrthogonalDecomposition().pseudoInverse();
  fit.model = m;
  fit.ssr = ssr;
  return fit;
}

/// Plane normal and circle (centre, radius) of one SMR's track.
struct CircleGuess {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(), centre = Eigen::Vector3d::Zero();
  double radius = 0;
};

CircleGuess circle_guess(const std::vector<Eigen::Vector3d>& pts) {
  CircleGuess g;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : pts) mean += x;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& x : pts) C += (x - mean) * (x - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  g.normal = es.eigenvectors().col(0);
  const Eigen::Vector3d a = es.eigenvectors().col(2), b = es.eigenvectors().col(1);
  // Kasa fit in the plane: x^2 + y^2 = 2 cx x + 2 cy y + c.
  Eigen::MatrixXd A(static_cast<Eigen::Index>(pts.size()), 3);
  Eigen::VectorXd rhs(static_cast<Eigen::Index>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    const double x = (pts[i] - mean).dot(a), y = (pts[i] - mean).dot(b);
    A.row(static_cast<Eigen::Index>(i)) << 2 * x, 2 * y, 1;
    rhs[static_cast<Eigen::Index>(i)] = x * x + y * y;
  }
  const Eigen::Vector3d sol = A.colPivHouseholderQr().solve(rhs);
  g.centre = mean + sol[0] * a + sol[1] * b;
  g.radius = std::sqrt(std::max(0.0, sol[2] + sol[0] * sol[0] + sol[1] * sol[1]));
  return g;
}

Model initial_model(const JointTrack& t, const std::vector<size_t>& poses, size_t nterms, const Eigen::Vector3d& up) {
  const size_t K = t.smr_mm.front().size();
  size_t best = 0;
  CircleGuess ref;
  for (size_t k = 0; k < K; ++k) {
    std::vector<Eigen::Vector3d> pts;
    for (size_t i : poses) pts.push_back(t.smr_mm[i][k]);
    CircleGuess g = circle_guess(pts);
    if (k == 0 || g.radius > ref.radius) {
      ref = g;
      best = k;
    }
  }
  Model m;
  m.up = up;
  m.u = ref.normal.normalized();
  m.p = ref.centre;
  // Sense: a positive joint step must turn right-handed about u.
  double vote = 0;
  for (size_t a = 0; a < poses.size(); ++a)
    for (size_t b = a + 1; b < poses.size(); ++b) {
      double d = std::remainder(t.angle_rad[poses[b]] - t.angle_rad[poses[a]], kin::units::kTwoPi);
      if (std::abs(d) < 5 * kin::units::kRadPerDeg || std::abs(d) > 175 * kin::units::kRadPerDeg) continue;
      const Eigen::Vector3d ra = t.smr_mm[poses[a]][best] - ref.centre, rb = t.smr_mm[poses[b]][best] - ref.centre;
      vote += (d > 0 ? 1.0 : -1.0) * ra.cross(rb).dot(m.u);
    }
  if (vote < 0) m.u = -m.u;
  m.s.assign(K, Eigen::Vector3d::Zero());
  for (size_t k = 0; k < K; ++k) {
    for (size_t i : poses) m.s[k] += Eigen::AngleAxisd(-t.angle_rad[i], m.u) * (t.smr_mm[i][k] - m.p);
    m.s[k] = m.p + m.s[k] / static_cast<double>(poses.size());
  }
  m.beta = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nterms));
  return m;
}

/// Axis point nearest the SMRs' centroid at theta = 0.
Eigen::Vector3d reference_point(const Model& m) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& s : m.s) c += s;
  c /= static_cast<double>(m.s.size());
  return m.p + (c - m.p).dot(m.u) * m.u;
}

ResidualComponents components(const Model& m, const std::vector<Term>& terms, size_t k, double theta,
                              const Eigen::Vector3d& measured) {
  const Eigen::Vector3d model = predict(m, terms, k, theta);
  const Eigen::Vector3d centre = m.p + (model - m.p).dot(m.u) * m.u;
  Eigen::Vector3d er = model - centre;
  if (er.norm() < 1e-9) er = normal_to(m.u);
  er.normalize();
  const Eigen::Vector3d et = m.u.cross(er);
  const Eigen::Vector3d d = (measured - model) * 1000.0;  // um
  return ResidualComponents{d.dot(er), d.dot(m.u), d.dot(et)};
}

std::vector<double> radii(const Model& m) {
  std::vector<double> r;
  for (const Eigen::Vector3d& s : m.s) r.push_back(((s - m.p) - (s - m.p).dot(m.u) * m.u).norm());
  return r;
}

/// Joint angle error [urad] from tangential residuals: least squares of
/// t_k = r_k * delta over the high-leverage SMRs.
double angle_error_urad(const std::vector<ResidualComponents>& res, const std::vector<double>& r,
                        const std::vector<bool>& low) {
  double num = 0, den = 0;
  for (size_t k = 0; k < res.size(); ++k) {
    if (low[k]) continue;
    num += r[k] * res[k].tangential_um;
    den += r[k] * r[k];
  }
  return den > 0 ? 1000.0 * num / den : kNaN;  // um/mm = mrad
}

ResidualStats stats_of(const std::vector<std::vector<ResidualComponents>>& res, const std::vector<double>& angle) {
  ResidualStats s;
  double n = 0, na = 0;
  for (const auto& pose : res)
    for (const ResidualComponents& c : pose) {
      n += 1;
      s.rms_radial_um += c.radial_um * c.radial_um;
      s.rms_axial_um += c.axial_um * c.axial_um;
      s.rms_tangential_um += c.tangential_um * c.tangential_um;
      const double l2 = c.radial_um * c.radial_um + c.axial_um * c.axial_um + c.tangential_um * c.tangential_um;
      s.rms_3d_um += l2;
      s.max_radial_um = std::max(s.max_radial_um, std::abs(c.radial_um));
      s.max_axial_um = std::max(s.max_axial_um, std::abs(c.axial_um));
      s.max_tangential_um = std::max(s.max_tangential_um, std::abs(c.tangential_um));
      s.max_3d_um = std::max(s.max_3d_um, std::sqrt(l2));
    }
  for (double a : angle)
    if (std::isfinite(a)) {
      na += 1;
      s.rms_angle_urad += a * a;
      s.max_angle_urad = std::max(s.max_angle_urad, std::abs(a));
    }
  if (n > 0) {
    s.rms_radial_um = std::sqrt(s.rms_radial_um / n);
    s.rms_axial_um = std::sqrt(s.rms_axial_um / n);
    s.rms_tangential_um = std::sqrt(s.rms_tangential_um / n);
    s.rms_3d_um = std::sqrt(s.rms_3d_um / n);
  }
  s.rms_angle_urad = na > 0 ? std::sqrt(s.rms_angle_urad / na) : kNaN;
  if (na == 0) s.max_angle_urad = kNaN;
  return s;
}

std::vector<Term> terms_for(const std::vector<EffectFamily>& families) {
  std::vector<Term> out;
  for (EffectFamily f : families)
    for (Term& t : terms_of(f)) out.push_back(std::move(t));
  return out;
}

bool degenerate(const JointTrack& t) {
  if (t.smr_mm.size() < 4 || t.angle_rad.size() != t.smr_mm.size() || t.smr_mm.front().empty()) return true;
  const auto [lo, hi] = std::minmax_element(t.angle_rad.begin(), t.angle_rad.end());
  return *hi - *lo < 1e-6;
}

}  // namespace

std::string_view family_name(EffectFamily f) {
  switch (f) {
    case EffectFamily::AngleScale:
      return "angle.scale";
    case EffectFamily::AngleQuadratic:
      return "angle.quadratic";
    case EffectFamily::AngleHarmonic1:
      return "angle.harmonic1";
    case EffectFamily::AxialScale:
      return "axial.scale";
    case EffectFamily::RadialScale:
      return "radial.scale";
    case EffectFamily::TiltScale:
      return "tilt.scale";
    case EffectFamily::AngleGravity:
      return "angle.gravity";
    case EffectFamily::ElbowScale:
      return "elbow.scale";
    case EffectFamily::ElbowGravity:
      return "elbow.gravity";
  }
  return "?";
}

int family_terms(EffectFamily f) { return static_cast<int>(terms_of(f).size()); }

ResidualComponent family_component(EffectFamily f) {
  switch (f) {
    case EffectFamily::AngleScale:
    case EffectFamily::AngleQuadratic:
    case EffectFamily::AngleHarmonic1:
    case EffectFamily::AngleGravity:
    case EffectFamily::ElbowScale:
    case EffectFamily::ElbowGravity:
      return ResidualComponent::Tangential;
    case EffectFamily::RadialScale:
      return ResidualComponent::Radial;
    case EffectFamily::AxialScale:
    case EffectFamily::TiltScale:
      return ResidualComponent::Axial;
  }
  return ResidualComponent::Tangential;
}

std::string_view component_name(ResidualComponent c) {
  switch (c) {
    case ResidualComponent::Radial:
      return "radial";
    case ResidualComponent::Axial:
      return "axial";
    case ResidualComponent::Tangential:
      return "tangential";
  }
  return "?";
}

std::vector<EffectFamily> all_families() {
  return {EffectFamily::AngleScale,   EffectFamily::AngleQuadratic, EffectFamily::AngleHarmonic1,
          EffectFamily::AngleGravity, EffectFamily::AxialScale,     EffectFamily::RadialScale,
          EffectFamily::TiltScale,    EffectFamily::ElbowScale,     EffectFamily::ElbowGravity};
}

ModelEvaluation evaluate_model(const JointTrack& track, const std::vector<EffectFamily>& families,
                               const AxisTrackOptions& options) {
  ModelEvaluation ev;
  if (degenerate(track)) return ev;
  const std::vector<Term> terms = terms_for(families);
  const size_t n = track.smr_mm.size(), K = track.smr_mm.front().size();
  std::vector<size_t> all(n);
  std::iota(all.begin(), all.end(), size_t{0});

  Model start = initial_model(track, all, terms.size(), options.up.normalized());
  if (options.elbow_point_mm) start.elbow = *options.elbow_point_mm;
  Fit fit = levenberg_marquardt(start, terms, track, all);
  const Model& m = fit.model;
  ev.iterations = fit.iterations;
  ev.converged = fit.converged;
  ev.line.direction = m.u;
  ev.line.point_mm = reference_point(m);
  ev.line.e1 = normal_to(m.u);
  const std::vector<double> r = radii(m);
  std::vector<bool> low(K);
  const Eigen::Vector3d e2 = m.u.cross(ev.line.e1);
  for (size_t k = 0; k < K; ++k) {
    low[k] = r[k] < options.low_leverage_radius_mm;
    const Eigen::Vector3d v = m.s[k] - ev.line.point_mm;
    ev.circles.push_back(SmrCircle{r[k], v.dot(m.u), std::atan2(v.dot(e2), v.dot(ev.line.e1)) * kDegPerRad, low[k]});
  }
  const Eigen::Index base = static_cast<Eigen::Index>(4 + 3 * K);
  for (size_t j = 0; j < terms.size(); ++j) {
    const Eigen::Index idx = base + static_cast<Eigen::Index>(j);
    const double sd = std::sqrt(std::max(0.0, fit.covariance(idx, idx)));
    ev.effects.push_back(AddedEffect{terms[j].name, std::string(family_name(terms[j].family)),
                                     m.beta[static_cast<Eigen::Index>(j)] * terms[j].to_unit, sd * terms[j].to_unit,
                                     terms[j].unit});
  }
  for (size_t i = 0; i < n; ++i) {
    std::vector<ResidualComponents> pose;
    for (size_t k = 0; k < K; ++k) pose.push_back(components(m, terms, k, track.angle_rad[i], track.smr_mm[i][k]));
    ev.angle_error_urad.push_back(angle_error_urad(pose, r, low));
    ev.residual.push_back(std::move(pose));
  }
  ev.in_sample = stats_of(ev.residual, ev.angle_error_urad);

  // Leave one pose out: fit the other poses (started from the full fit),
  // predict the held-out one.
  for (size_t out = 0; out < n; ++out) {
    std::vector<size_t> train;
    for (size_t i = 0; i < n; ++i)
      if (i != out) train.push_back(i);
    Fit f = levenberg_marquardt(m, terms, track, train);
    const std::vector<double> rf = radii(f.model);
    std::vector<ResidualComponents> pose;
    for (size_t k = 0; k < K; ++k)
      pose.push_back(components(f.model, terms, k, track.angle_rad[out], track.smr_mm[out][k]));
    ev.lopo_angle_error_urad.push_back(angle_error_urad(pose, rf, low));
    ev.lopo_residual.push_back(std::move(pose));
  }
  ev.lopo = stats_of(ev.lopo_residual, ev.lopo_angle_error_urad);
  return ev;
}

JointReport analyse_joint(const JointTrack& track, const AxisTrackOptions& options) {
  JointReport rep;
  rep.joint = track.joint;
  rep.lines = track.lines;
  for (double a : track.angle_rad) rep.angle_deg.push_back(a * kDegPerRad);
  rep.smr_angle_correlation = kNaN;
  rep.same_pose_repeatability_um = kNaN;
  if (degenerate(track)) {
    rep.unexplained = true;
    rep.unexplained_where = "track is degenerate (fewer than 4 poses or no motion); nothing fitted";
    return rep;
  }
  rep.before = evaluate_model(track, {}, options);
  {
    int up_steps = 0, down_steps = 0;
    for (size_t i = 1; i < track.angle_rad.size(); ++i) {
      up_steps += track.angle_rad[i] > track.angle_rad[i - 1];
      down_steps += track.angle_rad[i] < track.angle_rad[i - 1];
    }
    if (up_steps == 0 || down_steps == 0)
      rep.not_testable.push_back(
          "approach direction: every step turns the same way, so a direction-dependent error (backlash) is one "
          "constant offset, absorbed by the SMR positions");
    const double tilt_deg =
        std::acos(std::min(1.0, std::abs(rep.before.line.direction.dot(options.up.normalized())))) * kDegPerRad;
    if (tilt_deg < 5.0) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "gravity: the axis is %.2f deg from vertical, so the gravity torque about it does not change with "
                    "the angle",
                    tilt_deg);
      rep.not_testable.push_back(buf);
    }
  }

  // Is the angle residual one rigid angle error? Correlate the two
  // high-leverage SMRs with the largest radii.
  {
    std::vector<size_t> order(rep.before.circles.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return rep.before.circles[a].radius_mm > rep.before.circles[b].radius_mm; });
    if (order.size() >= 2 && !rep.before.circles[order[1]].low_leverage) {
      std::vector<double> a, b;
      for (const auto& pose : rep.before.residual) {
        a.push_back(pose[order[0]].tangential_um / rep.before.circles[order[0]].radius_mm);
        b.push_back(pose[order[1]].tangential_um / rep.before.circles[order[1]].radius_mm);
      }
      const double ma = std::accumulate(a.begin(), a.end(), 0.0) / static_cast<double>(a.size());
      const double mb = std::accumulate(b.begin(), b.end(), 0.0) / static_cast<double>(b.size());
      double sab = 0, saa = 0, sbb = 0;
      for (size_t i = 0; i < a.size(); ++i) {
        sab += (a[i] - ma) * (b[i] - mb);
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
      }
      if (saa > 0 && sbb > 0) rep.smr_angle_correlation = sab / std::sqrt(saa * sbb);
    }
  }
  // Return-to-same-pose repeatability from the raw data.
  {
    double sum = 0;
    int count = 0;
    for (size_t i = 0; i < track.angle_rad.size(); ++i)
      for (size_t j = i + 1; j < track.angle_rad.size(); ++j) {
        if (std::abs(std::remainder(track.angle_rad[i] - track.angle_rad[j], kin::units::kTwoPi)) > 1e-9) continue;
        for (size_t k = 0; k < track.smr_mm[i].size(); ++k) {
          const double d = (track.smr_mm[i][k] - track.smr_mm[j][k]).norm() * 1000.0;
          sum += d * d;
          ++count;
        }
      }
    if (count > 0) rep.same_pose_repeatability_um = std::sqrt(sum / count);
  }

  // Trace the dominant component: at each step the residual components are
  // taken in order of their LOPO RMS and only the families that act on that
  // component are tried; the best one is kept if its LOPO RMS (3-D) pays.
  std::vector<EffectFamily> chosen;
  ModelEvaluation current = rep.before;
  int used = 0;
  for (int step = 1; used < options.max_extra_terms; ++step) {
    const std::array<std::pair<double, ResidualComponent>, 3> comps{
        {{current.lopo.rms_tangential_um, ResidualComponent::Tangential},
         {current.lopo.rms_radial_um, ResidualComponent::Radial},
         {current.lopo.rms_axial_um, ResidualComponent::Axial}}};
    std::array<size_t, 3> order{0, 1, 2};
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return comps[a].first > comps[b].first; });
    bool accepted = false;
    for (size_t oi : order) {
      const ResidualComponent component = comps[oi].second;
      std::optional<ModelEvaluation> best;
      EffectFamily best_family{};
      size_t best_trial = 0;
      for (EffectFamily f : options.candidates) {
        if (family_component(f) != component) continue;
        if ((f == EffectFamily::ElbowScale || f == EffectFamily::ElbowGravity) && !options.elbow_point_mm) continue;
        if (std::find(chosen.begin(), chosen.end(), f) != chosen.end()) continue;
        if (used + family_terms(f) > options.max_extra_terms) continue;
        std::vector<EffectFamily> with = chosen;
        with.push_back(f);
        ModelEvaluation e = evaluate_model(track, with, options);
        rep.trials.push_back(CandidateTrial{step, std::string(family_name(f)), std::string(component_name(component)),
                                            e.lopo.rms_3d_um, e.in_sample.rms_3d_um, false});
        if (std::isfinite(e.lopo.rms_3d_um) && (!best || e.lopo.rms_3d_um < best->lopo.rms_3d_um)) {
          best = std::move(e);
          best_family = f;
          best_trial = rep.trials.size() - 1;
        }
      }
      if (best && best->lopo.rms_3d_um < options.lopo_gain * current.lopo.rms_3d_um) {
        rep.trials[best_trial].accepted = true;
        chosen.push_back(best_family);
        used += family_terms(best_family);
        current = std::move(*best);
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
  }
  rep.after = std::move(current);

  // Does structure remain? The radial/axial scatter is the noise floor of the
  // track; a tangential residual well above it is an angle error no
  // candidate explained.
  const ResidualStats& l = rep.after.lopo;
  const double floor_um = std::max(l.rms_radial_um, l.rms_axial_um);
  if (l.rms_tangential_um > options.unexplained_factor * floor_um) {
    rep.unexplained = true;
    size_t worst = 0;
    for (size_t i = 0; i < rep.after.lopo_angle_error_urad.size(); ++i)
      if (std::abs(rep.after.lopo_angle_error_urad[i]) > std::abs(rep.after.lopo_angle_error_urad[worst])) worst = i;
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "tangential: LOPO rms %.1f um > %.1f x radial/axial floor %.1f um; largest angle error %.0f urad "
                  "at line %d (J%d = %g deg)",
                  l.rms_tangential_um, options.unexplained_factor, floor_um,
                  rep.after.lopo_angle_error_urad.empty() ? 0.0 : rep.after.lopo_angle_error_urad[worst],
                  track.lines[worst], track.joint, rep.angle_deg[worst]);
    rep.unexplained_where = buf;
  }
  return rep;
}

std::vector<JointReport> analyse_tracks(const std::vector<JointTrack>& tracks, const AxisTrackOptions& options) {
  std::vector<JointReport> out;
  for (const JointTrack& t : tracks) out.push_back(analyse_joint(t, options));
  for (size_t a = 0; a < tracks.size(); ++a) {
    if (tracks[a].joint != 2) continue;
    for (size_t b = 0; b < tracks.size(); ++b) {
      if (tracks[b].joint != 3 || !out[b].before.converged || !out[a].before.converged) continue;
      const AxisLine& l2 = out[a].before.line;
      const AxisLine& l3 = out[b].before.line;
      if (std::abs(l2.direction.dot(l3.direction)) < 0.999) continue;
      // The J3 line was measured with J2 at start_deg[1]: bring it to J2 = 0.
      const double j2 = tracks[b].start_deg[1] * kin::units::kRadPerDeg;
      AxisTrackOptions o = options;
      o.elbow_point_mm = l2.point_mm + Eigen::AngleAxisd(-j2, l2.direction) * (l3.point_mm - l2.point_mm);
      out[a] = analyse_joint(tracks[a], o);
      break;
    }
  }
  return out;
}

}  // namespace pivot::calib

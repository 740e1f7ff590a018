// Solvers of the Exechon-type hybrid machine (closure, FK, IK): the shared
// kin::lsq solver on fixed sizes (no heap) with exact Jacobians from Eigen's
// forward-mode AutoDiffScalar of the templated geometry in hybrid.hpp.
#include "pivot/kinematics/hybrid.hpp"

#include <unsupported/Eigen/AutoDiff>

#include "pivot/kinematics/least_squares.hpp"

namespace pivot::kin::hybrid {

int find_param(std::string_view name) {
  for (int i = 0; i < kParams; ++i)
    if (kParamNames[static_cast<std::size_t>(i)] == name) return i;
  return -1;
}

Params nominal_params() {
  Params p = Params::Zero();
  p(kLam1) = 250.0;
  p(kLam2) = 250.0;
  p(kLam3) = 200.0;
  p(kLam4) = 150.0;
  p(kB1X) = -110.0;
  p(kB1Y) = -45.0;
  p(kB2Y) = 85.0;
  p(kB3X) = 110.0;
  p(kB3Y) = -45.0;
  p(kZa) = -150.0;
  return p;
}

const char* status_name(HybridStatus s) {
  switch (s) {
    case HybridStatus::Ok:
      return "ok";
    case HybridStatus::NotConverged:
      return "closure did not converge";
    case HybridStatus::JointLimit:
      return "joint outside its stroke";
    case HybridStatus::PassiveLimit:
      return "passive joint beyond its range";
    case HybridStatus::Unreachable:
      return "target unreachable";
  }
  return "?";
}

bool within_joint_limits(const Limits& l, const HybridJoints& q) {
  if (!q.allFinite()) return false;
  for (int i = 0; i < 3; ++i)
    if (q(i) < l.leg_min_mm || q(i) > l.leg_max_mm) return false;
  return q(3) >= l.a_min_rad && q(3) <= l.a_max_rad && q(4) >= l.c_min_rad && q(4) <= l.c_max_rad;
}

namespace {

using Vec3 = Eigen::Vector3d;

// A passive state for a guessed platform pose (th0, beta, O_M) with leg 2's
// gimbal angles from the direction S -> B2 (exact when f = e = 0).
Passive guess_passive(const Params& p, double th0, double beta, const Vec3& O_M) {
  const Eigen::Matrix3d Rp = detail::rx<double>(th0);
  const Vec3 local = Rp.transpose() * O_M;
  Passive s;
  s << th0, beta, local.x(), local.z(), 0.0, 0.0;
  Eigen::Matrix3d R_M;
  Vec3 O;
  platform_pose<double>(p, s, R_M, O);
  const Vec3 B2 = O + R_M * Vec3(p(kB2X), p(kB2Y), p(kB2Z));
  const Vec3 v = B2 - Vec3(0.0, p(kLam3) + p(kLam4), 0.0);
  s(4) = std::atan2(v.y(), -v.z());
  s(5) = std::atan2(-v.x(), std::hypot(v.y(), v.z()));
  return s;
}

lsq::Options tight_options(int max_iterations) {
  lsq::Options o;
  o.method = lsq::Method::LevenbergMarquardt;
  o.linear_solver = lsq::LinearSolver::Cholesky;
  o.max_iterations = max_iterations;
  o.initial_lambda = 1e-6;
  o.function_tolerance = 1e-30;
  o.parameter_tolerance = 1e-16;
  o.absolute_cost = 0.5 * 1e-13 * 1e-13;
  o.polish_steps = 1;
  return o;
}

struct ClosureProblem {
  const Params& p;
  Vec3 legs;
  int num_residuals() const { return 6; }
  bool residual(const Passive& x, Passive& r) const {
    r = closure_residual<double>(p, x, legs);
    return true;
  }
  bool jacobian(const Passive& x, Eigen::Matrix<double, 6, 6>& J) const {
    using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 6, 1>>;
    Eigen::Matrix<AD, 6, 1> xs;
    for (int i = 0; i < 6; ++i) xs(i) = AD(x(i), 6, i);
    const Eigen::Matrix<AD, 6, 1> g = closure_residual<AD>(p, xs, legs);
    for (int i = 0; i < 6; ++i) J.row(i) = g(i).derivatives().transpose();
    return true;
  }
};

bool passive_in_range(const HybridModel& m, const Passive& s) {
  const int idx[4] = {0, 1, 4, 5};
  for (int i : idx)
    if (std::abs(s(i) - m.home_passive(i)) > m.limits.passive_range_rad) return false;
  return true;
}

HybridFk solve_closure(const HybridModel& m, const HybridJoints& q, const Passive& seed) {
  HybridFk out;
  if (!q.allFinite() || !seed.allFinite()) return out;
  ClosureProblem prob{m.p, q.head<3>()};
  Passive s = seed;
  const lsq::Summary sum = lsq::solve<lsq::Sizes<6, 6>>(prob, s, tight_options(40));
  out.iterations = sum.iterations;
  const Passive g = closure_residual<double>(m.p, s, q.head<3>());
  out.closure_residual_mm = g.norm();
  out.passive = s;
  if (!sum.usable() || !(out.closure_residual_mm <= kClosureTolerance)) return out;
  wrist_tool<double>(m.p, s, q(3), q(4), out.tip, out.axis);
  out.status = HybridStatus::Ok;
  return out;
}

}  // namespace

HybridModel make_model(const Params& p, const Limits& limits) {
  HybridModel m;
  m.p = p;
  m.limits = limits;
  // Home legs: the nominal platform level, O_M 700 mm below the base origin
  // line (at y = 45 so that the hinge plane is the base XZ plane).
  const Params n = nominal_params();
  const Vec3 O_home(0.0, -(n(kB1Y) + n(kB3Y)) * 0.5, -700.0);
  const Vec3 B1 = O_home + Vec3(n(kB1X), (n(kB1Y) + n(kB3Y)) * 0.5, n(kB1Z));
  const Vec3 B3 = O_home + Vec3(n(kB3X), (n(kB1Y) + n(kB3Y)) * 0.5, n(kB3Z));
  const Vec3 B2 = O_home + Vec3(n(kB2X), n(kB2Y), n(kB2Z));
  const double L1 = (B1 - Vec3(-n(kLam1), 0, 0)).norm();
  const double L3 = (B3 - Vec3(n(kLam2), 0, 0)).norm();
  const double L2 = std::sqrt((B2 - Vec3(0, n(kLam3) + n(kLam4), 0)).squaredNorm() - n(kF) * n(kF) - n(kE) * n(kE));
  m.home << L1, L2, L3, 0.0, 0.0;
  const HybridFk h = solve_closure(m, m.home, guess_passive(p, 0.0, 0.0, O_home));
  m.home_passive = h.passive;
  return m;
}

HybridFk forward_unchecked(const HybridModel& m, const HybridJoints& q, const Passive& seed) {
  return solve_closure(m, q, seed);
}

HybridFk forward(const HybridModel& m, const HybridJoints& q, const Passive& seed) {
  if (!within_joint_limits(m.limits, q)) {
    HybridFk out;
    out.status = HybridStatus::JointLimit;
    return out;
  }
  HybridFk out = solve_closure(m, q, seed);
  if (out.status == HybridStatus::Ok && !passive_in_range(m, out.passive)) out.status = HybridStatus::PassiveLimit;
  return out;
}

HybridFk forward(const HybridModel& m, const HybridJoints& q) { return forward(m, q, m.home_passive); }

namespace {

// IK with A, C given: unknowns (s, L1, L2, L3), residuals (g, tip - target).
struct IkProblem {
  const Params& p;
  Vec3 target;
  double A, C;
  int num_residuals() const { return 9; }
  template <typename S, typename X>
  Eigen::Matrix<S, 9, 1> eval(const X& x) const {
    const Eigen::Matrix<S, 6, 1> s = x.template head<6>();
    const Eigen::Matrix<S, 3, 1> legs = x.template tail<3>();
    Eigen::Matrix<S, 9, 1> r;
    r.template head<6>() = closure_residual<S>(p, s, legs);
    Eigen::Matrix<S, 3, 1> tip, axis;
    wrist_tool<S>(p, s, S(A), S(C), tip, axis);
    r.template tail<3>() = tip - target.cast<S>();
    return r;
  }
  bool residual(const Eigen::Matrix<double, 9, 1>& x, Eigen::Matrix<double, 9, 1>& r) const {
    r = eval<double>(x);
    return true;
  }
  bool jacobian(const Eigen::Matrix<double, 9, 1>& x, Eigen::Matrix<double, 9, 9>& J) const {
    using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 9, 1>>;
    Eigen::Matrix<AD, 9, 1> xs;
    for (int i = 0; i < 9; ++i) xs(i) = AD(x(i), 9, i);
    const Eigen::Matrix<AD, 9, 1> r = eval<AD>(xs);
    for (int i = 0; i < 9; ++i) J.row(i) = r(i).derivatives().transpose();
    return true;
  }
};

// IK with the tool axis given: unknowns (s, L1..L3, A, C), residuals
// (g, tip - target, 1000 (axis - target axis)).
struct IkAxisProblem {
  const Params& p;
  Vec3 target, target_axis;
  int num_residuals() const { return 12; }
  template <typename S, typename X>
  Eigen::Matrix<S, 12, 1> eval(const X& x) const {
    const Eigen::Matrix<S, 6, 1> s = x.template head<6>();
    const Eigen::Matrix<S, 3, 1> legs = x.template segment<3>(6);
    Eigen::Matrix<S, 12, 1> r;
    r.template head<6>() = closure_residual<S>(p, s, legs);
    Eigen::Matrix<S, 3, 1> tip, axis;
    wrist_tool<S>(p, s, S(x(9)), S(x(10)), tip, axis);
    r.template segment<3>(6) = tip - target.cast<S>();
    r.template tail<3>() = (axis - target_axis.cast<S>()) * S(kClosureAngleScale);
    return r;
  }
  bool residual(const Eigen::Matrix<double, 11, 1>& x, Eigen::Matrix<double, 12, 1>& r) const {
    r = eval<double>(x);
    return true;
  }
  bool jacobian(const Eigen::Matrix<double, 11, 1>& x, Eigen::Matrix<double, 12, 11>& J) const {
    using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 11, 1>>;
    Eigen::Matrix<AD, 11, 1> xs;
    for (int i = 0; i < 11; ++i) xs(i) = AD(x(i), 11, i);
    const Eigen::Matrix<AD, 12, 1> r = eval<AD>(xs);
    for (int i = 0; i < 12; ++i) J.row(i) = r(i).derivatives().transpose();
    return true;
  }
};

// Passive seed for an IK: the closure at the seed joints, or a guess from a
// platform whose wrist reaches the target with the nominal orientation.
Passive ik_passive_seed(const HybridModel& m, const HybridJoints& seed, const Vec3& target, double A, double C) {
  if (seed.allFinite()) {
    const HybridFk f = solve_closure(m, seed, m.home_passive);
    if (f.status == HybridStatus::Ok) return f.passive;
  }
  Passive s0 = m.home_passive;
  Vec3 tip, axis;
  wrist_tool<double>(m.p, s0, A, C, tip, axis);
  Eigen::Matrix3d R_M;
  Vec3 O_M;
  platform_pose<double>(m.p, s0, R_M, O_M);
  return guess_passive(m.p, s0(0), s0(1), O_M + (target - tip));
}

HybridIk finish_ik(const HybridModel& m, HybridIk out, double residual) {
  out.residual_mm = residual;
  if (!(residual <= kClosureTolerance * 10.0)) {
    out.status = HybridStatus::Unreachable;
    return out;
  }
  if (!within_joint_limits(m.limits, out.q)) {
    out.status = HybridStatus::JointLimit;
    return out;
  }
  if (!passive_in_range(m, out.passive)) {
    out.status = HybridStatus::PassiveLimit;
    return out;
  }
  out.status = HybridStatus::Ok;
  return out;
}

}  // namespace

HybridIk inverse(const HybridModel& m, const Vec3& tip, double A, double C, const HybridJoints& seed) {
  HybridIk out;
  if (!tip.allFinite() || !std::isfinite(A) || !std::isfinite(C)) return out;
  HybridJoints sj = seed;
  sj(3) = A;
  sj(4) = C;
  const Passive s0 = ik_passive_seed(m, sj, tip, A, C);
  Eigen::Matrix<double, 9, 1> x;
  x.head<6>() = s0;
  x.tail<3>() = seed.allFinite() ? Vec3(seed.head<3>()) : Vec3(m.home.head<3>());
  IkProblem prob{m.p, tip, A, C};
  lsq::solve<lsq::Sizes<9, 9>>(prob, x, tight_options(60));
  Eigen::Matrix<double, 9, 1> r;
  prob.residual(x, r);
  out.passive = x.head<6>();
  out.q << x(6), x(7), x(8), A, C;
  return finish_ik(m, out, r.norm());
}

HybridIk inverse_axis(const HybridModel& m, const Vec3& tip, const Vec3& axis_in, const HybridJoints& seed) {
  HybridIk out;
  const double len = axis_in.norm();
  if (!tip.allFinite() || !axis_in.allFinite() || !(len > 1e-12) || !seed.allFinite()) return out;
  const Vec3 axis = axis_in / len;
  // Seed A, C from the level-platform closed form axis = (-sC sA, cC sA, -cA).
  const double A0 = std::acos(std::clamp(-axis.z(), -1.0, 1.0));
  const double C0 = std::sin(A0) > 1e-9 ? std::atan2(-axis.x(), axis.y()) : seed(4);
  // Keep C on the seed's turn (C has +-360 deg of stroke).
  const double C1 = C0 + 2.0 * M_PI * std::round((seed(4) - C0) / (2.0 * M_PI));
  HybridJoints sj = seed;
  sj(3) = A0;
  sj(4) = C1;
  const Passive s0 = ik_passive_seed(m, sj, tip, A0, C1);
  Eigen::Matrix<double, 11, 1> x;
  x.head<6>() = s0;
  x.segment<3>(6) = seed.head<3>();
  x(9) = A0;
  x(10) = C1;
  IkAxisProblem prob{m.p, tip, axis};
  lsq::solve<lsq::Sizes<12, 11>>(prob, x, tight_options(80));
  if (x(9) < 0.0) {
    // (A, C) and (-A, C + 180 deg) give the same axis: near A = 0 the solve
    // can cross over; restart on the A >= 0 branch, on the seed's C turn.
    x(9) = -x(9);
    x(10) += M_PI;
    x(10) += 2.0 * M_PI * std::round((seed(4) - x(10)) / (2.0 * M_PI));
    lsq::solve<lsq::Sizes<12, 11>>(prob, x, tight_options(80));
  }
  // C is periodic: report the turn nearest the seed (a large step near
  // A = 0 may land a turn away).
  x(10) += 2.0 * M_PI * std::round((seed(4) - x(10)) / (2.0 * M_PI));
  Eigen::Matrix<double, 12, 1> r;
  prob.residual(x, r);
  out.passive = x.head<6>();
  out.q << x(6), x(7), x(8), x(9), x(10);
  return finish_ik(m, out, r.norm());
}

Eigen::Matrix<double, 6, 6> closure_jacobian(const Params& p, const Passive& s, const Vec3& legs) {
  ClosureProblem prob{p, legs};
  Eigen::Matrix<double, 6, 6> J;
  prob.jacobian(s, J);
  return J;
}

Eigen::Matrix<double, 3, 5> tip_jacobian(const HybridModel& m, const HybridJoints& q, const Passive& s) {
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 11, 1>>;
  Eigen::Matrix<AD, 6, 1> sa;
  Eigen::Matrix<AD, 3, 1> la;
  for (int i = 0; i < 6; ++i) sa(i) = AD(s(i), 11, i);
  for (int i = 0; i < 3; ++i) la(i) = AD(q(i), 11, 6 + i);
  const AD A(q(3), 11, 9), C(q(4), 11, 10);
  const Eigen::Matrix<AD, 6, 1> g = closure_residual<AD>(m.p, sa, la);
  Eigen::Matrix<AD, 3, 1> tip, axis;
  wrist_tool<AD>(m.p, sa, A, C, tip, axis);
  Eigen::Matrix<double, 6, 11> G;
  Eigen::Matrix<double, 3, 11> T;
  for (int i = 0; i < 6; ++i) G.row(i) = g(i).derivatives().transpose();
  for (int i = 0; i < 3; ++i) T.row(i) = tip(i).derivatives().transpose();
  const Eigen::Matrix<double, 6, 5> ds_dq = -G.leftCols<6>().partialPivLu().solve(G.rightCols<5>());
  return T.rightCols<5>() + T.leftCols<6>() * ds_dq;
}

Parasitic parasitic_motion(const HybridModel& m, const HybridJoints& q) {
  Parasitic out;
  const HybridFk f = solve_closure(m, q, m.home_passive);
  out.status = f.status;
  if (f.status != HybridStatus::Ok) return out;
  Eigen::Matrix3d R_M;
  Vec3 O_M;
  platform_pose<double>(m.p, f.passive, R_M, O_M);
  out.origin_mm = O_M;
  out.th0_rad = f.passive(0);
  out.beta_rad = f.passive(1);
  out.x_mm = O_M.x();
  out.y_mm = O_M.y();
  out.gamma_rad = std::atan2(R_M(1, 0), R_M(0, 0));
  return out;
}

}  // namespace pivot::kin::hybrid

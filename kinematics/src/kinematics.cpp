// Forward and inverse kinematics of a MachineModel (see kinematics.hpp).

#include "pivot/kinematics/kinematics.hpp"
#include "pivot/kinematics/units.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "chain_impl.hpp"
#include "pivot/kinematics/least_squares.hpp"
#include "pivot/kinematics/pivot.hpp"

namespace pivot::kin {

// The chain templates live in chain_impl.hpp; these are the double versions
// every other module links against.
template Eigen::Isometry3d link_transform<double>(const Axis& a, const double& q);
template Eigen::Isometry3d machine_spindle<double>(const MachineModel& m, const Joints& q);
template Eigen::Isometry3d machine_table<double>(const MachineModel& m, const Joints& q);

namespace {

constexpr double kTwoPi = units::kTwoPi;
/// |u x v| (unit vectors) below which two directions count as parallel.
constexpr double kParallelTol = 1e-9;
/// Slack of gamma^2 (unit vectors) in Paden-Kahan subproblem 2 before the
/// tool axis counts as unreachable by the two rotaries.
constexpr double kReachTol = 1e-12;
/// Tie tolerance of the G53.1 selection rule (rad).
constexpr double kAngleTieTol = 1e-9;
/// Slack on soft limits (mm or rad), so a solution exactly on a limit passes.
constexpr double kLimitTol = 1e-9;
/// A closed-form candidate whose tip misses by more than this (mm) is not a
/// solution (too few linear axes to reach the point).
constexpr double kTipAcceptMm = 1e-6;
/// Same for the tool axis (unit vector difference); above the ~2e-9 a
/// near-singular solution keeps when its free angle comes from the seed.
constexpr double kAxisAccept = 1e-8;
/// Weight of the tool-axis residual of the numeric inverse (mm per unit of
/// axis difference), so that both parts have comparable size.
constexpr double kAxisWeightMm = 100.0;
/// Convergence of the numeric inverse on the weighted residual norm (mm).
constexpr double kNumericTolMm = 1e-10;
constexpr int kMaxIterations = 100;
/// Central-difference step of the numeric Jacobian (mm or rad).
constexpr double kJacobianStep = 1e-6;
/// Relative singular value below which the numeric Jacobian is rank
/// deficient (NearSingular).
constexpr double kSingularRatio = 1e-9;

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxAxes>;
using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxAxes, kMaxAxes>;
using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxAxes, 1>;

void check_joint_count(const MachineModel& m, const Joints& q, const char* what) {
  if (q.size() != m.axis_count())
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(m.axis_count()) + " joints, got " +
                                std::to_string(q.size()));
}

/// R_spindle_tool: z = tool direction; x is the spindle x axis made
/// orthogonal to it (spindle y if the tool lies along spindle x).
Eigen::Matrix3d spindle_tool_rotation(const Eigen::Vector3d& tool_direction) {
  const Eigen::Vector3d z = tool_direction.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z * z.x();
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - z * z.y();
  x.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

/// Tip of the tool in the spindle frame (mm).
Eigen::Vector3d spindle_tip(const MachineModel& m, double tool_length_mm) {
  return -tool_length_mm * m.tool_direction.normalized();
}

bool in_limits(const Axis& a, double q) {
  if (a.type == AxisType::Rotary && a.continuous) return true;
  return q >= a.min - kLimitTol && q <= a.max + kLimitTol;
}

bool within_limits(const MachineModel& m, const Joints& q) {
  for (int i = 0; i < m.axis_count(); ++i)
    if (!in_limits(m.axes[static_cast<size_t>(i)], q(i))) return false;
  return true;
}

/// Equivalent of `theta` (mod 2π) for axis `a`: the one nearest
/// `reference`; for a limited axis, the one inside the soft limits nearest
/// to that if the nearest one is outside.
double reduce_rotary(const Axis& a, double theta, double reference) {
  const double near = nearest_equivalent(theta, reference);
  if (in_limits(a, near)) return near;
  const double k_lo = std::ceil((a.min - kLimitTol - theta) / kTwoPi);
  const double k_hi = std::floor((a.max + kLimitTol - theta) / kTwoPi);
  if (k_lo > k_hi) return near;
  const double k_near = std::round((near - theta) / kTwoPi);
  return theta + std::clamp(k_near, k_lo, k_hi) * kTwoPi;
}

/// Paden-Kahan subproblem 1: the angle θ with Rot(w, θ) u = v, for unit w.
/// False when u or v lies on the line of w (θ is then free).
bool rotation_angle(const Eigen::Vector3d& w, const Eigen::Vector3d& u, const Eigen::Vector3d& v, double& theta) {
  const Eigen::Vector3d u_perp = u - w * w.dot(u);
  const Eigen::Vector3d v_perp = v - w * w.dot(v);
  if (u_perp.norm() < kParallelTol || v_perp.norm() < kParallelTol) return false;
  theta = std::atan2(w.dot(u_perp.cross(v_perp)), u_perp.dot(v_perp));
  return true;
}

/// Gap (mm, machine frame) between the tool tip and the table point
/// `tip_table` for joints q: zero when q puts the tip there.
Eigen::Vector3d tip_gap(const MachineModel& m, const Joints& q, const Eigen::Vector3d& tip_spindle,
                        const Eigen::Vector3d& tip_table) {
  return machine_spindle<double>(m, q) * tip_spindle - machine_table<double>(m, q) * tip_table;
}

/// With the rotaries of q fixed, sets the linear joints of both chains so
/// the tip lands on `tip_table` (least squares, smallest change from q).
/// Returns the remaining gap (mm).
double solve_linear_joints(const MachineModel& m, Joints& q, const Eigen::Vector3d& tip_spindle,
                           const Eigen::Vector3d& tip_table) {
  std::array<int, kMaxAxes> linear{};
  int count = 0;
  for (const std::vector<int>* chain : {&m.tool_chain, &m.table_chain})
    for (const int i : *chain)
      if (m.axes[static_cast<size_t>(i)].type == AxisType::Linear && count < kMaxAxes)
        linear[static_cast<size_t>(count++)] = i;
  Eigen::Vector3d gap = tip_gap(m, q, tip_spindle, tip_table);
  if (count == 0) return gap.norm();
  // With the rotaries fixed the gap is affine in the linear joints, so unit
  // differences give its matrix exactly; a second pass removes rounding.
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxAxes> A(3, count);
    for (int j = 0; j < count; ++j) {
      Joints q_step = q;
      q_step(linear[static_cast<size_t>(j)]) += 1.0;
      A.col(j) = tip_gap(m, q_step, tip_spindle, tip_table) - gap;
    }
    const Vector step = A.completeOrthogonalDecomposition().solve(-gap);
    for (int j = 0; j < count; ++j) q(linear[static_cast<size_t>(j)]) += step(j);
    gap = tip_gap(m, q, tip_spindle, tip_table);
  }
  return gap.norm();
}

/// G53.1 order (FANUC.md §3): true if `a` is preferred over `b`.
bool preferred(const Joints& a, const Joints& b, const Joints& seed, int first, int second) {
  const double move_a1 = std::abs(a(first) - seed(first));
  const double move_b1 = std::abs(b(first) - seed(first));
  if (std::abs(move_a1 - move_b1) > kAngleTieTol) return move_a1 < move_b1;
  const double move_a2 = std::abs(a(second) - seed(second));
  const double move_b2 = std::abs(b(second) - seed(second));
  if (std::abs(move_a2 - move_b2) > kAngleTieTol) return move_a2 < move_b2;
  const double zero_a1 = std::abs(nearest_equivalent(a(first), 0.0));
  const double zero_b1 = std::abs(nearest_equivalent(b(first), 0.0));
  if (std::abs(zero_a1 - zero_b1) > kAngleTieTol) return zero_a1 < zero_b1;
  const double zero_a2 = std::abs(nearest_equivalent(a(second), 0.0));
  const double zero_b2 = std::abs(nearest_equivalent(b(second), 0.0));
  if (std::abs(zero_a2 - zero_b2) > kAngleTieTol) return zero_a2 < zero_b2;
  return false;
}

}  // namespace

Eigen::Isometry3d forward(const MachineModel& m, const Joints& q, double tool_length_mm) {
  assert(q.size() == m.axis_count());
  const Eigen::Isometry3d T_machine_spindle = machine_spindle<double>(m, q);
  const Eigen::Isometry3d T_machine_table = machine_table<double>(m, q);
  Eigen::Isometry3d T_spindle_tool = Eigen::Isometry3d::Identity();
  T_spindle_tool.linear() = spindle_tool_rotation(m.tool_direction);
  T_spindle_tool.translation() = spindle_tip(m, tool_length_mm);
  return T_machine_table.inverse() * T_machine_spindle * T_spindle_tool;
}

ToolPose tool_pose(const MachineModel& m, const Joints& q, double tool_length_mm) {
  // Same as forward(), without building the tool frame's x and y.
  assert(q.size() == m.axis_count());
  const Eigen::Isometry3d T_machine_spindle = machine_spindle<double>(m, q);
  const Eigen::Isometry3d T_table_machine = machine_table<double>(m, q).inverse();
  const Eigen::Vector3d tip_machine = T_machine_spindle * spindle_tip(m, tool_length_mm);
  const Eigen::Vector3d axis_machine = T_machine_spindle.linear() * m.tool_direction;
  return ToolPose{T_table_machine * tip_machine, T_table_machine.linear() * axis_machine};
}

PoseCache::PoseCache(const MachineModel& m)
    : tool_(compile(m, m.tool_chain)),
      table_(compile(m, m.table_chain)),
      tool_direction_(m.tool_direction),
      tool_unit_(m.tool_direction.normalized()) {}

PoseCache::Chain PoseCache::compile(const MachineModel& m, const std::vector<int>& chain) {
  Chain c;
  for (const int i : chain) {
    assert(i >= 0 && i < m.axis_count() && c.count < kMaxAxes);
    const Axis& a = m.axes[static_cast<size_t>(i)];
    Link& l = c.links[static_cast<size_t>(c.count++)];
    l.axis = i;
    l.sense = a.sense;
    l.rotary = a.type == AxisType::Rotary;
    if (!l.rotary) {  // as chain_product's linear link
      l.dir = a.errors.epsilon_rad.isZero(0.0) ? detail::unit(a.direction) : detail::linear_direction(a);
    } else {  // as link_transform_impl's rotary link
      l.dir = detail::true_rotary_direction(a, l.along);
      l.point = a.point + a.errors.delta_mm;
    }
  }
  return c;
}

namespace {
/// cos and sin of `th` for the link of joint `slot`, from the memo when it
/// holds that very angle (its bits: -0 is not +0), so a hit gives what a
/// miss computes.
inline void cos_sin(double th, size_t slot, SinCosMemo* memo, double& co, double& sn) {
  if (memo && std::bit_cast<uint64_t>(memo->angle[slot]) == std::bit_cast<uint64_t>(th)) {
    co = memo->cos[slot];
    sn = memo->sin[slot];
    return;
  }
#if defined(__GLIBC__)
  // One call for both; glibc's sincos returns what its sin and cos do (0 of
  // 6e7 doubles differed, 2026-12-25), and GCC itself turns a sin and a cos
  // of one angle into it where no store comes between them.
  ::sincos(th, &sn, &co);
#else
  co = std::cos(th);
  sn = std::sin(th);
#endif
  if (memo) {
    memo->angle[slot] = th;
    memo->cos[slot] = co;
    memo->sin[slot] = sn;
  }
}

/// v turned by the angle with cosine `co` and sine `sn` about the unit `d`
/// (Rodrigues: co v + sn (d x v) + (1 - co)(d . v) d); -sn turns it back.
inline void turn(const Eigen::Vector3d& d, double co, double sn, double (&v)[3]) {
  const double k = (1.0 - co) * (d.x() * v[0] + d.y() * v[1] + d.z() * v[2]);
  const double cx = d.y() * v[2] - d.z() * v[1], cy = d.z() * v[0] - d.x() * v[2], cz = d.x() * v[1] - d.y() * v[0];
  v[0] = co * v[0] + sn * cx + k * d.x();
  v[1] = co * v[1] + sn * cy + k * d.y();
  v[2] = co * v[2] + sn * cz + k * d.z();
}
}  // namespace

ToolPose PoseCache::tool_pose(const Joints& q, double tool_length_mm, SinCosMemo* memo) const {
  // The tip and the tool axis start in the spindle frame and go through the
  // spindle chain's links from the spindle outward (the machine-to-spindle
  // transform is their product in chain order), then through the table
  // chain's links from the machine base inward, each inverted (the inverse
  // of a product is the product of the inverses, reversed). In plain
  // scalars that stay in registers: on a table-table machine the spindle
  // chain is three additions and each table rotary two turns.
  double tip[3] = {-tool_length_mm * tool_unit_.x(), -tool_length_mm * tool_unit_.y(),
                   -tool_length_mm * tool_unit_.z()};
  double axis[3] = {tool_direction_.x(), tool_direction_.y(), tool_direction_.z()};
  // Through link `l` (sign +1) or its inverse (-1): a linear link moves the
  // tip along its direction, a rotary link turns tip and axis about its true
  // line (R (x - p) + p). -(d s) and -sn are exact, so the inverse costs no
  // rounding of its own. A lambda, so that it is inlined (an out-of-line
  // helper measured +31M instructions per 100k bench blocks).
  const auto through = [&](const Link& l, double sign) {
    if (!l.rotary) {
      const double s = sign * (l.sense * q(l.axis));
      for (int i = 0; i < 3; ++i) tip[i] += l.dir[i] * s;
      return;
    }
    double co, sn;
    cos_sin(l.sense * q(l.axis) + l.along, static_cast<size_t>(l.axis), memo, co, sn);
    sn *= sign;
    for (int i = 0; i < 3; ++i) tip[i] -= l.point[i];
    turn(l.dir, co, sn, tip);
    for (int i = 0; i < 3; ++i) tip[i] += l.point[i];
    turn(l.dir, co, sn, axis);
  };
  for (int k = tool_.count - 1; k >= 0; --k) through(tool_.links[static_cast<size_t>(k)], 1.0);
  for (int k = 0; k < table_.count; ++k) through(table_.links[static_cast<size_t>(k)], -1.0);
  return ToolPose{Eigen::Vector3d(tip[0], tip[1], tip[2]), Eigen::Vector3d(axis[0], axis[1], axis[2])};
}

double place_tip(const MachineModel& m, const Eigen::Vector3d& tip_table, double tool_length_mm, Joints& q) {
  check_joint_count(m, q, "place_tip");
  return solve_linear_joints(m, q, spindle_tip(m, tool_length_mm), tip_table);
}

double nearest_equivalent(double angle, double reference) {
  return angle + kTwoPi * std::round((reference - angle) / kTwoPi);
}

int inverse_table_table(const MachineModel& m, const Eigen::Vector3d& tip_table, const Eigen::Vector3d& axis_table,
                        double tool_length_mm, const Joints& seed, std::array<IkResult, 2>& out) {
  check_joint_count(m, seed, "inverse_table_table");
  int first = -1, second = -1;
  if (!table_table_rotaries(m, first, second)) return 0;
  if (!(axis_table.norm() > 1e-12)) return 0;
  const Axis& a1 = m.axes[static_cast<size_t>(first)];
  const Axis& a2 = m.axes[static_cast<size_t>(second)];

  // R_machine_table = Rot(w1, φ1) Rot(w2, φ2) with w the true axis
  // directions and φ = sense θ + zero-position error (linear links do not
  // rotate) must map the table-frame tool axis p onto the machine tool axis
  // r: the standard subproblem 2.
  const Eigen::Vector3d r = machine_spindle<double>(m, seed).linear() * m.tool_direction.normalized();
  double along1 = 0.0, along2 = 0.0;
  const Eigen::Vector3d w1 = detail::true_rotary_direction(a1, along1);
  const Eigen::Vector3d w2 = detail::true_rotary_direction(a2, along2);
  const Eigen::Vector3d p = axis_table.normalized();
  const Eigen::Vector3d w12 = w1.cross(w2);
  if (w12.norm() < kParallelTol) return 0;

  struct Candidate {
    double phi1 = 0.0, phi2 = 0.0;
    bool free1 = false, free2 = false;
  };
  std::array<Candidate, 2> candidates{};
  int candidate_count = 0;
  if (p.cross(w2).norm() < kParallelTol) {
    // The tool axis lies on the second rotary's line: that angle does not
    // change the axis, so keep the seed's.
    Candidate c;
    c.free2 = true;
    c.phi2 = a2.sense * seed(second) + along2;
    const Eigen::Vector3d rotated = Eigen::AngleAxisd(c.phi2, w2) * p;
    if (std::abs(w1.dot(rotated) - w1.dot(r)) > kAxisAccept) return 0;
    c.free1 = !rotation_angle(w1, rotated, r, c.phi1);
    if (c.free1) c.phi1 = a1.sense * seed(first) + along1;
    candidates[static_cast<size_t>(candidate_count++)] = c;
  } else {
    const double d = w1.dot(w2);
    const double den = d * d - 1.0;
    const double alpha = (d * w2.dot(p) - w1.dot(r)) / den;
    const double beta = (d * w1.dot(r) - w2.dot(p)) / den;
    const double gamma2 = (p.squaredNorm() - alpha * alpha - beta * beta - 2.0 * alpha * beta * d) / w12.squaredNorm();
    if (gamma2 < -kReachTol) return 0;
    const double gamma = std::sqrt(std::max(gamma2, 0.0));
    const int branches = gamma > 0.0 ? 2 : 1;
    for (int k = 0; k < branches; ++k) {
      const Eigen::Vector3d mid = alpha * w1 + beta * w2 + (k == 0 ? gamma : -gamma) * w12;
      Candidate c;
      c.free2 = !rotation_angle(w2, p, mid, c.phi2);
      if (c.free2) c.phi2 = a2.sense * seed(second) + along2;
      c.free1 = !rotation_angle(w1, mid, r, c.phi1);
      if (c.free1) c.phi1 = a1.sense * seed(first) + along1;
      candidates[static_cast<size_t>(candidate_count++)] = c;
    }
  }

  const Eigen::Vector3d tip_spindle = spindle_tip(m, tool_length_mm);
  const Eigen::Vector3d axis_unit = axis_table.normalized();
  int count = 0;
  for (int k = 0; k < candidate_count; ++k) {
    const Candidate& c = candidates[static_cast<size_t>(k)];
    Joints q = seed;
    q(first) = c.free1 ? seed(first) : reduce_rotary(a1, (c.phi1 - along1) / a1.sense, seed(first));
    q(second) = c.free2 ? seed(second) : reduce_rotary(a2, (c.phi2 - along2) / a2.sense, seed(second));
    if (solve_linear_joints(m, q, tip_spindle, tip_table) > kTipAcceptMm) continue;
    const ToolPose pose = tool_pose(m, q, tool_length_mm);
    if ((pose.tip - tip_table).norm() > kTipAcceptMm || (pose.axis - axis_unit).norm() > kAxisAccept) continue;
    IkResult& result = out[static_cast<size_t>(count++)];
    result.q = q;
    result.status = !within_limits(m, q)   ? IkStatus::OutOfLimits
                    : (c.free1 || c.free2) ? IkStatus::NearSingular
                                           : IkStatus::Ok;
  }
  return count;
}

IkResult inverse(const MachineModel& m, const Eigen::Vector3d& tip_table, const Eigen::Vector3d& axis_table,
                 double tool_length_mm, const Joints& seed) {
  check_joint_count(m, seed, "inverse");
  int first = -1, second = -1;
  if (!table_table_rotaries(m, first, second)) {
    // Head-head and mixed machines: the numerical inverse from a small grid
    // of rotary seeds finds the candidate solutions; the choice follows
    // FANUC.md section 3 (G53.1): head-head like table-table (master = the
    // rotary the other rides on), mixed machines move the table rotary
    // least first, then the tool rotary, then prefer angles nearest 0.
    std::array<int, 2> rot{-1, -1};
    int nrot = 0;
    for (const std::vector<int>* chain : {&m.table_chain, &m.tool_chain})
      for (int i : *chain)
        if (m.axes[static_cast<size_t>(i)].type == AxisType::Rotary && nrot < 2) rot[static_cast<size_t>(nrot++)] = i;
    // Table rotaries are collected first (the mixed-machine rule moves the
    // table least first); on a head-head machine the tool chain's order puts
    // the master first.
    static constexpr double kGrid[] = {0.0, 0.5, -0.5, 1.5707963267948966, -1.5707963267948966, 3.141592653589793};
    IkResult best = inverse_numeric(m, tip_table, axis_table, tool_length_mm, seed);
    bool have = best.status == IkStatus::Ok || best.status == IkStatus::NearSingular;
    auto reduce = [&](Joints& q) {
      for (int k = 0; k < nrot; ++k) {
        const Axis& a = m.axes[static_cast<size_t>(rot[static_cast<size_t>(k)])];
        if (a.continuous)
          q(rot[static_cast<size_t>(k)]) =
              nearest_equivalent(q(rot[static_cast<size_t>(k)]), seed(rot[static_cast<size_t>(k)]));
      }
    };
    auto better = [&](const Joints& x, const Joints& y) {
      for (int k = 0; k < nrot; ++k) {
        const int i = rot[static_cast<size_t>(k)];
        const double dx = std::abs(x(i) - seed(i)), dy = std::abs(y(i) - seed(i));
        if (std::abs(dx - dy) > kAngleTieTol) return dx < dy;
      }
      for (int k = 0; k < nrot; ++k) {
        const int i = rot[static_cast<size_t>(k)];
        const double zx = std::abs(nearest_equivalent(x(i), 0.0)), zy = std::abs(nearest_equivalent(y(i), 0.0));
        if (std::abs(zx - zy) > kAngleTieTol) return zx < zy;
      }
      return false;
    };
    if (have) reduce(best.q);
    for (double g0 : kGrid)
      for (double g1 : kGrid) {
        if (g0 == 0.0 && g1 == 0.0) continue;
        Joints s0 = seed;
        if (nrot > 0) s0(rot[0]) += g0;
        if (nrot > 1) s0(rot[1]) += g1;
        IkResult t = inverse_numeric(m, tip_table, axis_table, tool_length_mm, s0);
        if (t.status != IkStatus::Ok && t.status != IkStatus::NearSingular) continue;
        reduce(t.q);
        if (!within_limits(m, t.q)) continue;
        if (!have || better(t.q, best.q)) {
          best = t;
          have = true;
        }
      }
    return best;
  }
  std::array<IkResult, 2> solutions;
  const int count = inverse_table_table(m, tip_table, axis_table, tool_length_mm, seed, solutions);
  if (count == 0) return IkResult{IkStatus::Unreachable, seed};
  // Solutions outside the limits only compete when nothing else is left.
  const bool any_in_limits = std::any_of(solutions.begin(), solutions.begin() + count,
                                         [](const IkResult& s) { return s.status != IkStatus::OutOfLimits; });
  int best = -1;
  for (int k = 0; k < count; ++k) {
    const IkResult& s = solutions[static_cast<size_t>(k)];
    if (any_in_limits && s.status == IkStatus::OutOfLimits) continue;
    if (best < 0 || preferred(s.q, solutions[static_cast<size_t>(best)].q, seed, first, second)) best = k;
  }
  return solutions[static_cast<size_t>(best)];
}

IkResult inverse_numeric(const MachineModel& m, const Eigen::Vector3d& tip_table, const Eigen::Vector3d& axis_table,
                         double tool_length_mm, const Joints& seed) {
  check_joint_count(m, seed, "inverse_numeric");
  const int n = m.axis_count();
  if (!(axis_table.norm() > 1e-12) || n == 0) return IkResult{IkStatus::Unreachable, seed};
  const Eigen::Vector3d axis_unit = axis_table.normalized();

  // The shared solver (least_squares.hpp) on fixed sizes: 6 residuals, at
  // most kMaxAxes unknowns, no heap. The Jacobian is the problem's own
  // central difference with a fixed step (kJacobianStep, in mm or rad,
  // not scaled by |q|), also used for the rank check below.
  struct Problem {
    const MachineModel& m;
    const Eigen::Vector3d& tip;
    const Eigen::Vector3d& axis;
    double tool_length;
    int n;
    int num_residuals() const { return 6; }
    bool residual(const Joints& q, Vector6d& r) const {
      const ToolPose pose = tool_pose(m, q, tool_length);
      r.head<3>() = pose.tip - tip;
      r.tail<3>() = kAxisWeightMm * (pose.axis - axis);
      return true;
    }
    bool jacobian(const Joints& q, Jacobian& J) const {
      J.resize(6, n);
      Vector6d rp, rm;
      for (int j = 0; j < n; ++j) {
        Joints plus = q, minus = q;
        plus(j) += kJacobianStep;
        minus(j) -= kJacobianStep;
        residual(plus, rp);
        residual(minus, rm);
        J.col(j) = (rp - rm) / (2.0 * kJacobianStep);
      }
      return true;
    }
  };
  const Problem problem{m, tip_table, axis_unit, tool_length_mm, n};

  lsq::Options options;
  options.max_iterations = kMaxIterations;
  // Levenberg-Marquardt with Marquardt (column-norm) damping, accepting only
  // steps that lower the cost.
  options.strict_decrease = true;
  options.min_lambda = 1e-12;
  options.function_tolerance = -1.0;  // only the residual tolerance ends it
  options.parameter_tolerance = -1.0;
  options.absolute_cost = 0.5 * kNumericTolMm * kNumericTolMm;
  // Reaching the tolerance is not the end: a residual of 1e-10 mm can still
  // hide joint errors of ~1e-9 (a tiny axis error times a long lever), so
  // more steps polish the solution down to rounding (3 steps at or below
  // the tolerance in all).
  options.polish_steps = 2;
  Joints q = seed;
  const lsq::Summary summary = lsq::solve<lsq::Sizes<6, Eigen::Dynamic, 6, kMaxAxes>>(problem, q, options);
  Vector6d r;
  problem.residual(q, r);
  (void)summary;
  const bool converged = r.norm() <= kNumericTolMm;
  if (!converged) return IkResult{IkStatus::Unreachable, q};

  for (int i = 0; i < n; ++i) {
    const Axis& a = m.axes[static_cast<size_t>(i)];
    if (a.type == AxisType::Rotary && a.continuous) q(i) = nearest_equivalent(q(i), seed(i));
  }
  if (!within_limits(m, q)) return IkResult{IkStatus::OutOfLimits, q};

  // A pose fixes 5 coordinates (tip, axis direction); joints on neither
  // chain do nothing and are not counted.
  int driven = 0;
  for (int i = 0; i < n; ++i) {
    const bool on_chain = std::find(m.tool_chain.begin(), m.tool_chain.end(), i) != m.tool_chain.end() ||
                          std::find(m.table_chain.begin(), m.table_chain.end(), i) != m.table_chain.end();
    if (on_chain) ++driven;
  }
  const int expected_rank = std::min(driven, 5);
  if (expected_rank > 0) {
    Jacobian J;
    problem.jacobian(q, J);
    const Eigen::JacobiSVD<Jacobian> svd(J);
    const Eigen::JacobiSVD<Jacobian>::SingularValuesType& sigma = svd.singularValues();
    if (sigma(expected_rank - 1) < kSingularRatio * sigma(0)) return IkResult{IkStatus::NearSingular, q};
  }
  return IkResult{IkStatus::Ok, q};
}

Eigen::Matrix3d tool_axis_frame(const Eigen::Vector3d& axis) { return spindle_tool_rotation(axis); }

}  // namespace pivot::kin

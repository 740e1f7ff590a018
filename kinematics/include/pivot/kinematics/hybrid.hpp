#pragma once
// The Exechon-type hybrid machine of SCIENCE.md §3.1: a 2UPR-SPR parallel
// tripod (three telescopic legs L1, L2, L3) carrying a serial C/A wrist.
// Pure functions on Eigen; the geometry is templated on the scalar (double,
// or an Eigen AutoDiffScalar for exact derivatives), the solvers are double.
//
// Frames (all mm, rad):
//   base     : X along R-T, origin at the foot of the perpendicular from S,
//              Y towards S, Z up (the legs hang towards -Z).
//   platform : M; y_M the common hinge axis of legs 1 and 3, x_M along
//              B1->B3, z_M = x_M x y_M, origin O_M on the C axis.
// Joints q = (L1, L2, L3, A, C): leg readings in mm, A and C in rad.
//
// Closure (the "six passive unknowns" form, documented in docs/hybrid.md):
//   s = (th0, beta, ox, oz, pha, phb)
//   R_M = Rx(th0) Ry(beta); O_M = Rx(th0) (ox, -yh, oz), yh = (B1Y + B3Y)/2,
//   so that legs 1 and 3 and their hinge points lie in the plane through the
//   base X line with normal y_M (the universal joints' first axes are that
//   line). Six equations:
//     g0 = |B1 - R| - l1,  g1 = |B3 - T| - l3,
//     g2..4 = O_M + R_M B2_M - (S + Rc (f, e, -l2)),  Rc = Rx(pha) Ry(phb),
//     g5 = kClosureAngleScale * (w2 . d),  w2 = R_M Rz(w2z) Ry(w2y) x_M, d = -Rc z,
//   with l_i = L_i (1 + s_i) + b_i (s_i: leg scale error, an effect outside
//   the 26 parameters, 0 on the nominal machine).
// Why the mean hinge Y: a hinge along y_M cannot hold B1 and B3 at different
// Y (the legs' plane contains both); the legs sit at the mean, so only
// B1Y + B3Y reaches the tool point; the Jacobian shows the tie.

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <string_view>

namespace pivot::kin::hybrid {

/// Parameter indices: the paper's 26 names, then effects outside them.
enum Param : int {
  kLam1,
  kLam2,
  kLam3,
  kLam4,
  kB1,
  kB2,
  kB3,
  kF,
  kE,
  kB1X,
  kB1Y,
  kB1Z,
  kB2X,
  kB2Y,
  kB2Z,
  kB3X,
  kB3Y,
  kB3Z,
  kW2y,
  kW2z,
  kRx,
  kRy,
  kC,
  kXa,
  kYa,
  kZa,
  // effects beyond the 26 (the undeclared-effect loop of issue 12 §4)
  kScale1,
  kScale2,
  kScale3,  ///< leg scale errors (dimensionless; ppm in files)
  kC0,      ///< C zero-position error (rad; deg in files)
};
inline constexpr int kPaperParams = 26;
inline constexpr int kParams = 30;

inline constexpr std::array<std::string_view, kParams> kParamNames = {
    "lam1", "lam2", "lam3", "lam4", "b1",  "b2", "b3", "f", "e",  "B1X", "B1Y", "B1Z", "B2X", "B2Y", "B2Z",
    "B3X",  "B3Y",  "B3Z",  "w2y",  "w2z", "Rx", "Ry", "c", "Xa", "Ya",  "Za",  "sL1", "sL2", "sL3", "C0"};

enum class Unit { Mm, Deg, Ppm };
/// Unit of a parameter's deviation in files, reports and JSON (internally
/// mm, rad, dimensionless).
inline Unit param_unit(int i) {
  if (i == kW2y || i == kW2z || i == kRx || i == kRy || i == kC0) return Unit::Deg;
  if (i >= kScale1 && i <= kScale3) return Unit::Ppm;
  return Unit::Mm;
}
/// Internal value per file unit (deg -> rad, ppm -> 1e-6, mm -> 1).
inline double unit_factor(int i) {
  switch (param_unit(i)) {
    case Unit::Deg:
      return M_PI / 180.0;
    case Unit::Ppm:
      return 1e-6;
    case Unit::Mm:
      return 1.0;
  }
  return 1.0;
}
/// Index of `name` in kParamNames, or -1.
int find_param(std::string_view name);

template <typename S>
using ParamVector = Eigen::Matrix<S, kParams, 1>;
using Params = ParamVector<double>;

/// Nominal absolute values of SCIENCE.md §3.1 (mm, rad): lam 250 250 200 150,
/// B1 (-110,-45,0), B2 (0,85,0), B3 (110,-45,0), Za = -150, the rest 0.
Params nominal_params();
/// The fixed A-origin drop below O_M along the C axis (not a parameter).
inline constexpr double kAOriginDrop_mm = 150.0;
/// Weight of the angular closure equation (dimensionless -> "mm").
inline constexpr double kClosureAngleScale = 1000.0;

using Passive = Eigen::Matrix<double, 6, 1>;       ///< th0, beta, ox, oz, pha, phb
using HybridJoints = Eigen::Matrix<double, 5, 1>;  ///< L1, L2, L3 (mm), A, C (rad)

struct Limits {
  double leg_min_mm = 563.0, leg_max_mm = 864.0;
  double a_min_rad = -4.0 * M_PI / 180.0, a_max_rad = 115.0 * M_PI / 180.0;
  double c_min_rad = -2.0 * M_PI, c_max_rad = 2.0 * M_PI;
  /// Passive angles (th0, beta, pha, phb) within this of their home values.
  double passive_range_rad = 35.0 * M_PI / 180.0;
};

/// An immutable hybrid machine: absolute parameters, limits and the home
/// (leg lengths with the platform level 700 mm below the base on the
/// nominal geometry, and the passive state there on this geometry).
struct HybridModel {
  Params p = nominal_params();
  Limits limits;
  HybridJoints home = HybridJoints::Zero();
  Passive home_passive = Passive::Zero();
};

/// Builds the model for absolute parameters p (computes home and its
/// passive state; home legs from the nominal level platform 700 mm down).
HybridModel make_model(const Params& p, const Limits& limits = {});

enum class HybridStatus {
  Ok,
  NotConverged,  ///< the closure (or IK) did not reach kClosureTolerance
  JointLimit,    ///< a leg, A or C outside its stroke
  PassiveLimit,  ///< a passive joint beyond its range from home
  Unreachable    ///< IK: no pose of the platform reaches the target
};
const char* status_name(HybridStatus s);

/// Closure residual tolerance (mm; the angular row is scaled to mm).
inline constexpr double kClosureTolerance = 1e-10;

// ---------------------------------------------------------------- geometry
namespace detail {
template <typename S>
Eigen::Matrix<S, 3, 3> rx(const S& a) {
  using std::cos, std::sin;
  Eigen::Matrix<S, 3, 3> m;
  m << S(1), S(0), S(0), S(0), cos(a), -sin(a), S(0), sin(a), cos(a);
  return m;
}
template <typename S>
Eigen::Matrix<S, 3, 3> ry(const S& a) {
  using std::cos, std::sin;
  Eigen::Matrix<S, 3, 3> m;
  m << cos(a), S(0), sin(a), S(0), S(1), S(0), -sin(a), S(0), cos(a);
  return m;
}
template <typename S>
Eigen::Matrix<S, 3, 3> rz(const S& a) {
  using std::cos, std::sin;
  Eigen::Matrix<S, 3, 3> m;
  m << cos(a), -sin(a), S(0), sin(a), cos(a), S(0), S(0), S(0), S(1);
  return m;
}
}  // namespace detail

/// Platform pose for passive state s: R_M (base <- platform) and O_M (base).
template <typename S, typename P, typename X>
void platform_pose(const P& p, const X& s, Eigen::Matrix<S, 3, 3>& R_M, Eigen::Matrix<S, 3, 1>& O_M) {
  const S yh = (S(p(kB1Y)) + S(p(kB3Y))) * S(0.5);
  const Eigen::Matrix<S, 3, 3> Rp = detail::rx<S>(S(s(0)));
  R_M = Rp * detail::ry<S>(S(s(1)));
  O_M = Rp * Eigen::Matrix<S, 3, 1>(S(s(2)), -yh, S(s(3)));
}

/// The six closure equations g(s; legs, p) (mm; see the header comment).
template <typename S, typename P, typename X, typename L>
Eigen::Matrix<S, 6, 1> closure_residual(const P& p, const X& s, const L& legs) {
  using V3 = Eigen::Matrix<S, 3, 1>;
  using M3 = Eigen::Matrix<S, 3, 3>;
  M3 R_M;
  V3 O_M;
  platform_pose<S>(p, s, R_M, O_M);
  const S yh = (S(p(kB1Y)) + S(p(kB3Y))) * S(0.5);
  const S l1 = S(legs(0)) * (S(1) + S(p(kScale1))) + S(p(kB1));
  const S l2 = S(legs(1)) * (S(1) + S(p(kScale2))) + S(p(kB2));
  const S l3 = S(legs(2)) * (S(1) + S(p(kScale3))) + S(p(kB3));
  const V3 B1 = O_M + R_M * V3(S(p(kB1X)), yh, S(p(kB1Z)));
  const V3 B3 = O_M + R_M * V3(S(p(kB3X)), yh, S(p(kB3Z)));
  const V3 B2 = O_M + R_M * V3(S(p(kB2X)), S(p(kB2Y)), S(p(kB2Z)));
  const V3 Rj(-S(p(kLam1)), S(0), S(0));
  const V3 Tj(S(p(kLam2)), S(0), S(0));
  const V3 Sj(S(0), S(p(kLam3)) + S(p(kLam4)), S(0));
  const M3 Rc = detail::rx<S>(S(s(4))) * detail::ry<S>(S(s(5)));
  const V3 B2leg = Sj + Rc * V3(S(p(kF)), S(p(kE)), -l2);
  const V3 w2 = R_M * detail::rz<S>(S(p(kW2z))) * detail::ry<S>(S(p(kW2y))) * V3(S(1), S(0), S(0));
  const V3 d = -(Rc.col(2));
  Eigen::Matrix<S, 6, 1> g;
  g(0) = (B1 - Rj).norm() - l1;
  g(1) = (B3 - Tj).norm() - l3;
  g.template segment<3>(2) = B2 - B2leg;
  g(5) = S(kClosureAngleScale) * w2.dot(d);
  return g;
}

/// Tool point (base, mm) and tool axis (unit, holder -> tip) of the wrist on
/// the platform pose of s at A, C (rad).
template <typename S, typename P, typename X>
void wrist_tool(const P& p, const X& s, const S& A, const S& C, Eigen::Matrix<S, 3, 1>& tip,
                Eigen::Matrix<S, 3, 1>& axis) {
  using V3 = Eigen::Matrix<S, 3, 1>;
  using M3 = Eigen::Matrix<S, 3, 3>;
  M3 R_M;
  V3 O_M;
  platform_pose<S>(p, s, R_M, O_M);
  const M3 W = R_M * detail::rx<S>(S(p(kRx))) * detail::ry<S>(S(p(kRy)));
  const M3 WC = W * detail::rz<S>(C + S(p(kC0)));
  const V3 a_origin = O_M + WC * V3(S(0), S(p(kC)), S(-kAOriginDrop_mm));
  const M3 WCA = WC * detail::rx<S>(A);
  tip = a_origin + WCA * V3(S(p(kXa)), S(p(kYa)), S(p(kZa)));
  axis = -WCA.col(2);
}

// ---------------------------------------------------------------- solvers
struct HybridFk {
  HybridStatus status = HybridStatus::NotConverged;
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();   ///< base frame, mm
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();  ///< unit, holder -> tip
  Passive passive = Passive::Zero();
  double closure_residual_mm = 0.0;
  int iterations = 0;
};

/// Solves the closure for the leg readings of q starting from `seed` (a
/// nearby passive state; home_passive when unsure) and evaluates the wrist.
/// No allocation. Joint limits are checked first (status JointLimit, no
/// solve); a converged pose beyond the passive range gives PassiveLimit with
/// the pose filled in.
HybridFk forward(const HybridModel& m, const HybridJoints& q, const Passive& seed);
/// Same from the home passive state.
HybridFk forward(const HybridModel& m, const HybridJoints& q);
/// Closure only, without limit checks (used by calibration, where a measured
/// pose is what it is): NotConverged or Ok.
HybridFk forward_unchecked(const HybridModel& m, const HybridJoints& q, const Passive& seed);

struct HybridIk {
  HybridStatus status = HybridStatus::NotConverged;
  HybridJoints q = HybridJoints::Zero();
  Passive passive = Passive::Zero();
  double residual_mm = 0.0;  ///< closure + tip (+ axis * 1000) residual norm
};

/// Leg lengths that put the tool point at `tip` (base, mm) with the wrist at
/// A, C (rad). `seed` is a nearby solution (m.home when unsure).
HybridIk inverse(const HybridModel& m, const Eigen::Vector3d& tip, double A, double C, const HybridJoints& seed);
/// Leg lengths and A, C that put the tool point at `tip` with the tool axis
/// (holder -> tip, base frame, any length) along `axis`. The A >= 0 branch
/// nearest the seed; at A = 0 C keeps the seed's value.
HybridIk inverse_axis(const HybridModel& m, const Eigen::Vector3d& tip, const Eigen::Vector3d& axis,
                      const HybridJoints& seed);

/// The platform's parasitic motion at q: with three actuated legs the
/// platform has three independent coordinates (height, th0, beta); the
/// others follow from the closure.
struct Parasitic {
  HybridStatus status = HybridStatus::NotConverged;
  Eigen::Vector3d origin_mm = Eigen::Vector3d::Zero();  ///< O_M in the base frame
  double th0_rad = 0.0;                                 ///< swing of the leg plane about base X
  double beta_rad = 0.0;                                ///< platform rotation about y_M
  double x_mm = 0.0;                                    ///< O_M.x: parasitic lateral shift along base X
  double y_mm = 0.0;                                    ///< O_M.y: parasitic shift along base Y
  double gamma_rad = 0.0;                               ///< rotation of x_M about base Z (ZYX yaw)
};
Parasitic parasitic_motion(const HybridModel& m, const HybridJoints& q);

/// d g / d s of the closure equations (6 x 6, exact: forward-mode AutoDiff).
Eigen::Matrix<double, 6, 6> closure_jacobian(const Params& p, const Passive& s, const Eigen::Vector3d& legs);
/// d tip / d q (3 x 5: mm per mm, mm per rad) at a closed pose (q, s), by the
/// implicit function theorem: dtip/dq + dtip/ds * (-(dg/ds)^-1 dg/dq).
Eigen::Matrix<double, 3, 5> tip_jacobian(const HybridModel& m, const HybridJoints& q, const Passive& s);

/// Checks only the joint strokes (no closure).
bool within_joint_limits(const Limits& l, const HybridJoints& q);

}  // namespace pivot::kin::hybrid

// Tests of pivot/kinematics/kinematics.hpp.
//
// ---------------------------------------------------------------------------
// LinuxCNC xyzbc-trt-kins -> MachineModel (used by the oracle test below).
// Derived on paper from the forward formula of xyzbc-trt-kins
// (LinuxCNC src/emc/kinematics/trtfuncs.c, xyzbc forward math); no fitting.
//
// LinuxCNC's names: con = +1 if conventional-directions else -1;
// r = (x-rot-point, y-rot-point, z-rot-point); dx = x-offset;
// dz = z-offset + tool-offset; J = the joint positions (x, y, z).
// Multiplying out Rz(con c) Ry(con b) shows that the module's forward formula
// (world_x, world_y, world_z written term by term) is
//
//   world = r + dz ez + Rz(con c) [ dx ex + Ry(con b) (J - r - (dx, 0, dz)) ].
//
// Ours: tool chain X Y Z along machine x y z (sense +1), tool along +z of the
// spindle, tip_machine = J - L ez. Table chain B then C (C rides on B), a
// rotary link being Trans(p) Rot(d, s q) Trans(-p). Inverting the table chain:
//
//   tip_table = pC + Rz(-sC c) [ (pB - pC) + Ry(-sB b) (J - L ez - pB) ].
//
// The two agree term by term with
//   sB = sC = -con      LinuxCNC's default (conventional-directions = 0) is
//                       our sense +1 (table turns right-handed about +Y / +Z
//                       for a positive command); conventional-directions = 1
//                       is the ISO 841 table sense, our sense -1;
//   B line: direction +Y through pB = (xr + x-offset, yr, zr + z-offset):
//                       x/z-offset place the B line relative to the C line;
//   C line: direction +Z through pC = (xr, yr, zr) (any z on that line);
//                       C continuous;
//   L = tool-offset     gauge point to tip along the tool (+z);
//   world = tip_table + L ez
//                       a constant translation along the table z: at b = c = 0
//                       the formula gives world = J (the gauge point: LinuxCNC's
//                       world z still carries the tool length, which the kins
//                       take out through tool-offset), while the tool tip is
//                       J - L ez. Equivalently, L = 0 with the
//                       B line raised to zr + z-offset + tool-offset gives
//                       world = tip_table exactly (also checked below).
// The tool axis in the table frame is the coefficient vector of joint z in the
// world formula: axis_table = (con cos c sin b, sin c sin b, cos b).
// The file's b and c are degrees and pass through unchanged (world_b = joint_b).
// ---------------------------------------------------------------------------

#include "pivot/kinematics/kinematics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

// The chain templates, to instantiate them for another scalar (private
// header of kinematics/, included by path on purpose).
#include "../../kinematics/src/chain_impl.hpp"

// --- allocation counter: every heap allocation in the process while counting ---
// Plain builds interpose glibc's malloc, which sees Eigen's std::malloc as
// well as operator new. Under AddressSanitizer that interposition cannot
// work (it replaces ASan's own malloc, which ASan's start-up calls before
// anything is ready: the binary crashes), so there the sanitizer's malloc
// hook counts instead (__sanitizer_install_malloc_and_free_hooks, which
// sees the same allocations). Only if neither is available does the test skip.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PIVOT_UNDER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define PIVOT_UNDER_ASAN 1
#endif
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace
#if defined(PIVOT_UNDER_ASAN)
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void count_malloc(const volatile void*, std::size_t) {
  if (g_count_allocations.load(std::memory_order_relaxed)) ++g_allocations;
}
void ignore_free(const volatile void*) {}
/// True when the hook is in place (installed once per process).
bool allocation_counter_ready() {
  static const bool installed = __sanitizer_install_malloc_and_free_hooks(count_malloc, ignore_free) != 0;
  return installed;
}
}  // namespace
#define PIVOT_COUNTS_ALLOCATIONS 1
#elif defined(__GLIBC__)
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) noexcept {
  if (g_count_allocations.load(std::memory_order_relaxed)) ++g_allocations;
  return __libc_malloc(size);
}
namespace {
bool allocation_counter_ready() { return true; }
}  // namespace
#define PIVOT_COUNTS_ALLOCATIONS 1
#endif

namespace pivot::kin {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr double kTolMm = 1e-9;
constexpr double kTolRad = 1e-9;

// --- independent rotation matrices (written out, not via AngleAxis) --------

Eigen::Matrix3d rot_x(double a) {
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return R;
}
Eigen::Matrix3d rot_y(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return R;
}
Eigen::Matrix3d rot_z(double a) {
  Eigen::Matrix3d R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}

// --- machine models ----------------------------------------------------------

Axis linear_axis(const std::string& name, const Eigen::Vector3d& direction) {
  Axis a;
  a.name = name;
  a.type = AxisType::Linear;
  a.direction = direction;
  return a;
}

Axis rotary_axis(const std::string& name, const Eigen::Vector3d& direction, const Eigen::Vector3d& point, double sense,
                 bool continuous) {
  Axis a;
  a.name = name;
  a.type = AxisType::Rotary;
  a.direction = direction;
  a.point = point;
  a.sense = sense;
  a.continuous = continuous;
  if (!continuous) {
    a.min = -120.0 * kDeg;
    a.max = 120.0 * kDeg;
  }
  return a;
}

/// X Y Z on the tool chain, first/second rotary (indices 3, 4) on the table
/// chain, second riding on the first.
MachineModel table_table(const Axis& first, const Axis& second) {
  MachineModel m;
  m.name = "table-table";
  m.kind = MachineKind::TableTable;
  m.axes = {linear_axis("X", Eigen::Vector3d::UnitX()), linear_axis("Y", Eigen::Vector3d::UnitY()),
            linear_axis("Z", Eigen::Vector3d::UnitZ()), first, second};
  m.tool_chain = {0, 1, 2};
  m.table_chain = {3, 4};
  return m;
}

/// The BC table of SCIENCE.md section 1: B about +Y through pB, C about +Z
/// through pC riding on B.
MachineModel bc_table(const Eigen::Vector3d& pB, const Eigen::Vector3d& pC, double sense = 1.0) {
  return table_table(rotary_axis("B", Eigen::Vector3d::UnitY(), pB, sense, false),
                     rotary_axis("C", Eigen::Vector3d::UnitZ(), pC, sense, true));
}

const Eigen::Vector3d kScienceB(-300.0, -200.0, -450.0);
const Eigen::Vector3d kScienceC(-300.0, -200.0, 0.0);

MachineModel science_bc() { return bc_table(kScienceB, kScienceC); }

/// AC trunnion: A about +X through (0, 0, -70), C about +Z through 0.
MachineModel ac_trunnion() {
  return table_table(rotary_axis("A", Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, -70), 1.0, false),
                     rotary_axis("C", Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero(), 1.0, true));
}

MachineModel three_axis() {
  MachineModel m;
  m.name = "mill-3axis";
  m.kind = MachineKind::ThreeAxis;
  m.axes = {linear_axis("X", Eigen::Vector3d::UnitX()), linear_axis("Y", Eigen::Vector3d::UnitY()),
            linear_axis("Z", Eigen::Vector3d::UnitZ())};
  m.tool_chain = {0, 1, 2};
  return m;
}

Joints joints(std::initializer_list<double> values) {
  Joints q(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (const double v : values) q(i++) = v;
  return q;
}

// --- random poses with a printed seed ---------------------------------------

/// Seed of the random tests: PIVOT_KIN_SEED if set, else a fixed default.
std::uint64_t test_seed() {
  if (const char* env = std::getenv("PIVOT_KIN_SEED")) return std::strtoull(env, nullptr, 10);
  return 20260901ULL;
}

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(engine_); }

 private:
  std::mt19937_64 engine_;
};

#define PIVOT_TRACE_SEED(seed)                                                                                       \
  SCOPED_TRACE("random seed " + std::to_string(seed) + " (rerun with PIVOT_KIN_SEED=" + std::to_string(seed) + ")"); \
  ::testing::Test::RecordProperty("seed", std::to_string(seed))

/// Random joints of a table-table model (x y z first second): linear in
/// +-200 mm, the limited rotary in +-(5..115) deg (away from the singular
/// 0), the continuous one anywhere in +-2 turns.
Joints random_joints(Random& rng) {
  const double first = rng.uniform(5.0, 115.0) * (rng.uniform(0, 1) < 0.5 ? -1.0 : 1.0) * kDeg;
  return joints(
      {rng.uniform(-200, 200), rng.uniform(-200, 200), rng.uniform(-200, 200), first, rng.uniform(-4 * kPi, 4 * kPi)});
}

double angle_diff(double a, double b) { return std::abs(nearest_equivalent(a - b, 0.0)); }

/// Largest joint difference, rotary continuous axes mod 2π.
double joint_distance(const MachineModel& m, const Joints& a, const Joints& b) {
  double worst = 0.0;
  for (int i = 0; i < m.axis_count(); ++i) {
    const Axis& axis = m.axes[static_cast<size_t>(i)];
    const double d =
        (axis.type == AxisType::Rotary && axis.continuous) ? angle_diff(a(i), b(i)) : std::abs(a(i) - b(i));
    worst = std::max(worst, d);
  }
  return worst;
}

// ============================================================================
// 1. Forward kinematics against SCIENCE.md section 1
// ============================================================================

/// m(b, c) = pB + Ry(b)[(pC - pB) + Rz(c)(s - pC)] (SCIENCE.md section 1).
Eigen::Vector3d science_point(const Eigen::Vector3d& pB, const Eigen::Vector3d& pC, const Eigen::Vector3d& s, double b,
                              double c) {
  return pB + rot_y(b) * ((pC - pB) + rot_z(c) * (s - pC));
}

TEST(KinematicsForward, BcTablePointMatchesScienceClosedForm) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed);
  const Eigen::Vector3d pC_offset(25.0, -10.0, 80.0);  // pC != pB case
  for (const Eigen::Vector3d& pC : {kScienceC, Eigen::Vector3d(kScienceB + pC_offset)}) {
    const MachineModel m = bc_table(kScienceB, pC);
    for (int k = 0; k < 200; ++k) {
      const Joints q = random_joints(rng);
      const Eigen::Vector3d s(rng.uniform(-500, 0), rng.uniform(-400, 0), rng.uniform(-400, 100));
      const Eigen::Vector3d expected = science_point(kScienceB, pC, s, q(3), q(4));
      const Eigen::Vector3d got = machine_table<double>(m, q) * s;
      ASSERT_LT((got - expected).norm(), kTolMm) << "q = " << q.transpose();
    }
  }
}

TEST(KinematicsForward, BcToolPoseMatchesInvertedClosedForm) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 1);
  const Eigen::Vector3d pC = kScienceB + Eigen::Vector3d(25.0, -10.0, 80.0);
  const MachineModel m = bc_table(kScienceB, pC);
  for (int k = 0; k < 200; ++k) {
    const Joints q = random_joints(rng);
    const double L = rng.uniform(0, 250);
    const double b = q(3), c = q(4);
    // The tip is at (x, y, z - L) in the machine; invert m(b, c) for s.
    const Eigen::Vector3d tip_machine(q(0), q(1), q(2) - L);
    const Eigen::Vector3d tip = pC + rot_z(-c) * ((kScienceB - pC) + rot_y(-b) * (tip_machine - kScienceB));
    const Eigen::Vector3d axis = rot_z(-c) * rot_y(-b) * Eigen::Vector3d::UnitZ();
    const ToolPose pose = tool_pose(m, q, L);
    ASSERT_LT((pose.tip - tip).norm(), kTolMm);
    ASSERT_LT((pose.axis - axis).norm(), kTolRad);
    const Eigen::Isometry3d T_table_tool = forward(m, q, L);
    ASSERT_LT((T_table_tool.translation() - tip).norm(), kTolMm);
    ASSERT_LT((T_table_tool.linear().col(2) - axis).norm(), kTolRad);
    ASSERT_NEAR(T_table_tool.linear().determinant(), 1.0, 1e-12);
  }
}

// ISO 230-7 location errors move each axis line: the true B line passes
// through pB + dB, the true C line through pC + dC (both given with all axes
// at 0). At b = c = 0 nothing moves, so SCIENCE.md's closed form with the
// true pivots and its error formula hold as written, without registration:
//   e = (I - Ry(b)) dB + Ry(b) (I - Rz(c)) dC.
TEST(KinematicsForward, LocationDeltasMatchScienceErrorFormula) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 2);
  const Eigen::Vector3d pC_offset(25.0, -10.0, 80.0);
  for (const Eigen::Vector3d& pC : {kScienceC, Eigen::Vector3d(kScienceB + pC_offset)}) {
    const MachineModel nominal = bc_table(kScienceB, pC);
    MachineModel with_errors = nominal;
    // Values of SCIENCE.md's experiment, scaled up so that the check is
    // far above rounding: B delta in x/z, C delta in x/y.
    const Eigen::Vector3d dB(0.002 * 100, 0.0, -0.003 * 100);
    const Eigen::Vector3d dC(0.004 * 100, -0.006 * 100, 0.0);
    with_errors.axes[3].errors.delta_mm = dB;
    with_errors.axes[4].errors.delta_mm = dC;
    const Joints zero = joints({0, 0, 0, 0, 0});
    ASSERT_TRUE(machine_table<double>(with_errors, zero).isApprox(Eigen::Isometry3d::Identity(), 1e-15));
    for (int k = 0; k < 200; ++k) {
      const Joints q = random_joints(rng);
      const double b = q(3), c = q(4);
      const Eigen::Vector3d s(rng.uniform(-500, 0), rng.uniform(-400, 0), rng.uniform(-400, 100));
      const Eigen::Vector3d m_true = machine_table<double>(with_errors, q) * s;
      const Eigen::Vector3d m_belief = machine_table<double>(nominal, q) * s;
      const Eigen::Vector3d e =
          (Eigen::Matrix3d::Identity() - rot_y(b)) * dB + rot_y(b) * (Eigen::Matrix3d::Identity() - rot_z(c)) * dC;
      ASSERT_LT((m_true - m_belief - e).norm(), 1e-11) << "b = " << b << " c = " << c;
      const Eigen::Vector3d m_closed = science_point(kScienceB + dB, pC + dC, s, b, c);
      ASSERT_LT((m_true - m_closed).norm(), 1e-11);
    }
  }
}

/// ISO 230-7's small-angle HTM.
Eigen::Matrix4d iso_error_matrix(const LocationErrors& e) {
  const Eigen::Vector3d& d = e.delta_mm;
  const Eigen::Vector3d& r = e.epsilon_rad;
  Eigen::Matrix4d E;
  E << 1, -r.z(), r.y(), d.x(), r.z(), 1, -r.x(), d.y(), -r.y(), r.x(), 1, d.z(), 0, 0, 0, 1;
  return E;
}

Eigen::Matrix4d homogeneous(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

/// The BC table chain with ISO 230-7's small-angle error matrices: each
/// rotation is conjugated by its axis' E (the line moved by E), and the
/// epsilon component along the axis adds to the angle (zero position).
Eigen::Vector3d iso_table_point(const MachineModel& m, double b, double c, const Eigen::Vector3d& s) {
  const Axis& B = m.axes[3];
  const Axis& C = m.axes[4];
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix4d EB = iso_error_matrix(B.errors), EC = iso_error_matrix(C.errors);
  const double b0 = B.errors.epsilon_rad.y(), c0 = C.errors.epsilon_rad.z();
  const Eigen::Matrix4d T = homogeneous(I, B.point) * EB * homogeneous(rot_y(b + b0), Eigen::Vector3d::Zero()) *
                            EB.inverse() * homogeneous(I, C.point - B.point) * EC *
                            homogeneous(rot_z(c + c0), Eigen::Vector3d::Zero()) * EC.inverse() *
                            homogeneous(I, -C.point);
  return (T * s.homogeneous()).head<3>();
}

// The rotation built from epsilon is exact; ISO 230-7's matrix is its first
// order. The two chains differ by O(|eps|^2 |r|): scaling every epsilon by 10
// scales the difference by about 100.
TEST(KinematicsForward, AngularLocationErrorsMatchIso230MatrixToFirstOrder) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 3);
  MachineModel m = bc_table(kScienceB, kScienceB + Eigen::Vector3d(25.0, -10.0, 80.0));
  const LocationErrors eB{Eigen::Vector3d(0.01, 0, -0.02), Eigen::Vector3d(2e-6, -3e-6, 1e-6)};
  const LocationErrors eC{Eigen::Vector3d(-0.015, 0.02, 0), Eigen::Vector3d(-1e-6, 2e-6, 3e-6)};
  for (int k = 0; k < 50; ++k) {
    const Joints q = random_joints(rng);
    const Eigen::Vector3d s(rng.uniform(-500, 0), rng.uniform(-400, 0), rng.uniform(-400, 100));
    std::array<double, 2> gap{};
    for (int scale = 0; scale < 2; ++scale) {
      const double f = scale == 0 ? 1.0 : 10.0;
      m.axes[3].errors = LocationErrors{eB.delta_mm, f * eB.epsilon_rad};
      m.axes[4].errors = LocationErrors{eC.delta_mm, f * eC.epsilon_rad};
      gap[static_cast<size_t>(scale)] = (machine_table<double>(m, q) * s - iso_table_point(m, q(3), q(4), s)).norm();
    }
    ASSERT_LT(gap[0], 1e-8);  // |eps|^2 |r| ~ 1e-11 * 1000 mm
    if (gap[0] > 1e-11) {     // above rounding: check the order
      ASSERT_GT(gap[1] / gap[0], 50.0);
      ASSERT_LT(gap[1] / gap[0], 200.0);
    }
  }
}

TEST(KinematicsForward, LinearSquarenessTiltsTheDirectionOfTravel) {
  Axis x = linear_axis("X", Eigen::Vector3d::UnitX());
  x.errors.epsilon_rad = Eigen::Vector3d(0, 0, 50e-6);  // X-Y squareness
  x.errors.delta_mm = Eigen::Vector3d(1.0, 2.0, 3.0);   // ignored for linear axes
  const Eigen::Isometry3d T = link_transform<double>(x, 100.0);
  EXPECT_TRUE(T.linear().isIdentity(0.0));
  const Eigen::Vector3d expected(100.0 * std::cos(50e-6), 100.0 * std::sin(50e-6), 0.0);
  EXPECT_LT((T.translation() - expected).norm(), 1e-12);
  x.sense = -1.0;
  EXPECT_LT((link_transform<double>(x, 100.0).translation() + expected).norm(), 1e-12);
}

TEST(KinematicsForward, RotaryLinkIsRotationAboutItsLine) {
  const Axis b = rotary_axis("B", Eigen::Vector3d::UnitY(), kScienceB, -1.0, false);
  const Eigen::Isometry3d T = link_transform<double>(b, 0.3);
  // Points of the line stay; sense -1 turns left-handed about +Y.
  EXPECT_LT((T * kScienceB - kScienceB).norm(), 1e-12);
  EXPECT_LT(
      (T * Eigen::Vector3d(kScienceB + Eigen::Vector3d::UnitY() * 40.0) - (kScienceB + Eigen::Vector3d::UnitY() * 40.0))
          .norm(),
      1e-12);
  EXPECT_TRUE(T.linear().isApprox(rot_y(-0.3), 1e-15));
}

// ============================================================================
// 2. AC trunnion against an independently written closed form
// ============================================================================

TEST(KinematicsForward, AcTrunnionMatchesClosedForm) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 4);
  const MachineModel m = ac_trunnion();
  for (int k = 0; k < 200; ++k) {
    const Joints q = random_joints(rng);
    const double L = rng.uniform(0, 200);
    const double a = q(3), c = q(4);
    const double ca = std::cos(a), sa = std::sin(a), cc = std::cos(c), sc = std::sin(c);
    // The tip (x, y, z - L) relative to the A line through (0, 0, -70),
    // turned back by -a about x, moved to the C line through the origin,
    // turned back by -c about z.
    const double ux = q(0), uy = q(1), uz = q(2) - L + 70.0;
    const double wx = ux, wy = ca * uy + sa * uz, wz = -sa * uy + ca * uz - 70.0;
    const Eigen::Vector3d tip(cc * wx + sc * wy, -sc * wx + cc * wy, wz);
    const Eigen::Vector3d axis(sc * sa, cc * sa, ca);
    const ToolPose pose = tool_pose(m, q, L);
    ASSERT_LT((pose.tip - tip).norm(), kTolMm) << "q = " << q.transpose();
    ASSERT_LT((pose.axis - axis).norm(), kTolRad);
    // Forward of a table point: m(a, c) = pA + Rx(a)[(pC - pA) + Rz(c)(s - pC)].
    const Eigen::Vector3d s(rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(0, 100));
    const Eigen::Vector3d pA(0, 0, -70);
    const Eigen::Vector3d m_point = pA + rot_x(a) * ((-pA) + rot_z(c) * s);
    ASSERT_LT((machine_table<double>(m, q) * s - m_point).norm(), kTolMm);
  }
}

TEST(KinematicsInverse, AcAnglesMatchIndependentFormula) {
  // axis_table = (sin c sin a, cos c sin a, cos a): a = +-acos(k),
  // c = atan2(i, j) for a > 0 and atan2(-i, -j) for a < 0.
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 5);
  const MachineModel m = ac_trunnion();
  for (int k = 0; k < 200; ++k) {
    const Joints q = random_joints(rng);
    const ToolPose pose = tool_pose(m, q, 50.0);
    const double a = std::acos(pose.axis.z());
    const std::array<std::array<double, 2>, 2> expected{
        {{a, std::atan2(pose.axis.x(), pose.axis.y())}, {-a, std::atan2(-pose.axis.x(), -pose.axis.y())}}};
    std::array<IkResult, 2> out;
    const Joints seed_q = joints({0, 0, 0, 0, 0});
    ASSERT_EQ(inverse_table_table(m, pose.tip, pose.axis, 50.0, seed_q, out), 2);
    for (const std::array<double, 2>& e : expected) {
      const bool found = std::any_of(out.begin(), out.end(), [&](const IkResult& r) {
        return std::abs(r.q(3) - e[0]) < kTolRad && angle_diff(r.q(4), e[1]) < kTolRad;
      });
      ASSERT_TRUE(found) << "a = " << e[0] << " c = " << e[1];
    }
  }
}

// ============================================================================
// 3. Round trips, closed form vs numeric, selection rule
// ============================================================================

/// Table-table models for the round trips: the SCIENCE BC (pC != pB), the AC
/// trunnion, a BC with sense -1 and ISO 230-7 errors everywhere plus a
/// tilted tool, all with the first rotary limited to +-120 deg.
std::vector<MachineModel> round_trip_models() {
  std::vector<MachineModel> models;
  models.push_back(bc_table(kScienceB, kScienceB + Eigen::Vector3d(25.0, -10.0, 80.0)));
  models.push_back(ac_trunnion());
  MachineModel e = bc_table(kScienceB, kScienceC + Eigen::Vector3d(3.0, -4.0, 0.0), -1.0);
  e.axes[0].errors.epsilon_rad = Eigen::Vector3d(0, 1e-4, -2e-4);
  e.axes[1].errors.epsilon_rad = Eigen::Vector3d(3e-4, 0, 1e-4);
  e.axes[2].errors.epsilon_rad = Eigen::Vector3d(-1e-4, 2e-4, 0);
  e.axes[3].errors = LocationErrors{Eigen::Vector3d(0.02, 0.0, -0.03), Eigen::Vector3d(1e-4, 2e-4, -3e-4)};
  e.axes[4].errors = LocationErrors{Eigen::Vector3d(0.04, -0.06, 0.0), Eigen::Vector3d(-2e-4, 1e-4, 5e-4)};
  e.tool_direction = Eigen::Vector3d(0.0, std::sin(0.2), std::cos(0.2));
  models.push_back(e);
  return models;
}

TEST(KinematicsForward, ForwardPathDoesNotAllocate) {
#if defined(PIVOT_COUNTS_ALLOCATIONS)
  if (!allocation_counter_ready()) GTEST_SKIP() << "the sanitizer runtime refused the malloc hook";
  MachineModel m = round_trip_models()[2];  // errors on every axis
  const Joints q = joints({10, -20, 30, 0.5, -2.0});
  double sink = 0.0;
  g_allocations = 0;
  g_count_allocations = true;
  for (int k = 0; k < 100; ++k) {
    sink += forward(m, q, 50.0 + k).translation().x();
    sink += tool_pose(m, q, 50.0).tip.y();
    sink += machine_spindle<double>(m, q).translation().z();
    sink += machine_table<double>(m, q).linear()(0, 1);
    sink += link_transform<double>(m.axes[3], 0.1 * k).translation().x();
    sink += PoseCache(m).tool_pose(q, 50.0 + k).tip.z();
  }
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0) << sink;
  // The counter does see heap use (the check above is not vacuous).
  g_count_allocations = true;
  const std::vector<double>* heap = new std::vector<double>(1000, sink);
  g_count_allocations = false;
  EXPECT_GE(g_allocations.load(), 2);
  delete heap;
#else
  GTEST_SKIP() << "allocation counting needs glibc's malloc or the sanitizer's malloc hook";
#endif
}

// kin::PoseCache carries the tip and the axis through the links (Rodrigues)
// where kin::tool_pose multiplies the chains' Eigen transforms: the same
// pose to rounding (1e-11 mm, 1e-14 for the unit axis; the largest
// difference seen is printed), on table-table models with and without
// location errors (tilted linear axes, tilted and shifted rotary lines,
// zero-position errors, a tilted tool direction), a head-head model
// (rotaries on the tool chain), a head-table model (one on each) and a
// three-axis one; lengths of both signs.
TEST(KinematicsForward, PoseCacheAgreesWithToolPose) {
  std::vector<MachineModel> models = round_trip_models();
  models.push_back(science_bc());
  models.push_back(three_axis());
  MachineModel hh = table_table(rotary_axis("A", Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 5, 120), 1.0, false),
                                rotary_axis("C", Eigen::Vector3d::UnitZ(), Eigen::Vector3d(1, 0, 0), -1.0, true));
  hh.kind = MachineKind::HeadHead;
  hh.tool_chain = {0, 1, 2, 4, 3};
  hh.table_chain = {};
  hh.axes[3].errors = LocationErrors{Eigen::Vector3d(0.0, 0.01, -0.02), Eigen::Vector3d(2e-4, -1e-4, 3e-4)};
  hh.axes[4].errors = LocationErrors{Eigen::Vector3d(-0.03, 0.0, 0.0), Eigen::Vector3d(1e-4, 1e-4, -2e-4)};
  models.push_back(hh);
  MachineModel ht = hh;  // B on the head, C on the table, a linear axis on each side
  ht.kind = MachineKind::HeadTable;
  ht.tool_chain = {1, 2, 3};
  ht.table_chain = {0, 4};
  models.push_back(ht);
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed);
  double worst_tip = 0.0, worst_axis = 0.0;
  for (const MachineModel& m : models) {
    SCOPED_TRACE(m.name);
    const PoseCache cache(m);
    for (int k = 0; k < 2000; ++k) {
      Joints q = Joints::Zero(m.axis_count());
      if (m.axis_count() == 5) q = random_joints(rng);
      for (int i = 0; i < 3; ++i) q(i) = rng.uniform(-300, 300);
      const double length = rng.uniform(-400, 400);
      const ToolPose want = tool_pose(m, q, length);
      const ToolPose got = cache.tool_pose(q, length);
      worst_tip = std::max(worst_tip, (got.tip - want.tip).cwiseAbs().maxCoeff());
      worst_axis = std::max(worst_axis, (got.axis - want.axis).cwiseAbs().maxCoeff());
      ASSERT_LT((got.tip - want.tip).cwiseAbs().maxCoeff(), 1e-11) << "k " << k;
      ASSERT_LT((got.axis - want.axis).cwiseAbs().maxCoeff(), 1e-14) << "k " << k;
    }
  }
  std::printf("largest difference: tip %.3g mm, axis %.3g\n", worst_tip, worst_axis);
}

// A SinCosMemo shared by the caches of two models at the same joints, and
// kept across samples, leaves every pose what the cache gives without it,
// bit for bit: the nominal model and an error model with zero-position
// errors (different angles, so misses) and without them (equal angles, so
// hits), samples that repeat a rotary position, and both signs of a zero
// angle.
TEST(KinematicsForward, SharedSinCosMemoKeepsEveryPoseExact) {
  const MachineModel nominal = science_bc();
  MachineModel offset = nominal;  // the true C line shifted: the same angles as nominal
  offset.axes[4].errors = LocationErrors{Eigen::Vector3d(0.004, -0.006, 0.0), Eigen::Vector3d::Zero()};
  MachineModel zero_error = nominal;  // EB0B / EC0C: other angles than nominal
  zero_error.axes[3].errors = LocationErrors{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 3e-4, 0.0)};
  zero_error.axes[4].errors = LocationErrors{Eigen::Vector3d(0.01, 0.0, 0.0), Eigen::Vector3d(1e-4, 0.0, -2e-4)};
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed);
  for (const MachineModel* second : {&offset, &zero_error}) {
    SCOPED_TRACE(second == &offset ? "same angles" : "zero-position errors");
    const PoseCache a(nominal), b(*second);
    SinCosMemo memo;
    Joints q = random_joints(rng);
    for (int k = 0; k < 400; ++k) {
      if (k % 3 == 0) q = random_joints(rng);         // everything moves
      if (k % 3 == 1) q(0) = rng.uniform(-200, 200);  // the rotaries stay: the memo hits
      if (k % 7 == 0) q(3) = k % 2 ? 0.0 : -0.0;      // B at +0 and -0
      const double length = rng.uniform(0, 300);
      for (const PoseCache* cache : {&a, &b}) {
        const ToolPose want = cache->tool_pose(q, length);
        const ToolPose got = cache->tool_pose(q, length, &memo);
        for (int i = 0; i < 3; ++i) {
          ASSERT_EQ(std::signbit(got.tip(i)), std::signbit(want.tip(i))) << "k " << k;
          ASSERT_EQ(got.tip(i), want.tip(i)) << "k " << k << " i " << i;
          ASSERT_EQ(got.axis(i), want.axis(i)) << "k " << k << " i " << i;
        }
      }
    }
  }
}

// The numeric inverse runs on the shared least-squares solver with fixed
// sizes (lsq::Sizes<6, Dynamic, 6, kMaxAxes>): no heap, as the forward path.
TEST(KinematicsInverse, NumericInverseDoesNotAllocate) {
#if defined(PIVOT_COUNTS_ALLOCATIONS)
  if (!allocation_counter_ready()) GTEST_SKIP() << "the sanitizer runtime refused the malloc hook";
  const MachineModel m = round_trip_models()[2];  // errors on every axis
  const Joints q = joints({10, -20, 30, 0.5, -2.0});
  const ToolPose pose = tool_pose(m, q, 80.0);
  Joints seed = q;
  seed(0) += 1.5;
  seed(3) -= 0.03;
  g_allocations = 0;
  g_count_allocations = true;
  const IkResult r = inverse_numeric(m, pose.tip, pose.axis, 80.0, seed);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  ASSERT_EQ(r.status, IkStatus::Ok);
  EXPECT_LT((r.q - q).norm(), kTolMm);
#else
  GTEST_SKIP() << "allocation counting needs glibc's malloc or the sanitizer's malloc hook";
#endif
}

TEST(KinematicsForward, ChainTemplatesInstantiateForAnotherScalar) {
  using LongJoints = Eigen::Matrix<long double, Eigen::Dynamic, 1, 0, kMaxAxes, 1>;
  const MachineModel m = round_trip_models()[2];
  const Joints q = joints({10, -20, 30, 0.5, -2.0});
  const LongJoints q_long = q.cast<long double>();
  const Eigen::Transform<long double, 3, Eigen::Isometry> T_long =
      machine_table<long double>(m, q_long) * machine_spindle<long double>(m, q_long);
  const Eigen::Isometry3d T = machine_table<double>(m, q) * machine_spindle<double>(m, q);
  EXPECT_LT((T_long.matrix().cast<double>() - T.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(KinematicsInverse, ClosedFormRoundTrip) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 6);
  for (const MachineModel& m : round_trip_models()) {
    SCOPED_TRACE(m.axes[3].name + m.axes[4].name + " sense " + std::to_string(m.axes[3].sense));
    for (int k = 0; k < 300; ++k) {
      const Joints q = random_joints(rng);
      const double L = rng.uniform(0, 250);
      const ToolPose pose = tool_pose(m, q, L);
      Joints seed_q = q;
      seed_q(3) += rng.uniform(-0.5, 0.5);
      seed_q(4) += rng.uniform(-0.5, 0.5);
      std::array<IkResult, 2> out;
      const int n = inverse_table_table(m, pose.tip, pose.axis, L, seed_q, out);
      ASSERT_EQ(n, 2) << "q = " << q.transpose();
      int matches = 0;
      for (int i = 0; i < n; ++i) {
        const IkResult& r = out[static_cast<size_t>(i)];
        // FK(IK(pose)) == pose for both solutions.
        const ToolPose back = tool_pose(m, r.q, L);
        ASSERT_LT((back.tip - pose.tip).norm(), kTolMm);
        ASSERT_LT((back.axis - pose.axis).norm(), kTolRad);
        // Continuous C is reduced to the equivalent nearest the seed.
        ASSERT_LE(std::abs(r.q(4) - seed_q(4)), kPi + 1e-12);
        if (joint_distance(m, r.q, q) < kTolMm) ++matches;
      }
      // IK(FK(q)) == q for exactly one of them.
      ASSERT_EQ(matches, 1) << "q = " << q.transpose();
      // Without errors the other one is (-b, c + π) (mirror through the C line).
      if (m.axes[3].errors.is_zero() && m.axes[4].errors.is_zero()) {
        const IkResult& other = joint_distance(m, out[0].q, q) < kTolMm ? out[1] : out[0];
        ASSERT_LT(std::abs(other.q(3) + q(3)), kTolRad);
        ASSERT_LT(angle_diff(other.q(4), q(4) + kPi), kTolRad);
      }
      // inverse() seeded near q picks q.
      const IkResult picked = inverse(m, pose.tip, pose.axis, L, seed_q);
      if (std::abs(q(3)) < 115 * kDeg) {
        ASSERT_EQ(picked.status, IkStatus::Ok);
      }
    }
  }
}

TEST(KinematicsInverse, ClosedFormAgreesWithNumeric) {
  const std::uint64_t seed = test_seed();
  PIVOT_TRACE_SEED(seed);
  Random rng(seed + 7);
  for (const MachineModel& m : round_trip_models()) {
    SCOPED_TRACE(m.axes[3].name + m.axes[4].name);
    for (int k = 0; k < 100; ++k) {
      const Joints q = random_joints(rng);
      const double L = rng.uniform(0, 250);
      const ToolPose pose = tool_pose(m, q, L);
      Joints seed_q = q;
      for (int i = 0; i < 3; ++i) seed_q(i) += rng.uniform(-2, 2);
      for (int i = 3; i < 5; ++i) seed_q(i) += rng.uniform(-0.05, 0.05);
      const IkResult numeric = inverse_numeric(m, pose.tip, pose.axis, L, seed_q);
      ASSERT_EQ(numeric.status, IkStatus::Ok) << "q = " << q.transpose();
      std::array<IkResult, 2> out;
      const int n = inverse_table_table(m, pose.tip, pose.axis, L, seed_q, out);
      ASSERT_EQ(n, 2);
      const double d = std::min(joint_distance(m, numeric.q, out[0].q), joint_distance(m, numeric.q, out[1].q));
      ASSERT_LT(d, kTolMm) << "q = " << q.transpose();
      ASSERT_LT(joint_distance(m, numeric.q, q), kTolMm);
    }
  }
}

// FANUC.md §3 (G53.1): (1) smallest move of the first rotary, (2) of the
// second, (3) first nearest 0, (4) second nearest 0; out-of-limit solutions
// only if nothing else is left. Target: tool axis of (b, c) = (30°, 0°); the
// two solutions are (30°, 0°) and (-30°, 180°).
class SelectionRule : public ::testing::Test {
 protected:
  MachineModel m_ = science_bc();
  const double L_ = 100.0;
  ToolPose pose_ = tool_pose(m_, joints({10, 20, -50, 30 * kDeg, 0}), L_);

  IkResult pick(double seed_b_deg, double seed_c_deg) {
    return inverse(m_, pose_.tip, pose_.axis, L_, joints({0, 0, 0, seed_b_deg * kDeg, seed_c_deg * kDeg}));
  }
  static void expect_angles(const IkResult& r, double b_deg, double c_deg) {
    EXPECT_NEAR(r.q(3), b_deg * kDeg, kTolRad);
    EXPECT_NEAR(r.q(4), c_deg * kDeg, kTolRad);
  }
};

TEST_F(SelectionRule, TieOnBothMovesGoesToSecondRotaryNearZero) {
  // |Δb| = 30 both, |Δc| = 90 both, |b| = 30 both: C nearest 0 wins.
  IkResult r = pick(0, 90);
  EXPECT_EQ(r.status, IkStatus::Ok);
  expect_angles(r, 30, 0);
  // Seed C = -90: candidates C = 0 and C = -180, again a tie.
  r = pick(0, -90);
  expect_angles(r, 30, 0);
}

TEST_F(SelectionRule, SecondRotaryMoveBreaksFirstRotaryTie) {
  expect_angles(pick(0, 100), -30, 180);
  expect_angles(pick(0, 80), 30, 0);
}

TEST_F(SelectionRule, FirstRotaryMoveDominates) {
  // B moves 10° instead of 50°, even though C then moves 180°.
  expect_angles(pick(20, 170), 30, 0);
  expect_angles(pick(-20, 10), -30, 180);
}

TEST_F(SelectionRule, SeedNearOneSolution) {
  expect_angles(pick(-25, 170), -30, 180);
  expect_angles(pick(29, 365), 30, 360);  // continuous C stays near the seed
}

TEST_F(SelectionRule, LimitsExcludeOneSolution) {
  m_.axes[3].min = -10 * kDeg;
  const IkResult r = pick(-25, 170);
  EXPECT_EQ(r.status, IkStatus::Ok);
  expect_angles(r, 30, 0);
}

TEST_F(SelectionRule, AllOutOfLimitsReturnsTheBestOne) {
  m_.axes[3].min = -10 * kDeg;
  m_.axes[3].max = 10 * kDeg;
  const IkResult r = pick(-25, 170);
  EXPECT_EQ(r.status, IkStatus::OutOfLimits);
  expect_angles(r, -30, 180);
}

TEST(KinematicsInverse, LimitedRotaryUsesEquivalentInsideLimits) {
  MachineModel m = science_bc();
  const ToolPose pose = tool_pose(m, joints({0, 0, 0, 30 * kDeg, 0}), 50.0);
  // Seed B at 300°: the equivalent nearest it (390°) is out of limits.
  const IkResult r = inverse(m, pose.tip, pose.axis, 50.0, joints({0, 0, 0, 300 * kDeg, 0}));
  EXPECT_EQ(r.status, IkStatus::Ok);
  EXPECT_NEAR(r.q(3), 30 * kDeg, kTolRad);
}

TEST(KinematicsInverse, NearestEquivalent) {
  EXPECT_NEAR(nearest_equivalent(0.1, 2 * kPi), 2 * kPi + 0.1, 1e-15);
  EXPECT_NEAR(nearest_equivalent(0.1, -2 * kPi), -2 * kPi + 0.1, 1e-15);
  EXPECT_NEAR(nearest_equivalent(3.0, -3.0), 3.0 - 2 * kPi, 1e-15);
  EXPECT_NEAR(nearest_equivalent(-7.0, 0.0), -7.0 + 2 * kPi, 1e-15);
  EXPECT_NEAR(nearest_equivalent(1.0, 1.0), 1.0, 0.0);
  EXPECT_NEAR(nearest_equivalent(100.0, 0.0), 100.0 - 32 * kPi, 1e-12);
}

// ============================================================================
// 4. LinuxCNC xyzbc-trt-kins oracle (mapping derived at the top of this file)
// ============================================================================

struct OracleRow {
  int id = 0;
  std::string set;
  int conventional = 0;
  std::string given;
  std::array<double, 5> joint{};  // x y z mm, b c deg
  std::array<double, 5> world{};
};

struct TrtParams {
  double xr, yr, zr, x_offset, z_offset, tool_offset;
};

/// The file header's parameter sets (the test checks the header says so).
const std::map<std::string, TrtParams> kTrtSets = {
    {"A0", {0, 0, 0, -20, -15, 0}},
    {"A1", {0, 0, 0, -20, -15, 0}},
    {"B0", {12.5, -7.25, 30, -20, -15, 50}},
    {"B1", {12.5, -7.25, 30, -20, -15, 50}},
};

/// MachineModel of xyzbc-trt-kins for a parameter set; `fold_tool` puts the
/// tool offset into the B line instead of the tool length (see the top).
MachineModel trt_model(const TrtParams& p, int conventional, bool fold_tool = false) {
  const double sense = conventional ? -1.0 : 1.0;
  const double b_z = p.zr + p.z_offset + (fold_tool ? p.tool_offset : 0.0);
  MachineModel m = bc_table(Eigen::Vector3d(p.xr + p.x_offset, p.yr, b_z), Eigen::Vector3d(p.xr, p.yr, p.zr), sense);
  m.name = "xyzbc-trt";
  return m;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) fields.push_back(field);
  return fields;
}

TEST(KinematicsLinuxCnc, XyzbcTrtOracleBothDirections) {
  const std::string path = std::string(PIVOT_SHARED_DIR) + "/data/linuxcnc-trt/xyzbc_trt_samples.csv";
  std::ifstream in(path);
  if (!in) GTEST_SKIP() << "LinuxCNC oracle not found: " << path;

  std::string header_text;
  std::map<std::string, size_t> column;
  std::vector<OracleRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      header_text += line + "\n";
      continue;
    }
    const std::vector<std::string> f = split_csv(line);
    if (column.empty()) {
      for (size_t i = 0; i < f.size(); ++i) column[f[i]] = i;
      continue;
    }
    const auto get = [&](const char* name) { return f.at(column.at(name)); };
    OracleRow r;
    r.id = std::stoi(get("id"));
    r.set = get("param_set");
    r.conventional = std::stoi(get("conventional_directions"));
    r.given = get("given");
    const std::array<const char*, 5> jn{"joint_x", "joint_y", "joint_z", "joint_b", "joint_c"};
    const std::array<const char*, 5> wn{"world_x", "world_y", "world_z", "world_b", "world_c"};
    for (size_t i = 0; i < 5; ++i) {
      r.joint[i] = std::stod(get(jn[i]));
      r.world[i] = std::stod(get(wn[i]));
    }
    rows.push_back(r);
  }
  // The parameter values hard-coded above are the ones the header states.
  for (const char* expected :
       {"A0: x-rot-point=0 y-rot-point=0 z-rot-point=0 x-offset=-20 z-offset=-15",
        "tool-offset=0 conventional-directions=0", "A1: as A0 but conventional-directions=1",
        "B0: x-rot-point=12.5 y-rot-point=-7.25 z-rot-point=30 x-offset=-20",
        "z-offset=-15 tool-offset=50 conventional-directions=0", "B1: as B0 but conventional-directions=1"})
    ASSERT_NE(header_text.find(expected), std::string::npos) << "header changed: " << expected;
  ASSERT_GE(rows.size(), 200u);

  double max_forward = 0.0, max_folded = 0.0, max_inverse_mm = 0.0, max_inverse_rad = 0.0;
  double max_closed_mm = 0.0, max_closed_rad = 0.0;
  int forward_rows = 0, inverse_rows = 0;
  for (const OracleRow& r : rows) {
    SCOPED_TRACE("row id " + std::to_string(r.id) + " set " + r.set);
    ASSERT_EQ(r.world[3], r.joint[3]);
    ASSERT_EQ(r.world[4], r.joint[4]);
    const TrtParams& p = kTrtSets.at(r.set);
    ASSERT_EQ(r.conventional, r.set[1] == '1' ? 1 : 0);
    const MachineModel m = trt_model(p, r.conventional);
    const double L = p.tool_offset;
    const double b = r.joint[3] * kDeg, c = r.joint[4] * kDeg;
    const double con = r.conventional ? 1.0 : -1.0;
    const Joints q = joints({r.joint[0], r.joint[1], r.joint[2], b, c});
    const Eigen::Vector3d world(r.world[0], r.world[1], r.world[2]);
    const Eigen::Vector3d tip_table = world - Eigen::Vector3d(0, 0, L);
    const Eigen::Vector3d axis_table(con * std::cos(c) * std::sin(b), std::sin(c) * std::sin(b), std::cos(b));
    if (r.given == "joints") {
      ++forward_rows;
      const ToolPose pose = tool_pose(m, q, L);
      const double err = (pose.tip - tip_table).cwiseAbs().maxCoeff();
      max_forward = std::max(max_forward, err);
      EXPECT_LT(err, kTolMm);
      EXPECT_LT((pose.axis - axis_table).norm(), 1e-12);
      const double folded = (tool_pose(trt_model(p, r.conventional, true), q, 0.0).tip - world).cwiseAbs().maxCoeff();
      max_folded = std::max(max_folded, folded);
      EXPECT_LT(folded, kTolMm);
    } else {
      ASSERT_EQ(r.given, "world");
      ++inverse_rows;
      // inverse() seeded with the oracle's joints.
      const IkResult ik = inverse(m, tip_table, axis_table, L, q);
      const bool singular = std::abs(b) < 1e-12;
      EXPECT_EQ(ik.status, singular ? IkStatus::NearSingular : IkStatus::Ok);
      const double err_mm = (ik.q.head<3>() - q.head<3>()).cwiseAbs().maxCoeff();
      const double err_rad = (ik.q.tail<2>() - q.tail<2>()).cwiseAbs().maxCoeff();
      max_inverse_mm = std::max(max_inverse_mm, err_mm);
      max_inverse_rad = std::max(max_inverse_rad, err_rad);
      EXPECT_LT(err_mm, kTolMm);
      EXPECT_LT(err_rad, kTolRad);
      if (singular) continue;  // C is free at b = 0
      // The closed form from a neutral seed: one of its two solutions is the
      // oracle's (C mod 2π).
      std::array<IkResult, 2> out;
      const int n = inverse_table_table(m, tip_table, axis_table, L, joints({0, 0, 0, 0, 0}), out);
      ASSERT_EQ(n, 2);
      double best_mm = 1e300, best_rad = 1e300;
      for (int i = 0; i < n; ++i) {
        const Joints& s = out[static_cast<size_t>(i)].q;
        const double e_rad = std::max(std::abs(s(3) - b), angle_diff(s(4), c));
        if (e_rad > 1e-6) continue;
        best_rad = e_rad;
        best_mm = (s.head<3>() - q.head<3>()).cwiseAbs().maxCoeff();
      }
      max_closed_mm = std::max(max_closed_mm, best_mm);
      max_closed_rad = std::max(max_closed_rad, best_rad);
      EXPECT_LT(best_mm, kTolMm);
      EXPECT_LT(best_rad, kTolRad);
    }
  }
  EXPECT_GT(forward_rows, 0);
  EXPECT_GT(inverse_rows, 0);
  RecordProperty("max_forward_mm", std::to_string(max_forward));
  RecordProperty("max_inverse_mm", std::to_string(max_inverse_mm));
  RecordProperty("max_inverse_rad", std::to_string(max_inverse_rad));
  std::printf(
      "[ oracle   ] %d forward rows: max tip error %.3g mm (folded tool: %.3g mm); "
      "%d inverse rows: max %.3g mm / %.3g rad (seeded inverse), %.3g mm / %.3g rad "
      "(closed form, neutral seed)\n",
      forward_rows, max_forward, max_folded, inverse_rows, max_inverse_mm, max_inverse_rad, max_closed_mm,
      max_closed_rad);
}

// ============================================================================
// 5. Edge cases
// ============================================================================

TEST(KinematicsEdge, ThreeAxisForwardIsSpindleMinusToolLength) {
  const MachineModel m = three_axis();
  const Joints q = joints({12.5, -40.0, -100.0});
  const ToolPose pose = tool_pose(m, q, 75.0);
  EXPECT_LT((pose.tip - Eigen::Vector3d(12.5, -40.0, -175.0)).norm(), 1e-12);
  EXPECT_LT((pose.axis - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_TRUE(forward(m, q, 75.0).linear().isIdentity(0.0));
}

TEST(KinematicsEdge, ThreeAxisInverseFallsBackToNumeric) {
  const MachineModel m = three_axis();
  const Eigen::Vector3d tip(12.5, -40.0, -175.0);
  const Joints seed = joints({0, 0, 0});
  std::array<IkResult, 2> out;
  EXPECT_EQ(inverse_table_table(m, tip, Eigen::Vector3d::UnitZ(), 75.0, seed, out), 0);
  const IkResult r = inverse(m, tip, Eigen::Vector3d::UnitZ(), 75.0, seed);
  EXPECT_EQ(r.status, IkStatus::Ok);
  EXPECT_LT((r.q - joints({12.5, -40.0, -100.0})).norm(), 1e-9);
  // A tool axis a 3-axis machine cannot take: Unreachable, and it returns.
  const IkResult bad = inverse(m, tip, Eigen::Vector3d::UnitX(), 75.0, seed);
  EXPECT_EQ(bad.status, IkStatus::Unreachable);
}

TEST(KinematicsEdge, ToolFrameFollowsToolDirection) {
  MachineModel m = three_axis();
  m.tool_direction = Eigen::Vector3d(1, 0, 1).normalized();
  const Eigen::Isometry3d T = forward(m, joints({0, 0, 0}), 10.0);
  EXPECT_LT((T.linear().col(2) - m.tool_direction).norm(), 1e-15);
  EXPECT_LT((T.translation() + 10.0 * m.tool_direction).norm(), 1e-12);
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR(T.linear().col(1).y(), 1.0, 1e-12);  // x from spindle x, y = z cross x
}

TEST(KinematicsEdge, NearSingularTakesSecondAngleFromSeed) {
  const MachineModel m = science_bc();
  const double L = 100.0;
  const ToolPose pose = tool_pose(m, joints({10, 20, -50, 0, 0.7}), L);
  const Joints seed = joints({0, 0, 0, 5 * kDeg, 1.234});
  std::array<IkResult, 2> out;
  ASSERT_EQ(inverse_table_table(m, pose.tip, pose.axis, L, seed, out), 1);
  EXPECT_EQ(out[0].status, IkStatus::NearSingular);
  EXPECT_NEAR(out[0].q(3), 0.0, kTolRad);
  EXPECT_EQ(out[0].q(4), 1.234);
  const ToolPose back = tool_pose(m, out[0].q, L);
  EXPECT_LT((back.tip - pose.tip).norm(), kTolMm);
  EXPECT_LT((back.axis - pose.axis).norm(), kTolRad);
  const IkResult r = inverse(m, pose.tip, pose.axis, L, seed);
  EXPECT_EQ(r.status, IkStatus::NearSingular);
  EXPECT_EQ(r.q(4), 1.234);
  // The numeric inverse reaches the same singular pose and says so.
  const IkResult numeric = inverse_numeric(m, pose.tip, pose.axis, L, seed);
  EXPECT_EQ(numeric.status, IkStatus::NearSingular);
  const ToolPose numeric_back = tool_pose(m, numeric.q, L);
  EXPECT_LT((numeric_back.tip - pose.tip).norm(), 1e-9);
}

TEST(KinematicsEdge, UnreachableToolAxis) {
  // A nutating table: a rotary about an axis 45° from +Z, carrying C about
  // the table normal. Only tool axes with a table-frame z component >= 0
  // (within 90° of the table normal) can be brought to the machine +Z.
  const MachineModel m =
      table_table(rotary_axis("N", Eigen::Vector3d(0, 1, 1).normalized(), Eigen::Vector3d::Zero(), 1.0, true),
                  rotary_axis("C", Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero(), 1.0, true));
  const Joints seed = joints({0, 0, 0, 0, 0});
  std::array<IkResult, 2> out;
  const Eigen::Vector3d below(0.6, 0.0, -0.8);
  EXPECT_EQ(inverse_table_table(m, Eigen::Vector3d::Zero(), below, 0.0, seed, out), 0);
  EXPECT_EQ(inverse(m, Eigen::Vector3d::Zero(), below, 0.0, seed).status, IkStatus::Unreachable);
  // A reachable axis of the same machine round-trips.
  const Joints q = joints({5, -3, 20, 0.4, 1.1});
  const ToolPose pose = tool_pose(m, q, 30.0);
  ASSERT_EQ(inverse_table_table(m, pose.tip, pose.axis, 30.0, seed, out), 2);
  for (const IkResult& r : out) {
    const ToolPose back = tool_pose(m, r.q, 30.0);
    EXPECT_LT((back.tip - pose.tip).norm(), kTolMm);
    EXPECT_LT((back.axis - pose.axis).norm(), kTolRad);
  }
}

TEST(KinematicsEdge, NumericInverseGivesUpOnAnUnreachableTip) {
  // Only X and Z: a tip off the XZ plane cannot be reached.
  MachineModel m = three_axis();
  m.tool_chain = {0, 2};
  const IkResult r = inverse(m, Eigen::Vector3d(1, 5, 2), Eigen::Vector3d::UnitZ(), 0.0, joints({0, 0, 0}));
  EXPECT_EQ(r.status, IkStatus::Unreachable);
}

TEST(KinematicsEdge, NumericInverseReportsLimits) {
  MachineModel m = three_axis();
  m.axes[0].max = 10.0;
  const IkResult r = inverse(m, Eigen::Vector3d(20, 0, 0), Eigen::Vector3d::UnitZ(), 0.0, joints({0, 0, 0}));
  EXPECT_EQ(r.status, IkStatus::OutOfLimits);
  EXPECT_NEAR(r.q(0), 20.0, 1e-9);
}

TEST(KinematicsEdge, WrongJointCountIsRejected) {
  const MachineModel m = science_bc();
  std::array<IkResult, 2> out;
  EXPECT_THROW(inverse(m, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 0.0, joints({0, 0})),
               std::invalid_argument);
  EXPECT_THROW(inverse_table_table(m, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 0.0, joints({0, 0}), out),
               std::invalid_argument);
}

// ============================================================================
// 6. Golden files: tests/golden/kinematics/<model>.csv
// ============================================================================

/// Models with golden files, by file stem.
bool golden_model(const std::string& name, MachineModel& m) {
  if (name == "bc-science") {
    m = science_bc();
  } else if (name == "ac-trunnion") {
    m = ac_trunnion();
  } else if (name == "bc-errors") {
    m = round_trip_models()[2];
  } else {
    return false;
  }
  m.name = name;
  return true;
}

std::string golden_text(const MachineModel& m) {
  std::string text =
      "# pivot kinematics golden file: forward(model, q, tool_length_mm) = T_table_tool\n"
      "# model: " +
      m.name +
      " (built by golden_model() in tests/kinematics/kinematics_test.cpp)\n"
      "# provenance: written by kinematics_test with PIVOT_UPDATE_GOLDEN=1 from pivot's own\n"
      "#   forward(); that forward is checked against independent closed forms (SCIENCE.md\n"
      "#   section 1 BC table, AC trunnion) and LinuxCNC xyzbc-trt-kins in the same test.\n"
      "#   A person reviews every diff of this file.\n"
      "# units: joints in model axis order (mm, rad); T row-major 3x4 [R | t], t in mm.\n"
      "q0,q1,q2,q3,q4,tool_length_mm,r00,r01,r02,t0,r10,r11,r12,t1,r20,r21,r22,t2\n";
  Random rng(12345);
  std::vector<std::pair<Joints, double>> cases = {
      {joints({0, 0, 0, 0, 0}), 0.0},
      {joints({0, 0, 0, kPi / 2, 0}), 100.0},
      {joints({0, 0, 0, -kPi / 2, kPi / 2}), 100.0},
  };
  // Joints and lengths on a 1e-6 grid, so the printed values read back exactly.
  const auto grid = [](double v) { return std::round(v * 1e6) / 1e6; };
  for (int k = 0; k < 20; ++k) {
    Joints q = random_joints(rng);
    for (int i = 0; i < q.size(); ++i) q(i) = grid(q(i));
    cases.emplace_back(q, grid(rng.uniform(0, 250)));
  }
  for (auto& [q, L] : cases)
    for (int i = 0; i < q.size(); ++i) q(i) = grid(q(i));
  char buffer[64];
  for (const auto& [q, L] : cases) {
    const Eigen::Isometry3d T = forward(m, q, L);
    std::string row;
    const auto add = [&](double v) {
      std::snprintf(buffer, sizeof buffer, "%.10f", v);
      if (!row.empty()) row += ',';
      row += buffer;
    };
    for (int i = 0; i < q.size(); ++i) add(q(i));
    add(L);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) add(T.matrix()(r, c));
    text += row + "\n";
  }
  return text;
}

TEST(KinematicsGolden, ForwardMatchesGoldenFiles) {
  const std::filesystem::path dir = std::filesystem::path(PIVOT_SOURCE_DIR) / "tests" / "golden" / "kinematics";
  const char* update = std::getenv("PIVOT_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    std::filesystem::create_directories(dir);
    for (const char* name : {"bc-science", "ac-trunnion", "bc-errors"}) {
      MachineModel m;
      ASSERT_TRUE(golden_model(name, m));
      std::ofstream(dir / (std::string(name) + ".csv")) << golden_text(m);
    }
  }
  int cases = 0;
  for (const std::filesystem::directory_entry& entry : std::filesystem::directory_iterator(dir)) {
    const std::string stem = entry.path().stem().string();
    if (entry.path().extension() != ".csv" || stem.starts_with("_")) continue;
    SCOPED_TRACE(entry.path().string());
    MachineModel m;
    ASSERT_TRUE(golden_model(stem, m)) << "no model for golden file " << stem;
    std::ifstream in(entry.path());
    std::string line;
    bool header_seen = false;
    int rows = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (!header_seen) {
        header_seen = true;
        continue;
      }
      const std::vector<std::string> f = split_csv(line);
      const size_t n = static_cast<size_t>(m.axis_count());
      ASSERT_EQ(f.size(), n + 1 + 12) << line;
      Joints q(m.axis_count());
      for (size_t i = 0; i < n; ++i) q(static_cast<Eigen::Index>(i)) = std::stod(f[i]);
      const double L = std::stod(f[n]);
      const Eigen::Isometry3d T = forward(m, q, L);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
          ASSERT_NEAR(T.matrix()(r, c), std::stod(f[n + 1 + static_cast<size_t>(4 * r + c)]), 1e-9) << line;
      ++rows;
    }
    EXPECT_GT(rows, 0);
    ++cases;
  }
  EXPECT_GT(cases, 0) << "no golden files in " << dir << " (PIVOT_UPDATE_GOLDEN=1 writes them)";
}

}  // namespace
}  // namespace pivot::kin

// Tests for pivot/probing: the virtual touch probe and the error-map fits.
// Oracles are hand geometry (axis-aligned line/sphere intersections), points
// built on known spheres/circles, and SCIENCE.md section 1's point transform
// m(b, c) = pB + Ry(b) [ (pC - pB) + Rz(c) (s - pC) ] written out here.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "pivot/kinematics/model.hpp"
#include "pivot/probing/fit.hpp"
#include "pivot/probing/probe.hpp"

namespace {

using pivot::kin::Axis;
using pivot::kin::AxisType;
using pivot::kin::Joints;
using pivot::kin::MachineKind;
using pivot::kin::MachineModel;
using namespace pivot::probe;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kL = 150.0;  // tool length: gauge point to ball centre (mm)

// --- models (independent of the library under test) ------------------------

Axis linear(const char* name, const Vector3d& dir) {
  Axis a;
  a.name = name;
  a.type = AxisType::Linear;
  a.direction = dir;
  return a;
}

Axis rotary(const char* name, const Vector3d& dir, const Vector3d& point) {
  Axis a;
  a.name = name;
  a.type = AxisType::Rotary;
  a.direction = dir;
  a.point = point;
  a.continuous = true;
  return a;
}

MachineModel three_axis() {
  MachineModel m;
  m.name = "mill";
  m.kind = MachineKind::ThreeAxis;
  m.axes = {linear("X", Vector3d::UnitX()), linear("Y", Vector3d::UnitY()), linear("Z", Vector3d::UnitZ())};
  m.tool_chain = {0, 1, 2};
  return m;
}

/// BC table: B about +Y through pB, C about +Z through pC riding on B, sense +1.
MachineModel bc(const Vector3d& pB, const Vector3d& pC) {
  MachineModel m;
  m.name = "bc";
  m.kind = MachineKind::TableTable;
  m.axes = {linear("X", Vector3d::UnitX()), linear("Y", Vector3d::UnitY()), linear("Z", Vector3d::UnitZ()),
            rotary("B", Vector3d::UnitY(), pB), rotary("C", Vector3d::UnitZ(), pC)};
  m.tool_chain = {0, 1, 2};
  m.table_chain = {3, 4};
  return m;
}

/// Joints putting the ball centre (tip = spindle - L z) at machine point `tip`.
Joints j3(const Vector3d& tip) {
  Joints q(3);
  q << tip.x(), tip.y(), tip.z() + kL;
  return q;
}
Joints j5(const Vector3d& tip, double b, double c) {
  Joints q(5);
  q << tip.x(), tip.y(), tip.z() + kL, b, c;
  return q;
}

Eigen::Matrix3d Ry(double b) {
  Eigen::Matrix3d R;
  R << std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b);
  return R;
}
Eigen::Matrix3d Rz(double c) {
  Eigen::Matrix3d R;
  R << std::cos(c), -std::sin(c), 0, std::sin(c), std::cos(c), 0, 0, 0, 1;
  return R;
}
/// SCIENCE.md: machine position of table point s at (b, c).
Vector3d m_of(const Vector3d& pB, const Vector3d& pC, const Vector3d& s, double b, double c) {
  return pB + Ry(b) * ((pC - pB) + Rz(c) * (s - pC));
}

// sphere R 10, ball 3, pretravel 0.5 -> trigger distance 12.5
ProbeTool tool(double pretravel = 0.5, double sigma = 0.0, std::uint64_t seed = 1) {
  ProbeTool t;
  t.ball_radius_mm = 3.0;
  t.pretravel_mm = pretravel;
  t.sigma_mm = sigma;
  t.seed = seed;
  return t;
}
std::vector<SphereArtefact> one_sphere(const Vector3d& c = Vector3d::Zero()) { return {SphereArtefact{"S1", c, 10.0}}; }

// --- trigger ------------------------------------------------------------------

TEST(Probe, AxisAlignedTouchesHitTheHandComputedDistance) {
  ProbeSimulator p(three_axis(), one_sphere(), tool());
  // along +X at y = z = 0: contact at x = -12.5 of a -50 -> 0 move
  std::optional<double> u = p.trigger(j3({-50, 0, 0}), j3({0, 0, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, 37.5 / 50.0, 1e-14);
  // off-centre by y = 5: x = -sqrt(12.5^2 - 5^2)
  u = p.trigger(j3({-50, 5, 0}), j3({0, 5, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, (50.0 - std::sqrt(12.5 * 12.5 - 25.0)) / 50.0, 1e-14);
  // straight down onto the pole from z = 50 to z = -50: contact at z = 12.5
  const std::optional<TriggerHit> h = p.trigger_hit(j3({0, 0, 50}), j3({0, 0, -50}), kL);
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->u, 37.5 / 100.0, 1e-14);
  EXPECT_EQ(h->artefact, 0);
  EXPECT_NEAR((h->ball_centre_table_mm - Vector3d(0, 0, 12.5)).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(h->trigger_distance_mm, 12.5);
  EXPECT_FALSE(h->started_deflected);
  // a move ending exactly at the contact fires at u = 1
  u = p.trigger(j3({-50, 0, 0}), j3({-12.5, 0, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, 1.0, 1e-14);
}

TEST(Probe, NoContactMovingAwayAndStartingDeflected) {
  ProbeSimulator p(three_axis(), one_sphere(), tool());
  EXPECT_FALSE(p.trigger(j3({-50, 20, 0}), j3({50, 20, 0}), kL));      // passes by
  EXPECT_FALSE(p.trigger(j3({-50, 12.5, 0}), j3({50, 12.5, 0}), kL));  // tangent only
  EXPECT_FALSE(p.trigger(j3({-50, 0, 0}), j3({-20, 0, 0}), kL));       // stops short
  EXPECT_FALSE(p.trigger(j3({-20, 0, 0}), j3({-50, 0, 0}), kL));       // moving away
  EXPECT_FALSE(p.trigger(j3({20, 0, 0}), j3({50, 0, 0}), kL));         // sphere behind
  EXPECT_FALSE(p.trigger(j3({-20, 0, 0}), j3({-20, 0, 0}), kL));       // no motion
  // between first contact (13) and the trigger (12.5): not yet triggered
  EXPECT_FALSE(p.trigger(j3({-12.8, 0, 0}), j3({-40, 0, 0}), kL));
  // starts deflected (inside 12.5): fires at once, u = 0, whatever the direction
  const std::optional<TriggerHit> h = p.trigger_hit(j3({-10, 0, 0}), j3({-50, 0, 0}), kL);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->u, 0.0);
  EXPECT_TRUE(h->started_deflected);
}

TEST(Probe, PretravelAndBallRadiusEnterTheTriggerDistance) {
  ProbeSimulator p(three_axis(), one_sphere(), tool(0.0));
  const std::optional<double> u = p.trigger(j3({0, -50, 0}), j3({0, 0, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, (50.0 - 13.0) / 50.0, 1e-14);
}

// Lobing: extra pretravel lobing * sin^2(theta) * (1 + cos 3 phi) / 2 with
// theta from the stylus axis and phi from the tool frame's X (three_axis():
// tool along machine Z, tool X = machine X).
TEST(Probe, LobingAddsDirectionDependentPretravel) {
  ProbeTool t = tool(0.5);
  t.lobing_mm = 0.2;
  ProbeSimulator p(three_axis(), one_sphere(), t);
  // along +X: theta = 90 deg, phi = 0 -> full lobe, trigger distance 12.5 - 0.2
  std::optional<double> u = p.trigger(j3({-50, 0, 0}), j3({0, 0, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, (50.0 - 12.3) / 50.0, 1e-14);
  // along +Y: phi = 90 deg, cos 270 = 0 -> half a lobe
  u = p.trigger(j3({0, -50, 0}), j3({0, 0, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, (50.0 - 12.4) / 50.0, 1e-14);
  // along -X: phi = 180 deg, cos 540 = -1 -> no lobe
  u = p.trigger(j3({50, 0, 0}), j3({0, 0, 0}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, (50.0 - 12.5) / 50.0, 1e-14);
  // straight down the stylus: theta = 0 -> no lobe
  u = p.trigger(j3({0, 0, 50}), j3({0, 0, -50}), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, 37.5 / 100.0, 1e-14);
}

TEST(Probe, EarliestOfSeveralArtefactsWins) {
  std::vector<SphereArtefact> a = {{"far", Vector3d(100, 0, 0), 10.0}, {"near", Vector3d(40, 0, 0), 5.0}};
  ProbeSimulator p(three_axis(), a, tool());
  const std::optional<TriggerHit> h = p.trigger_hit(j3({0, 0, 0}), j3({200, 0, 0}), kL);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->artefact, 1);
  EXPECT_NEAR(h->u, (40.0 - 7.5) / 200.0, 1e-14);
  EXPECT_EQ(p.artefacts().size(), 2u);
  EXPECT_EQ(p.actual().name, "mill");
}

TEST(Probe, RotatedTableMovesTheSphereInTheMachineFrame) {
  const Vector3d pB(-300, -200, -450), pC(-300, -200, 0);
  // table-frame centre 20 mm off the C axis in +X, 100 above the B pivot
  ProbeSimulator p(bc(pB, pC), one_sphere(Vector3d(-280, -200, -350)), tool());
  // C = 90: centre at machine (-300, -180, -350); approach along -Y
  std::optional<double> u = p.trigger(j5({-300, -100, -350}, 0, 90 * kDeg), j5({-300, -180, -350}, 0, 90 * kDeg), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, (80.0 - 12.5) / 80.0, 1e-12);
  // B = 90, C = 0: Ry(90) (20, 0, 100) = (100, 0, -20): centre at (-200, -200, -470)
  u = p.trigger(j5({-100, -200, -470}, 90 * kDeg, 0), j5({-200, -200, -470}, 90 * kDeg, 0), kL);
  ASSERT_TRUE(u);
  EXPECT_NEAR(*u, 87.5 / 100.0, 1e-12);
  // the same move at B = 0 misses (the sphere is elsewhere)
  EXPECT_FALSE(p.trigger(j5({-100, -200, -470}, 0, 0), j5({-200, -200, -470}, 0, 0), kL));
}

TEST(Probe, MisuseThrows) {
  EXPECT_THROW(ProbeSimulator(three_axis(), {{"bad", Vector3d::Zero(), 0.0}}, tool()), std::invalid_argument);
  EXPECT_THROW(ProbeSimulator(three_axis(), one_sphere(), tool(0.0, -1.0)), std::invalid_argument);
  ProbeSimulator p(three_axis(), one_sphere(), tool());
  EXPECT_THROW(p.trigger(j5({0, 0, 0}, 0, 0), j3({0, 0, 0}), kL), std::invalid_argument);
}

// --- noise ----------------------------------------------------------------------

TEST(Noise, EngineIsTheStandardisedOne) {
  std::mt19937_64 e;  // default seed 5489: the standard's 10000th output
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ull);
}

TEST(Noise, StatisticsAndReproducibility) {
  const double sigma = 0.01;
  ProbeSimulator p(three_axis(), one_sphere(), tool(0.5, sigma, 42));
  std::mt19937_64 ref(42);
  const int n = 2000;
  double sum = 0.0, sum2 = 0.0;
  std::vector<double> first;
  for (int i = 0; i < n; ++i) {
    const std::optional<TriggerHit> h = p.trigger_hit(j3({-50, 0, 0}), j3({0, 0, 0}), kL);
    ASSERT_TRUE(h);
    // geometric: the ball centre is at x = -(12.5 + noise)
    const double noise = -h->ball_centre_table_mm.x() - 12.5;
    EXPECT_NEAR(noise, h->noise_mm, 1e-12);
    EXPECT_DOUBLE_EQ(h->noise_mm, sigma * standard_normal(ref));  // one draw per touch
    if (i < 10) first.push_back(h->noise_mm);
    sum += noise;
    sum2 += noise * noise;
    // a miss draws nothing
    EXPECT_FALSE(p.trigger(j3({-50, 30, 0}), j3({0, 30, 0}), kL));
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_LT(std::abs(mean), 4.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(sd, sigma, 0.06 * sigma);

  p.reseed(42);
  ProbeSimulator q(three_axis(), one_sphere(), tool(0.5, sigma, 42));
  ProbeSimulator other(three_axis(), one_sphere(), tool(0.5, sigma, 43));
  bool differs = false;
  for (int i = 0; i < 10; ++i) {
    const double a = p.trigger_hit(j3({-50, 0, 0}), j3({0, 0, 0}), kL)->noise_mm;
    const double b = q.trigger_hit(j3({-50, 0, 0}), j3({0, 0, 0}), kL)->noise_mm;
    const double c = other.trigger_hit(j3({-50, 0, 0}), j3({0, 0, 0}), kL)->noise_mm;
    EXPECT_EQ(a, first[static_cast<size_t>(i)]);
    EXPECT_EQ(b, first[static_cast<size_t>(i)]);
    differs = differs || c != a;
  }
  EXPECT_TRUE(differs);
}

TEST(Noise, BoxMullerPinned) {
  // Pinned on Debian 12 / g++ 12; mt19937_64 is standardised, log/cos
  // differ at most in the last bits elsewhere.
  std::mt19937_64 e(1);
  const double z0 = standard_normal(e);
  const double z1 = standard_normal(e);
  std::mt19937_64 f(1);
  const double u1 = (static_cast<double>(f() >> 11) + 1.0) / 9007199254740992.0;
  const double u2 = (static_cast<double>(f() >> 11) + 1.0) / 9007199254740992.0;
  EXPECT_NEAR(z0, std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2), 1e-15);
  EXPECT_NE(z0, z1);
}

// --- sphere fit -------------------------------------------------------------------

std::vector<Vector3d> nine_touches(const Vector3d& c, double r) {
  std::vector<Vector3d> p = {c + r * Vector3d::UnitZ()};
  for (int k = 0; k < 4; ++k) {
    const double a = k * 90.0 * kDeg;
    p.push_back(c + r * Vector3d(std::cos(a), std::sin(a), 0));
  }
  for (int k = 0; k < 4; ++k) {
    const double a = (45.0 + k * 90.0) * kDeg, lat = 45.0 * kDeg;
    p.push_back(c + r * Vector3d(std::cos(lat) * std::cos(a), std::cos(lat) * std::sin(a), std::sin(lat)));
  }
  return p;
}

TEST(FitSphere, NineTouchesAreExact) {
  const Vector3d c(-300.0, -200.0, -350.0);
  const SphereFit f = fit_sphere(nine_touches(c, 12.7));
  ASSERT_TRUE(f.ok);
  EXPECT_LT((f.centre - c).norm(), 1e-9);
  EXPECT_NEAR(f.radius_mm, 12.7, 1e-9);
  EXPECT_LT(f.rms_mm, 1e-9);
}

TEST(FitSphere, SymmetricRadialErrors) {
  // opposite touches with equal radial errors (+d on X and Z, -d on Y): the
  // set is point-symmetric about c, so the LS centre is c and the radius the
  // mean radius 10 + d/3; residuals 2d/3, -4d/3, 2d/3 -> rms d sqrt(8/9)
  const Vector3d c(1, 2, 3);
  const double d = 0.01;
  std::vector<Vector3d> p;
  for (double s : {1.0, -1.0}) {
    p.push_back(c + s * (10.0 + d) * Vector3d::UnitX());
    p.push_back(c + s * (10.0 - d) * Vector3d::UnitY());
    p.push_back(c + s * (10.0 + d) * Vector3d::UnitZ());
  }
  const SphereFit f = fit_sphere(p);
  ASSERT_TRUE(f.ok);
  EXPECT_LT((f.centre - c).norm(), 1e-12);
  EXPECT_NEAR(f.radius_mm, 10.0 + d / 3.0, 1e-12);
  EXPECT_NEAR(f.rms_mm, d * std::sqrt(8.0 / 9.0), 1e-12);
}

TEST(FitSphere, ResultIsTheGeometricOptimumOnACap) {
  // a 60 deg cap with radial errors: the algebraic fit is biased there; the
  // geometric optimum satisfies sum f_i = 0 and sum f_i (p_i - c)/|p_i - c| = 0
  const Vector3d c(5, -7, 20);
  std::vector<Vector3d> p;
  int k = 0;
  for (double lat : {30.0, 50.0, 70.0, 90.0})
    for (double az = 0.0; az < 360.0; az += (lat == 90.0 ? 360.0 : 60.0)) {
      const double r = 8.0 + 0.02 * std::sin(1.7 * ++k);
      p.push_back(c + r * Vector3d(std::cos(lat * kDeg) * std::cos(az * kDeg),
                                   std::cos(lat * kDeg) * std::sin(az * kDeg), std::sin(lat * kDeg)));
    }
  const SphereFit f = fit_sphere(p);
  ASSERT_TRUE(f.ok);
  double sum_f = 0.0, sum_f2 = 0.0;
  Vector3d grad = Vector3d::Zero();
  for (const Vector3d& q : p) {
    const double fi = (q - f.centre).norm() - f.radius_mm;
    sum_f += fi;
    sum_f2 += fi * fi;
    grad += fi * (q - f.centre).normalized();
  }
  EXPECT_LT(std::abs(sum_f), 1e-12);
  EXPECT_LT(grad.norm(), 1e-12);
  EXPECT_NEAR(f.rms_mm, std::sqrt(sum_f2 / static_cast<double>(p.size())), 1e-15);
  EXPECT_LT((f.centre - c).norm(), 0.05);
}

TEST(FitSphere, DegenerateInputIsNotOk) {
  EXPECT_FALSE(fit_sphere({}).ok);
  EXPECT_FALSE(fit_sphere({{0, 0, 1}, {1, 0, 0}, {0, 1, 0}}).ok);
  std::vector<Vector3d> equator;
  for (int k = 0; k < 8; ++k) equator.push_back(Vector3d(std::cos(k * 45 * kDeg), std::sin(k * 45 * kDeg), 0.0));
  EXPECT_FALSE(fit_sphere(equator).ok);
  EXPECT_FALSE(fit_sphere({{1, 1, 1}, {1, 1, 1}, {1, 1, 1}, {1, 1, 1}}).ok);
}

// --- circle fit -------------------------------------------------------------------

TEST(FitCircle, FullCircleWithOutOfPlaneScatter) {
  const Vector3d c(1.0, 2.0, 3.0);
  std::vector<Vector3d> p;
  for (int k = 0; k < 24; ++k) {
    const double a = k * 15.0 * kDeg;
    p.push_back(c + Vector3d(5.0 * std::cos(a), 5.0 * std::sin(a), (k % 3) * 0.1));
  }
  const CircleFit f = fit_circle(p, Vector3d(0, 0, 2));  // any length
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.radius_mm, 5.0, 1e-12);
  EXPECT_LT((f.centre - Vector3d(1, 2, 3.1)).norm(), 1e-12);  // in the plane through the mean
  EXPECT_LT(f.rms_mm, 1e-12);
  EXPECT_LT((f.normal - Vector3d::UnitZ()).norm(), 1e-15);
}

TEST(FitCircle, HalfArcOfABSweep) {
  const Vector3d c(-0.25, 7.0, 0.4);
  std::vector<Vector3d> p;
  for (int k = -6; k <= 6; ++k) {  // B -90..+90 step 15: a half circle in XZ
    const double a = k * 15.0 * kDeg;
    p.push_back(c + 0.353 * Vector3d(std::sin(a), 0.0, std::cos(a)));
  }
  const CircleFit f = fit_circle(p, Vector3d::UnitY());
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.radius_mm, 0.353, 1e-12);
  EXPECT_LT((f.centre - c).norm(), 1e-12);
}

TEST(FitCircle, TiltedPlane) {
  const Vector3d n = Vector3d(1, 1, 1).normalized();
  const Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  const Vector3d c(10, -20, 30);
  std::vector<Vector3d> p;
  for (int k = 0; k < 7; ++k) {
    const double t = (10.0 + 20.0 * k) * kDeg;  // a 120 deg arc
    p.push_back(c + 2.0 * (std::cos(t) * a + std::sin(t) * b));
  }
  const CircleFit f = fit_circle(p, Vector3d(3, 3, 3));
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.radius_mm, 2.0, 1e-11);
  EXPECT_LT((f.centre - c).norm(), 1e-11);
}

TEST(FitCircle, DegenerateInput) {
  EXPECT_FALSE(fit_circle({{0, 0, 0}, {1, 0, 0}}, Vector3d::UnitZ()).ok);
  EXPECT_FALSE(fit_circle({{0, 0, 0}, {1, 0, 0}, {2, 0, 5}}, Vector3d::UnitZ()).ok);  // collinear in-plane
  EXPECT_THROW(fit_circle({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, Vector3d::Zero()), std::invalid_argument);
}

// --- location estimate --------------------------------------------------------------

struct Map {
  std::vector<double> b, c;
};
Map map1() {
  Map m;
  for (int k = 0; k < 24; ++k) {
    m.b.push_back(0);
    m.c.push_back(15.0 * k * kDeg);
  }
  return m;
}
Map map_b(double b_deg) {
  Map m = map1();
  for (double& b : m.b) b = b_deg * kDeg;
  return m;
}
Map map4() {
  Map m;
  for (int k = -6; k <= 6; ++k) {
    m.b.push_back(15.0 * k * kDeg);
    m.c.push_back(0);
  }
  return m;
}
Map join(std::initializer_list<Map> maps) {
  Map out;
  for (const Map& m : maps) {
    out.b.insert(out.b.end(), m.b.begin(), m.b.end());
    out.c.insert(out.c.end(), m.c.begin(), m.c.end());
  }
  return out;
}

/// e from the point transform: true pivots minus believed pivots, plus k.
std::vector<Vector3d> errors_of(const Map& m, const Vector3d& dB, const Vector3d& dC, const Vector3d& k) {
  const Vector3d pB(-300, -200, -450), pC(-300, -200, 0), s(-300, -200, -350);
  std::vector<Vector3d> e;
  for (size_t i = 0; i < m.b.size(); ++i)
    e.push_back(m_of(pB + dB, pC + dC, s, m.b[i], m.c[i]) - m_of(pB, pC, s, m.b[i], m.c[i]) + k);
  return e;
}

const Vector3d kdB(0.012, 0.0, -0.034), kdC(-0.021, 0.017, 0.0), kK(0.005, -0.003, 0.008);

TEST(Location, AllFourMapsIdentifyEverything) {
  const Map m = join({map1(), map_b(90), map_b(-90), map4()});
  const LocationEstimate est = estimate_bc_location(m.b, m.c, errors_of(m, kdB, kdC, kK));
  ASSERT_TRUE(est.ok);
  ASSERT_TRUE(est.dx0b && est.dz0b && est.dx0c && est.dy0c);
  EXPECT_NEAR(est.dx0b->value_mm, kdB.x(), 1e-12);
  EXPECT_NEAR(est.dz0b->value_mm, kdB.z(), 1e-12);
  EXPECT_NEAR(est.dx0c->value_mm, kdC.x(), 1e-12);
  EXPECT_NEAR(est.dy0c->value_mm, kdC.y(), 1e-12);
  EXPECT_LT((est.offset - kK).norm(), 1e-12);
  EXPECT_LT(est.residual_rms_mm, 1e-13);
  EXPECT_EQ(est.rank, 7);
  ASSERT_TRUE(est.dx0b->std_uncertainty_mm);
  EXPECT_LT(*est.dx0b->std_uncertainty_mm, 1e-12);
}

TEST(Location, SingleMapsReportWhatTheyCannotSee) {
  {  // map 1: C sweep at B = 0 sees dC only
    const Map m = map1();
    const LocationEstimate est = estimate_bc_location(m.b, m.c, errors_of(m, kdB, kdC, kK));
    EXPECT_FALSE(est.dx0b);
    EXPECT_FALSE(est.dz0b);
    ASSERT_TRUE(est.dx0c && est.dy0c);
    EXPECT_NEAR(est.dx0c->value_mm, kdC.x(), 1e-12);
    EXPECT_NEAR(est.dy0c->value_mm, kdC.y(), 1e-12);
    EXPECT_LT(est.residual_rms_mm, 1e-13);
  }
  {  // map 2: at B = 90 dB is a constant, absorbed by k
    const Map m = map_b(90);
    const LocationEstimate est = estimate_bc_location(m.b, m.c, errors_of(m, kdB, kdC, kK));
    EXPECT_FALSE(est.dx0b);
    EXPECT_FALSE(est.dz0b);
    ASSERT_TRUE(est.dx0c && est.dy0c);
    EXPECT_NEAR(est.dx0c->value_mm, kdC.x(), 1e-12);
    EXPECT_NEAR(est.dy0c->value_mm, kdC.y(), 1e-12);
  }
  {  // map 4: B sweep at C = 0 sees dB only
    const Map m = map4();
    const LocationEstimate est = estimate_bc_location(m.b, m.c, errors_of(m, kdB, kdC, kK));
    EXPECT_FALSE(est.dx0c);
    EXPECT_FALSE(est.dy0c);
    ASSERT_TRUE(est.dx0b && est.dz0b);
    EXPECT_NEAR(est.dx0b->value_mm, kdB.x(), 1e-12);
    EXPECT_NEAR(est.dz0b->value_mm, kdB.z(), 1e-12);
  }
  const LocationEstimate none = estimate_bc_location({}, {}, {});
  EXPECT_FALSE(none.ok);
  EXPECT_THROW(estimate_bc_location({0.0}, {}, {Vector3d::Zero()}), std::invalid_argument);
}

TEST(Location, NoisyMapGivesHonestUncertainty) {
  const Map m = join({map1(), map4()});
  std::vector<Vector3d> e = errors_of(m, kdB, kdC, kK);
  std::mt19937_64 rng(7);
  for (Vector3d& v : e)
    for (int i = 0; i < 3; ++i) v(i) += 0.001 * standard_normal(rng);
  const LocationEstimate est = estimate_bc_location(m.b, m.c, e);
  ASSERT_TRUE(est.dx0b && est.dz0b && est.dx0c && est.dy0c);
  EXPECT_NEAR(est.residual_rms_mm, 0.001, 0.0003);
  const std::optional<Estimated>* all[] = {&est.dx0b, &est.dz0b, &est.dx0c, &est.dy0c};
  const double truth[] = {kdB.x(), kdB.z(), kdC.x(), kdC.y()};
  for (int j = 0; j < 4; ++j) {
    ASSERT_TRUE((*all[j])->std_uncertainty_mm);
    const double u = *(*all[j])->std_uncertainty_mm;
    EXPECT_GT(u, 1e-5);
    EXPECT_LT(u, 1e-3);
    EXPECT_LT(std::abs((*all[j])->value_mm - truth[j]), 5.0 * u);
  }
}

TEST(Location, DistanceFromMean) {
  const std::vector<double> d = distance_from_mean({{1, 0, 0}, {-1, 0, 0}, {0, 3, 4}, {0, -3, -4}});
  ASSERT_EQ(d.size(), 4u);
  EXPECT_DOUBLE_EQ(d[0], 1.0);
  EXPECT_DOUBLE_EQ(d[2], 5.0);
  EXPECT_TRUE(distance_from_mean({}).empty());
}

// --- SCIENCE.md section 1 reconstruction ---------------------------------------------

struct Pivots {
  Vector3d pB, pC;  // believed B and C pivots
};
// Raw numbers of SCIENCE.md section 1 "The experiment to reproduce" (mm).
const Vector3d kTrueB(-300.000, -200.000, -450.000);
const Vector3d kTrueC(-299.996, -200.006, 0.0);  // z is free on the +Z line
const Vector3d kSphere(-300.0, -200.0, -350.0);
constexpr double kInflation = 0.250, kG54YMismatch = 0.057;

Pivots p1970x_stored() {
  const Vector3d inflate(kInflation, kInflation, kInflation);
  return {kTrueB + Vector3d(0.002, 0.0, -0.003) + inflate, kTrueC + Vector3d(-0.001, 0.002, 0.0) + inflate};
}
Pivots g54_stored() {
  const Vector3d b0 = kTrueB + Vector3d(0.002, 0.0, -0.003), c0 = kTrueC + Vector3d(-0.001, 0.002, 0.0);
  const Vector3d g54 =
      Vector3d(c0.x() + 0.009, c0.y(), b0.z()) + Vector3d(kInflation, kInflation + kG54YMismatch, kInflation);
  return {g54, g54};  // one pivot for both axes (eq. 10)
}

std::vector<Vector3d> science_errors(const Pivots& believed, const Map& m) {
  std::vector<Vector3d> e;
  for (size_t i = 0; i < m.b.size(); ++i)
    e.push_back(m_of(kTrueB, kTrueC, kSphere, m.b[i], m.c[i]) -
                m_of(believed.pB, believed.pC, kSphere, m.b[i], m.c[i]));
  return e;
}

TEST(Science, MapRadiiEqualThePivotMismatch) {
  for (const Pivots& p : {p1970x_stored(), g54_stored()}) {
    const Vector3d dB = kTrueB - p.pB, dC = kTrueC - p.pC;
    const double dC_xy = std::hypot(dC.x(), dC.y()), dB_xz = std::hypot(dB.x(), dB.z());
    const CircleFit m1 = fit_circle(science_errors(p, map1()), Vector3d::UnitZ());
    ASSERT_TRUE(m1.ok);
    EXPECT_NEAR(m1.radius_mm, dC_xy, 1e-9);
    for (double b : {90.0, -90.0}) {  // maps 2, 3: normal = the C axis at B
      const CircleFit f = fit_circle(science_errors(p, map_b(b)), Ry(b * kDeg) * Vector3d::UnitZ());
      ASSERT_TRUE(f.ok);
      EXPECT_NEAR(f.radius_mm, dC_xy, 1e-9);
    }
    const CircleFit m4 = fit_circle(science_errors(p, map4()), Vector3d::UnitY());
    ASSERT_TRUE(m4.ok);
    EXPECT_NEAR(m4.radius_mm, dB_xz, 1e-9);
  }
  // the numbers themselves: P1970x |(-0.249, -0.252)|, G54 |(-0.258, -0.309)|
  EXPECT_NEAR(fit_circle(science_errors(p1970x_stored(), map1()), Vector3d::UnitZ()).radius_mm,
              std::hypot(0.249, 0.252), 1e-9);
  EXPECT_NEAR(fit_circle(science_errors(g54_stored(), map1()), Vector3d::UnitZ()).radius_mm, std::hypot(0.258, 0.309),
              1e-9);
}

TEST(Science, NineProbeTouchesReproduceTheClosedForm) {
  // End to end on the true machine: at each map-1 indexation probe the sphere
  // (R 12.7, ball 3) with nine touches aimed at the believed centre, fit the
  // ball centres (machine frame = the linear joints), subtract the belief.
  const MachineModel actual = bc(kTrueB, kTrueC);
  ProbeSimulator probe(actual, {{"S", kSphere, 12.7}}, tool(0.0));
  const Pivots believed = p1970x_stored();
  std::vector<Vector3d> e;
  const Map m = map1();
  for (size_t i = 0; i < m.b.size(); ++i) {
    const double b = m.b[i], c = m.c[i];
    const Vector3d aim = m_of(believed.pB, believed.pC, kSphere, b, c);
    std::vector<Vector3d> touches;
    for (const Vector3d& dir : nine_touches(Vector3d::Zero(), 1.0)) {
      const Vector3d start = aim + 25.0 * dir, end = aim + 5.0 * dir;
      const Joints q0 = j5(start, b, c), q1 = j5(end, b, c);
      const std::optional<double> u = probe.trigger(q0, q1, kL);
      ASSERT_TRUE(u);
      const Joints q = q0 + *u * (q1 - q0);
      touches.push_back(Vector3d(q(0), q(1), q(2) - kL));
    }
    const SphereFit f = fit_sphere(touches);
    ASSERT_TRUE(f.ok);
    EXPECT_NEAR(f.radius_mm, 15.7, 1e-9);
    e.push_back(f.centre - aim);
  }
  const CircleFit circle = fit_circle(e, Vector3d::UnitZ());
  ASSERT_TRUE(circle.ok);
  const Vector3d dC = kTrueC - believed.pC;
  EXPECT_NEAR(circle.radius_mm, std::hypot(dC.x(), dC.y()), 1e-9);
  const LocationEstimate est = estimate_bc_location(m.b, m.c, e);
  ASSERT_TRUE(est.dx0c && est.dy0c);
  EXPECT_NEAR(est.dx0c->value_mm, dC.x(), 1e-9);
  EXPECT_NEAR(est.dy0c->value_mm, dC.y(), 1e-9);
  const std::vector<double> d = distance_from_mean(e);
  for (double v : d) EXPECT_NEAR(v, std::hypot(dC.x(), dC.y()), 1e-9);
}

}  // namespace

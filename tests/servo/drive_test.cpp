// Drive plant (exact ZOH with Coulomb friction) and the controllers, against
// closed forms.
#include "pivot/servo/drive.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace pivot::servo {
namespace {

machines::AxisDrive x_axis() {
  machines::AxisDrive a;  // Table 1 / Table 2, x axis
  a.axis = "X";
  a.m = 0.00162;
  a.c = 0.00681;
  a.wn = 200;
  a.ks = 7;
  a.gamma = 25;
  a.kp = 50;
  a.kv = 0.405;
  a.ki = 50;
  return a;
}

TEST(Plant, StepResponseIsTheClosedFormAtEverySample) {
  const double m = 0.00162, c = 0.00681, u = 0.3, T = 1e-3, tau = m / c;
  PlantState s;
  for (int k = 1; k <= 300; ++k) {
    s = step_plant(s, u, T, m, c, 0.0, 0.0);
    const double t = k * T;
    const double q = u / c * (t - tau * (1 - std::exp(-t / tau)));
    const double v = u / c * (1 - std::exp(-t / tau));
    ASSERT_NEAR(s.q, q, 1e-12 * std::max(1.0, q)) << "k " << k;
    ASSERT_NEAR(s.v, v, 1e-12 * std::max(1.0, v)) << "k " << k;
  }
  // One long step equals many short ones (exactness, not an integrator).
  const PlantState one = step_plant(PlantState{}, u, 0.3, m, c, 0.0, 0.0);
  EXPECT_NEAR(one.q, s.q, 1e-12);
}

TEST(Plant, CoulombFrictionSticksBelowBreakawayAndSubtractsAbove) {
  const double m = 0.00682, c = 0.01964, fc = 0.05;
  PlantState s{1.0, 0.0};
  s = step_plant(s, 0.049, 0.01, m, c, fc, 0.0);
  EXPECT_EQ(s.q, 1.0);
  EXPECT_EQ(s.v, 0.0);
  s = step_plant(s, -0.05, 0.01, m, c, fc, 0.0);
  EXPECT_EQ(s.v, 0.0);
  // above breakaway: like a frictionless drive pushed by u - fc
  const PlantState a = step_plant(PlantState{0, 0}, 0.08, 0.02, m, c, fc, 0.0);
  const PlantState b = step_plant(PlantState{0, 0}, 0.03, 0.02, m, c, 0.0, 0.0);
  EXPECT_NEAR(a.q, b.q, 1e-15);
  EXPECT_NEAR(a.v, b.v, 1e-13);
}

TEST(Plant, CoastingDriveStopsAtTheClosedFormDistanceAndStaysStopped) {
  const double m = 0.00682, c = 0.01964, fc = 0.05, v0 = 2.0, tau = m / c;
  // v(t) = -fc/c + (v0 + fc/c) e^{-t/tau}: zero at t* = tau ln(1 + v0 c / fc)
  const double tstar = tau * std::log(1 + v0 * c / fc);
  const double dist = -fc / c * tstar + (v0 + fc / c) * tau * (1 - std::exp(-tstar / tau));
  PlantState s{0.0, v0};
  for (int k = 0; k < 1000; ++k) s = step_plant(s, 0.0, 1e-3, m, c, fc, 0.0);
  EXPECT_EQ(s.v, 0.0);
  EXPECT_NEAR(s.q, dist, 1e-12);
  // reversal inside one step: pushed back hard, it passes zero and continues
  const PlantState r = step_plant(PlantState{0.0, 0.01}, -0.5, 1e-3, m, c, fc, 0.0);
  EXPECT_LT(r.v, 0.0);
}

TEST(Smc, RampLagWithCoulombFrictionIsFcOverKsWnWithoutAdaptation) {
  machines::AxisDrive a = x_axis();
  a.gamma = 0;  // no disturbance adaptation: the friction leaves a lag
  const double ks = 0.4, fc = 0.2, V = 50.0, T = 1e-3;
  PlantState p;
  SmcState st;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * T;
    const double u = smc_control(a, ks, T, st, V * t, V, 0.0, p.q);
    p = step_plant(p, u, T, a.m, a.c, fc, 0.0);
  }
  const double t = 3000 * T;
  // measure at the sample: e = q_ref - q
  EXPECT_NEAR(V * t - p.q, fc / (ks * a.wn), 1e-9);
  // with adaptation the lag vanishes
  a.gamma = 25;
  PlantState p2;
  SmcState st2;
  for (int k = 0; k < 20000; ++k) {
    const double u = smc_control(a, ks, T, st2, V * k * T, V, 0.0, p2.q);
    p2 = step_plant(p2, u, T, a.m, a.c, fc, 0.0);
  }
  EXPECT_NEAR(V * 20000 * T - p2.q, 0.0, 1e-7);
}

TEST(Ppi, RampLagWithoutIntegralIsFcOverKvKp) {
  machines::AxisDrive a = x_axis();
  a.ki = 0;
  const double fc = 0.2, V = 30.0, T = 1e-3;
  PlantState p;
  PpiState st;
  for (int k = 0; k < 4000; ++k) {
    const double u = ppi_control(a, T, st, V * k * T, V, p.q);
    p = step_plant(p, u, T, a.m, a.c, fc, 0.0);
  }
  EXPECT_NEAR(V * 4000 * T - p.q, fc / (a.kv * a.kp), 1e-9);
}

// Simulate the linear loop from a perturbation: grows iff rho > 1.
double loop_growth(const machines::AxisDrive& a, double ks, bool smc) {
  PlantState p{0.001, 0.0};
  SmcState s;
  PpiState q;
  double early = 0, late = 0;
  for (int k = 0; k < 400; ++k) {
    const double u = smc ? smc_control(a, ks, 1e-3, s, 0, 0, 0, p.q) : ppi_control(a, 1e-3, q, 0, 0, p.q);
    p = step_plant(p, u, 1e-3, a.m, a.c, 0, 0);
    if (k < 10) early = std::max(early, std::abs(p.q));
    if (k >= 390) late = std::max(late, std::abs(p.q));
  }
  return late / early;
}

TEST(Stability, PrintedXGainsAreUnstableAt1kHzAndTheClampedOnesAreNot) {
  const machines::AxisDrive a = x_axis();
  const double rho = smc_spectral_radius(a, a.ks, 1e-3);
  EXPECT_GT(rho, 1.0);
  EXPECT_GT(loop_growth(a, a.ks, true), 1e3);
  machines::Drives d;
  d.axes = {a};
  const double ks = used_ks(a, d);
  EXPECT_NEAR(ks, 0.5 * a.m / 1e-3, 1e-15);
  EXPECT_LT(smc_spectral_radius(a, ks, 1e-3), 1.0);
  EXPECT_LT(loop_growth(a, ks, true), 1e-3);
  EXPECT_LT(ppi_spectral_radius(a, 1e-3), 1.0);
  EXPECT_LT(loop_growth(a, 0, false), 1e-1);
  // and at a ten times faster loop the printed gains are stable
  EXPECT_LT(smc_spectral_radius(a, a.ks, 1e-4), 1.0);
}

// Without adaptation (Gamma = 0) or integral (ki = 0) the fourth state does
// not act on the loop (its eigenvalue 1 is a constant d_hat / an unused
// sum): the loop is stable when the simulation says so (it decays).
TEST(Stability, NoAdaptationOrIntegralIsNotAnInstability) {
  machines::AxisDrive a = x_axis();
  a.gamma = 0;
  a.ki = 0;
  machines::Drives d;
  d.axes = {a};
  const double ks = used_ks(a, d);
  EXPECT_LT(smc_spectral_radius(a, ks, 1e-3), 1.0);
  EXPECT_LT(loop_growth(a, ks, true), 1e-3);
  EXPECT_LT(ppi_spectral_radius(a, 1e-3), 1.0);
  EXPECT_LT(loop_growth(a, 0, false), 1e-1);
}

}  // namespace
}  // namespace pivot::servo

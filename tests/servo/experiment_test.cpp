// The Section-4 experiment end to end: reversal times in closed form, the
// friction root search, the estimators on the real run.
#include "pivot/servo/experiment.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pivot/machines/config.hpp"

namespace pivot::servo {
namespace {

machines::Drives sencer_drives() {
  const machines::LoadResult r = machines::load(PIVOT_SOURCE_DIR "/machines/sencer-ac.yaml");
  EXPECT_TRUE(r.config && r.config->drives);
  return *r.config->drives;
}

TEST(Experiment, ReversalTimesAreTheClosedFormOfThePath) {
  const machines::Drives d = sencer_drives();
  std::vector<ServoSample> run;
  RunOptions opt;
  opt.rotary_coulomb_V = 0.0;
  run_experiment(d, opt, run);
  const Summary s = summarise(d, opt, run);
  // at cruise s = V (t - Ta/2), l = s / sqrt(475); a reverses at l = pi/2 + k pi, c at l = k pi
  const double V = 50, Ta = 1.5 * V / 1500, k = std::sqrt(475.0);
  auto t_of = [&](double l) { return k * l / V + Ta / 2; };
  ASSERT_EQ(s.a_reversals_s.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(s.a_reversals_s[i], t_of(std::numbers::pi * (0.5 + i)), 1e-5);
  ASSERT_EQ(s.c_reversals_s.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(s.c_reversals_s[i], t_of(std::numbers::pi * (1 + i)), 1e-5);
  EXPECT_NEAR(s.duration_s, 273.87 / V + Ta, 2e-3);
}

TEST(Experiment, PeaksAreFoundByProminence) {
  const std::vector<double> t = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  const std::vector<double> y = {0, 10, 8, 9, 2, 20, 19.5, 20.1, 0};
  const std::vector<Peak> p = prominent_peaks(t, y, 3.0);
  // 10 (prominence 10 - 2 = 8), 9 (9 - 8 = 1: no), 20 (20 - 19.5: no), 20.1 (20.1 - 0 ... highest)
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].t_s, 1);
  EXPECT_EQ(p[1].t_s, 7);
}

TEST(Experiment, FrictionRootSearchHitsThreeHundredMicrometres) {
  const machines::Drives d = sencer_drives();
  std::vector<ServoSample> run;
  RunOptions opt;
  const TuneResult t = tune_rotary_friction(d, opt, 300.0, run);
  ASSERT_TRUE(t.ok);
  EXPECT_NEAR(t.peak_um, 300.0, 1e-2);
  opt.rotary_coulomb_V = t.rotary_coulomb_V;
  run_experiment(d, opt, run);
  const Summary s = summarise(d, opt, run);
  EXPECT_NEAR(s.peak_um, 300.0, 1e-2);
  // the largest peaks sit at a-axis reversals (within 0.3 s after one)
  ASSERT_GE(s.peaks.size(), 1u);
  const Peak* top = &s.peaks[0];
  for (const Peak& p : s.peaks)
    if (p.um > top->um) top = &p;
  bool near_a = false;
  for (double r : s.a_reversals_s) near_a = near_a || (top->t_s >= r - 0.05 && top->t_s <= r + 0.3);
  EXPECT_TRUE(near_a) << top->t_s;
  // the estimators on the real run: compensated better than shifted
  EXPECT_LT(s.compensated.max_abs_err_um, s.shifted.max_abs_err_um);
  EXPECT_LT(s.max_dev_metric_a_urad, s.max_dev_a_urad);
}

}  // namespace
}  // namespace pivot::servo

// Distance calibration of the hybrid machine (calibration/distance.hpp) and
// its machine file (machines/hybrid.hpp): file forms and their errors,
// identifiability found from the Jacobian, recovery of planted deviations,
// the default experiment on machines/exechon.yaml (numbers pinned in
// docs/hybrid.md), the hole-pattern test piece and the undeclared-effect loop.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "pivot/calibration/calibrate.hpp"  // with distance.hpp: one ParameterResult, one NotIdentifiable
#include "pivot/calibration/distance.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/machines/hybrid.hpp"

namespace calib = pivot::calib;
namespace hyb = pivot::kin::hybrid;
namespace machines = pivot::machines;

namespace {

machines::HybridConfig exechon() {
  const machines::HybridLoadResult r = machines::load_hybrid(std::string(PIVOT_SOURCE_DIR) + "/machines/exechon.yaml");
  for (const auto& d : r.diagnostics) ADD_FAILURE() << pivot::format(d);
  return *r.config;
}

bool has(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }

std::string first_error(const std::vector<pivot::Diagnostic>& ds) { return ds.empty() ? "" : pivot::format(ds[0]); }

}  // namespace

TEST(HybridMachineFile, LoadsTheShippedMachineWithTable3AsTruth) {
  const machines::HybridConfig c = exechon();
  EXPECT_EQ(c.name, "exechon");
  EXPECT_NEAR(c.actual.p(hyb::kLam2) - c.nominal.p(hyb::kLam2), 1.060, 1e-12);
  EXPECT_NEAR(c.actual.p(hyb::kZa) - c.nominal.p(hyb::kZa), -1.533, 1e-12);
  EXPECT_NEAR((c.actual.p(hyb::kRx) - c.nominal.p(hyb::kRx)) * 180.0 / M_PI, -0.120, 1e-12);
  EXPECT_NEAR(c.nominal.limits.leg_min_mm, 563.0, 0.0);
  EXPECT_NEAR(c.nominal.limits.a_max_rad * 180.0 / M_PI, 115.0, 1e-12);
  // The serial loader refuses it with a pointer to the right one.
  const machines::LoadResult lr = machines::load(std::string(PIVOT_SOURCE_DIR) + "/machines/exechon.yaml");
  EXPECT_FALSE(lr.config);
  ASSERT_FALSE(lr.diagnostics.empty());
  EXPECT_NE(lr.diagnostics[0].message.find("load_hybrid"), std::string::npos);
  // ... and the hybrid loader refuses a serial machine with one error at its kind.
  const machines::HybridLoadResult hr =
      machines::load_hybrid(std::string(PIVOT_SOURCE_DIR) + "/machines/bc-trunnion.yaml");
  EXPECT_FALSE(hr.config);
  ASSERT_EQ(hr.diagnostics.size(), 1u);
  EXPECT_NE(pivot::format(hr.diagnostics[0]).find("error: kind: expected hybrid-tripod"), std::string::npos);
}

TEST(HybridMachineFile, BadValuesPointAtTheNode) {
  const std::string text =
      "name: x\nkind: hybrid-tripod\ntrue_geometry:\n  lam1: 0.5\n  lamm: 0.1\n  b1: .nan\nstrokes:\n  legs_mm: [900, "
      "500]\n";
  const machines::HybridLoadResult r = machines::load_hybrid_text(text, "m.yaml");
  EXPECT_FALSE(r.config);
  ASSERT_EQ(r.diagnostics.size(), 3u);
  EXPECT_EQ(pivot::format(r.diagnostics[0]).rfind("m.yaml:5:3: error: true_geometry: unknown parameter 'lamm'", 0), 0u)
      << pivot::format(r.diagnostics[0]);
  EXPECT_EQ(pivot::format(r.diagnostics[1]).rfind("m.yaml:6:7: error: true_geometry.b1", 0), 0u)
      << pivot::format(r.diagnostics[1]);
  EXPECT_EQ(pivot::format(r.diagnostics[2]).rfind("m.yaml:8:12: error: strokes.legs_mm: min must be below max", 0), 0u)
      << pivot::format(r.diagnostics[2]);
}

TEST(AacmmCsv, RoundTripAndErrorsAtLineAndColumn) {
  const machines::HybridConfig c = exechon();
  calib::AacmmPlan plan;
  plan.poses = 6;
  plan.distances = 10;
  calib::AacmmData d;
  std::string err;
  ASSERT_TRUE(calib::synthesize_aacmm(c.actual, plan, d, err)) << err;
  d.machine = "exechon";
  calib::AacmmData back;
  std::vector<pivot::Diagnostic> diags;
  ASSERT_TRUE(calib::parse_aacmm_csv(calib::format_aacmm_csv(d), "p.csv", back, diags)) << first_error(diags);
  ASSERT_EQ(back.poses.size(), 6u);
  EXPECT_EQ(back.machine, "exechon");
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR((back.poses[i].q - d.poses[i].q).norm(), 0.0, 1e-9);
    EXPECT_NEAR((back.poses[i].point_mm - d.poses[i].point_mm).norm(), 0.0, 1e-6);
  }
  EXPECT_EQ(back.pairs.size(), 15u);  // no pair file: all pairs
  ASSERT_TRUE(calib::parse_pairs_csv(calib::format_pairs_csv(d), "q.csv", back, diags)) << first_error(diags);
  EXPECT_EQ(back.pairs, d.pairs);

  const std::string head = "# pivot aacmm v1\npose,L1_mm,L2_mm,L3_mm,A_deg,C_deg,x_mm,y_mm,z_mm\n";
  auto bad = [&](const std::string& text) {
    calib::AacmmData x;
    std::vector<pivot::Diagnostic> ds;
    EXPECT_FALSE(calib::parse_aacmm_csv(text, "p.csv", x, ds));
    return first_error(ds);
  };
  EXPECT_EQ(bad(head + "0,700,700,700,0,0,1,2,3\n1,700,700,700,0,0,nan,2,3\n"),
            "p.csv:4:19: error: x_mm: expected a finite number, got 'nan'");
  EXPECT_EQ(bad(head + "0,700,700,700,0,0,1,2,3\n1,700,700,700,0,0,4,5,6\n"),
            "p.csv:4:3: error: duplicated pose: the same axis readings as pose 0 (line 3); its distance would carry no "
            "information");
  EXPECT_EQ(bad(head + "0,700,700,700,0,0,1,2,3\n2,700,700,710,0,0,4,5,6\n"),
            "p.csv:4:1: error: pose: expected 1 (poses are numbered 0, 1, ... in order), got 2");
  EXPECT_EQ(bad("pose,L1_mm\n"), "p.csv:1:1: error: expected '# pivot aacmm v1' as the first line");
  EXPECT_EQ(bad("# pivot aacmm v1\npose,L1,L2\n"),
            "p.csv:2:1: error: expected the header 'pose,L1_mm,L2_mm,L3_mm,A_deg,C_deg,x_mm,y_mm,z_mm'");

  calib::AacmmData two;
  ASSERT_TRUE(calib::parse_aacmm_csv(head + "0,700,700,700,0,0,1,2,3\n1,700,700,710,0,0,4,5,6\n", "p.csv", two, diags));
  std::vector<pivot::Diagnostic> ds;
  EXPECT_FALSE(calib::parse_pairs_csv("i,j\n0,1\n0,2\n", "q.csv", two, ds));
  EXPECT_EQ(first_error(ds), "q.csv:3:3: error: j: pose 2 out of range (the data has poses 0..1)");
  ds.clear();
  EXPECT_FALSE(calib::parse_pairs_csv("i,j\n0,1\n1,0\n", "q.csv", two, ds));
  EXPECT_EQ(first_error(ds), "q.csv:3:1: error: duplicated pair (first on line 2)");
}

TEST(DistanceCalibration, ANonClosingPoseIsAnErrorAtItsLine) {
  const machines::HybridConfig c = exechon();
  const std::string text =
      "# pivot aacmm v1\npose,L1_mm,L2_mm,L3_mm,A_deg,C_deg,x_mm,y_mm,z_mm\n"
      "0,700,700,700,0,0,1,2,3\n1,563,700,1400,0,0,4,5,6\n2,710,720,730,10,20,7,8,9\n";
  calib::AacmmData d;
  std::vector<pivot::Diagnostic> ds;
  ASSERT_TRUE(calib::parse_aacmm_csv(text, "p.csv", d, ds));
  calib::DistanceReport rep;
  EXPECT_FALSE(calib::identify_distances(c.nominal, d, {}, rep, ds));
  ASSERT_EQ(ds.size(), 1u);
  EXPECT_EQ(pivot::format(ds[0]).rfind("p.csv:4:1: error: pose 1: the closure of the tripod does not converge", 0), 0u)
      << pivot::format(ds[0]);
}

TEST(DistanceCalibration, FindsTheRedundantAndTiedParametersAndRecoversPlantedOnes) {
  const machines::HybridConfig c = exechon();
  // Truth: Table 3 deviations on the identifiable parameters only (the ones
  // the tool fixes are planted 0, so every planted value is recoverable).
  calib::AacmmPlan plan;
  plan.accuracy_mm = 0.0;  // exact data first
  calib::AacmmData d;
  std::string err;
  hyb::HybridModel truth = c.actual;
  truth.p(hyb::kLam4) = c.nominal.p(hyb::kLam4);
  truth.p(hyb::kB3Y) = c.nominal.p(hyb::kB3Y);
  truth.p(hyb::kRy) = c.nominal.p(hyb::kRy);
  truth = hyb::make_model(truth.p);
  ASSERT_TRUE(calib::synthesize_aacmm(truth, plan, d, err)) << err;
  calib::DistanceOptions opt;
  opt.effect_loop = false;
  calib::DistanceReport rep;
  std::vector<pivot::Diagnostic> ds;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, opt, rep, ds)) << first_error(ds);
  std::vector<int> ni;
  for (const auto& n : rep.not_identifiable) ni.push_back(n.index);
  // lam3/lam4 enter only as their sum; B1Y/B3Y only as their mean; the
  // platform rotation about the hinge is a relabelling (B1Z, B3Z, w2y, Ry):
  // three null directions, 23 identifiable as in the paper.
  EXPECT_EQ(ni, (std::vector<int>{hyb::kLam4, hyb::kB3Y, hyb::kRy}));
  EXPECT_EQ(rep.identified.size(), 23u);
  for (const calib::ParameterResult& pr : rep.parameters) {
    const double planted = (truth.p(pr.index) - c.nominal.p(pr.index)) / hyb::unit_factor(pr.index);
    EXPECT_NEAR(pr.value, planted, 1e-6) << hyb::kParamNames[static_cast<std::size_t>(pr.index)];
  }
  EXPECT_LT(rep.rms_after_um, 1e-3);

  // With the arm's 0.018 mm: every parameter within 4 sigma of the planted one.
  plan.accuracy_mm = 0.018;
  plan.seed = 7;
  ASSERT_TRUE(calib::synthesize_aacmm(truth, plan, d, err)) << err;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, opt, rep, ds)) << first_error(ds);
  for (const calib::ParameterResult& pr : rep.parameters) {
    if (!pr.estimated) continue;
    const double planted = (truth.p(pr.index) - c.nominal.p(pr.index)) / hyb::unit_factor(pr.index);
    EXPECT_LT(std::abs(pr.value - planted), 4.0 * pr.sigma) << hyb::kParamNames[static_cast<std::size_t>(pr.index)];
    EXPECT_GT(pr.sigma, 0.0);
  }
}

namespace {

std::string names(const std::vector<int>& idx) {
  std::string s;
  for (int i : idx) s += (s.empty() ? "" : " ") + std::string(hyb::kParamNames[static_cast<std::size_t>(i)]);
  return s;
}

}  // namespace

// The default experiment of docs/hybrid.md (`pivot aacmm-synth --machine
// exechon -o p.csv && pivot calibrate --aacmm p.csv --machine exechon`):
// seed 1, 102 poses, 2432 distances, 0.018 mm, truth = Table 3 (4th run).
TEST(DistanceCalibration, DefaultExperimentOnTheShippedMachine) {
  const machines::HybridConfig c = exechon();
  calib::AacmmData d;
  std::string err;
  ASSERT_TRUE(calib::synthesize_aacmm(c.actual, calib::AacmmPlan{}, d, err)) << err;
  ASSERT_EQ(d.poses.size(), 102u);
  ASSERT_EQ(d.pairs.size(), 2432u);
  calib::DistanceReport rep;
  std::vector<pivot::Diagnostic> ds;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, {}, rep, ds)) << first_error(ds);
  std::vector<int> weak;
  for (const auto& w : rep.weak) weak.push_back(w.index);
  const hyb::HybridModel ident = hyb::make_model(rep.identified_params, c.nominal.limits);
  const calib::HolePitches before = calib::drill_hole_pattern(c.nominal, c.actual);
  const calib::HolePitches after = calib::drill_hole_pattern(ident, c.actual);
  ASSERT_TRUE(before.ok);
  ASSERT_TRUE(after.ok);
  std::printf(
      "rms %.3f -> %.3f um (floor %.3f), iterations %zu, condition %.1f, point sigma %.4f mm\nweak: %s\n"
      "holes before D %.4f %.4f %.4f %.4f E %.4f %.4f %.4f %.4f\nholes after  D %.4f %.4f %.4f %.4f E %.4f "
      "%.4f %.4f %.4f\n",
      rep.rms_before_um, rep.rms_after_um, rep.noise_floor_um, rep.iterations.size() - 1, rep.condition_number,
      rep.point_sigma_mm, names(weak).c_str(), before.d_error_mm[0], before.d_error_mm[1], before.d_error_mm[2],
      before.d_error_mm[3], before.e_error_mm[0], before.e_error_mm[1], before.e_error_mm[2], before.e_error_mm[3],
      after.d_error_mm[0], after.d_error_mm[1], after.d_error_mm[2], after.d_error_mm[3], after.e_error_mm[0],
      after.e_error_mm[1], after.e_error_mm[2], after.e_error_mm[3]);
  // A correct model leaves the arm's noise: accuracy * sqrt(2/3) = 14.70 um.
  EXPECT_NEAR(rep.noise_floor_um, 14.697, 1e-3);
  EXPECT_GT(rep.rms_after_um, 0.8 * rep.noise_floor_um);
  EXPECT_LT(rep.rms_after_um, 1.1 * rep.noise_floor_um);
  EXPECT_GT(rep.rms_before_um, 20.0 * rep.noise_floor_um);
  EXPECT_TRUE(rep.effects.empty());
  EXPECT_FALSE(rep.unexplained);
  EXPECT_EQ(rep.identified.size(), 23u);
  EXPECT_LE(rep.iterations.size(), 8u);  // start + <= 7 Gauss-Newton steps
  // The noise the data show is the plan's (0.0104 mm per coordinate).
  EXPECT_NEAR(rep.point_sigma_mm, 0.018 / std::sqrt(3.0), 0.1 * 0.018 / std::sqrt(3.0));
  EXPECT_GT(before.max_abs_mm(), 0.05);
  EXPECT_LT(after.max_abs_mm(), 0.2 * before.max_abs_mm());
  // The figures of docs/hybrid.md (deterministic: seeded mt19937_64 + Box-Muller).
  EXPECT_NEAR(rep.rms_before_um, 1102.376, 0.01);
  EXPECT_NEAR(rep.rms_after_um, 13.400, 0.01);
  EXPECT_NEAR(rep.condition_number, 1016.0, 1.0);
  EXPECT_EQ(names(weak), "b1 b2 b3 f e B1X B1Y B1Z B2X B2Y B2Z B3X B3Z w2y w2z Rx");
  EXPECT_NEAR(before.max_abs_mm(), 0.1176, 1e-4);
  EXPECT_LT(after.max_abs_mm(), 0.001);
  // The paper's non-reproducing list is inside pivot's weak set.
  for (int i : {hyb::kB1, hyb::kB2, hyb::kB3, hyb::kF, hyb::kE, hyb::kB1Y, hyb::kB2X, hyb::kB2Z, hyb::kW2z})
    EXPECT_TRUE(has(weak, i)) << hyb::kParamNames[static_cast<std::size_t>(i)];
}

TEST(DistanceCalibration, LevenbergMarquardtReachesTheSameMinimum) {
  const machines::HybridConfig c = exechon();
  calib::AacmmPlan plan;
  plan.poses = 60;
  plan.distances = 1200;
  plan.seed = 3;
  calib::AacmmData d;
  std::string err;
  ASSERT_TRUE(calib::synthesize_aacmm(c.actual, plan, d, err)) << err;
  calib::DistanceOptions gn, lm;
  gn.effect_loop = lm.effect_loop = false;
  lm.method = calib::DistanceMethod::LevenbergMarquardt;
  calib::DistanceReport a, b;
  std::vector<pivot::Diagnostic> ds;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, gn, a, ds));
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, lm, b, ds));
  EXPECT_NEAR(a.rms_after_um, b.rms_after_um, 1e-3);
  for (std::size_t k = 0; k < a.parameters.size(); ++k) {
    if (a.parameters[k].estimated) {
      EXPECT_NEAR(a.parameters[k].value, b.parameters[k].value, 0.1 * a.parameters[k].sigma);
    }
  }
}

// Issue 12 §4: the true machine also has leg scale errors and a C zero error
// that the 26 parameters cannot express.
TEST(DistanceCalibration, TheEffectLoopFindsTheUndeclaredEffects) {
  const machines::HybridConfig c = exechon();
  hyb::Params p = c.actual.p;
  p(hyb::kScale1) += 100e-6;
  p(hyb::kScale2) += -80e-6;
  p(hyb::kScale3) += 120e-6;
  p(hyb::kC0) += 0.02 * M_PI / 180.0;
  const hyb::HybridModel truth = hyb::make_model(p, c.actual.limits);
  calib::AacmmData d;
  std::string err;
  ASSERT_TRUE(calib::synthesize_aacmm(truth, calib::AacmmPlan{}, d, err)) << err;
  calib::DistanceReport rep;
  std::vector<pivot::Diagnostic> ds;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, {}, rep, ds)) << first_error(ds);
  std::vector<int> added;
  for (const auto& e : rep.effects) added.push_back(e.index);
  const hyb::HybridModel ident = hyb::make_model(rep.identified_params, c.nominal.limits);
  calib::DistanceOptions paper_only;
  paper_only.effect_loop = false;
  calib::DistanceReport rep23;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, paper_only, rep23, ds));
  const hyb::HybridModel ident23 = hyb::make_model(rep23.identified_params, c.nominal.limits);
  const calib::HolePitches h23 = calib::drill_hole_pattern(ident23, truth);
  const calib::HolePitches hall = calib::drill_hole_pattern(ident, truth);
  std::printf("effects: %s; rms 23 %.3f -> %.3f um (floor %.3f); holes max %.4f -> %.4f mm\n", names(added).c_str(),
              rep.rms_23_um, rep.rms_after_um, rep.noise_floor_um, h23.max_abs_mm(), hall.max_abs_mm());
  for (const auto& pr : rep.parameters)
    if (pr.index >= hyb::kPaperParams)
      std::printf("  %s = %.4f +- %.4f\n", hyb::kParamNames[static_cast<std::size_t>(pr.index)].data(), pr.value,
                  pr.sigma);
  EXPECT_GT(rep.rms_23_um, 1.25 * rep.noise_floor_um);  // structure left by the 23
  EXPECT_TRUE(rep23.unexplained);
  EXPECT_TRUE(has(added, hyb::kC0));
  EXPECT_FALSE(rep.unexplained);
  EXPECT_LT(rep.rms_after_um, 1.1 * rep.noise_floor_um);
  for (const auto& pr : rep.parameters) {
    if (pr.index == hyb::kC0) {
      EXPECT_LT(std::abs(pr.value - 0.02), 4.0 * pr.sigma);
    }
  }
}

// Repeated trials (new noise and arm placement each): the spread of each
// estimate must match the sigma the tool predicts from one trial (the
// sandwich covariance; the naive sigma^2 (J^T J)^-1 is too small).
TEST(DistanceCalibration, MonteCarloSpreadMatchesThePredictedSigma) {
  const machines::HybridConfig c = exechon();
  calib::AacmmPlan plan;
  plan.poses = 60;
  plan.distances = 1200;
  plan.seed = 100;
  calib::DistanceOptions opt;
  opt.effect_loop = false;
  const calib::MonteCarloResult mc = calib::monte_carlo(c.nominal, c.actual, plan, 8, opt);
  ASSERT_EQ(mc.trials, 8);
  calib::AacmmData d;
  std::string err;
  ASSERT_TRUE(calib::synthesize_aacmm(c.actual, plan, d, err)) << err;
  calib::DistanceReport rep;
  std::vector<pivot::Diagnostic> ds;
  ASSERT_TRUE(calib::identify_distances(c.nominal, d, opt, rep, ds));
  std::vector<double> ratio;
  for (const auto& pr : rep.parameters)
    if (pr.estimated && pr.index < hyb::kPaperParams)
      ratio.push_back(mc.stddev[static_cast<std::size_t>(pr.index)] / pr.sigma);
  ASSERT_EQ(ratio.size(), 23u);
  std::sort(ratio.begin(), ratio.end());
  const double median = ratio[ratio.size() / 2];
  std::printf("MC spread / predicted sigma: median %.3f (min %.3f, max %.3f); non-reproducing: %s\n", median,
              ratio.front(), ratio.back(), names(mc.non_reproducing).c_str());
  EXPECT_GT(median, 0.6);
  EXPECT_LT(median, 1.6);
}

// Both calibration reports list their parameters in the one
// calib::ParameterResult (the two headers once defined it twice and could not
// be included together).
TEST(CalibrationResults, BothReportsShareOneParameterType) {
  static_assert(
      std::is_same_v<decltype(calib::CalibrationReport::parameters), decltype(calib::DistanceReport::parameters)>);
  static_assert(std::is_same_v<decltype(calib::CalibrationReport::not_identifiable),
                               decltype(calib::DistanceReport::not_identifiable)>);
  const calib::ParameterResult named{"b_pivot.x", "mm", "B line point x", 1.5, 0.1};
  EXPECT_EQ(named.index, -1);
  EXPECT_FALSE(named.estimated);
}

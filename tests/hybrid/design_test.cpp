// D-optimal pose selection for the distance calibration (issue 12 §2
// "beyond the paper"). Oracles: the identifiability found independently by
// identify_distances on the distances; local optimality of the exchange
// checked by evaluating every single swap; the measured gain as the
// identification's own condition number and sandwich sigmas (a different
// computation from the design criterion) on the same seed.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numeric>

#include "pivot/calibration/distance.hpp"
#include "pivot/machines/hybrid.hpp"

namespace {

namespace calib = pivot::calib;
namespace hyb = pivot::kin::hybrid;

pivot::machines::HybridConfig exechon() {
  auto r = pivot::machines::load_hybrid(std::filesystem::path(PIVOT_SOURCE_DIR) / "machines/exechon.yaml");
  EXPECT_TRUE(r.config.has_value());
  return *r.config;
}

std::vector<hyb::HybridJoints> joints(const calib::AacmmData& d) {
  std::vector<hyb::HybridJoints> q;
  for (const calib::AacmmPose& p : d.poses) q.push_back(p.q);
  return q;
}

// The candidates of a small plan: the first 16 poses of the seed's draw.
std::vector<hyb::HybridJoints> small_candidates(const pivot::machines::HybridConfig& c) {
  calib::AacmmPlan plan;
  plan.poses = 16;
  plan.distances = 10;
  calib::AacmmData d;
  std::string err;
  EXPECT_TRUE(calib::synthesize_aacmm(c.actual, plan, d, err)) << err;
  return joints(d);
}

// The design figures of `subset` of `cand` (n = its size) on the same
// scaling, computed apart from any exchange: that subset first, no passes.
calib::DesignSummary subset_summary(const pivot::machines::HybridConfig& c, const std::vector<hyb::HybridJoints>& cand,
                                    const std::vector<int>& subset) {
  std::vector<hyb::HybridJoints> order;
  std::vector<char> used(cand.size(), 0);
  for (int i : subset) {
    order.push_back(cand[static_cast<std::size_t>(i)]);
    used[static_cast<std::size_t>(i)] = 1;
  }
  for (std::size_t k = 0; k < cand.size(); ++k)
    if (!used[k]) order.push_back(cand[k]);
  calib::DesignSummary t;
  EXPECT_EQ(calib::d_optimal_poses(c.nominal, order, static_cast<int>(subset.size()), t, 0).size(), subset.size());
  return t;
}

// Every single swap of a chosen pose for an outside candidate: the
// criterion `value_of(swapped set)` stays at most `bound`.
template <class ValueOf>
void expect_no_better_swap(const std::vector<int>& chosen, int candidates, ValueOf&& value_of, double bound) {
  for (std::size_t out = 0; out < chosen.size(); ++out)
    for (int in = 0; in < candidates; ++in) {
      if (std::find(chosen.begin(), chosen.end(), in) != chosen.end()) continue;
      std::vector<int> swapped = chosen;
      swapped[out] = in;
      EXPECT_LE(value_of(swapped), bound) << "swap " << chosen[out] << " -> " << in;
    }
}

TEST(DOptimal, NoSingleSwapImprovesTheChosenSetAndTheStartIsTheRandomPlan) {
  const auto c = exechon();
  const std::vector<hyb::HybridJoints> cand = small_candidates(c);
  const int n = 12;
  calib::DesignSummary s;
  const std::vector<int> chosen = calib::d_optimal_poses(c.nominal, cand, n, s);
  ASSERT_EQ(static_cast<int>(chosen.size()), n);
  EXPECT_GE(s.log_det_selected, s.log_det_first);
  auto log_det_of = [&](const std::vector<int>& subset) { return subset_summary(c, cand, subset).log_det_first; };
  std::vector<int> first(n);
  std::iota(first.begin(), first.end(), 0);
  EXPECT_NEAR(log_det_of(first), s.log_det_first, 1e-6);
  EXPECT_NEAR(log_det_of(chosen), s.log_det_selected, 1e-6);
  expect_no_better_swap(chosen, static_cast<int>(cand.size()), log_det_of, s.log_det_selected + 1e-6);
}

// The seed's plan (defaults: 102 random poses, 2432 distances, 0.018 mm,
// seed 1) and the same plan with its 102 poses chosen by `design` of 1000
// candidates, both identified on the nominal without the effect loop.
struct PlanComparison {
  bool ok = false;
  calib::DistanceReport random, optimal;
  calib::DesignSummary design;
};
PlanComparison compare_plans(const pivot::machines::HybridConfig& c, calib::AacmmPlan::Design design) {
  PlanComparison pc;
  calib::AacmmPlan random_plan;
  calib::AacmmPlan optimal_plan = random_plan;
  optimal_plan.design = design;
  optimal_plan.candidates = 1000;
  calib::AacmmData dr, dd;
  std::string err;
  if (!calib::synthesize_aacmm(c.actual, random_plan, dr, err) ||
      !calib::synthesize_aacmm(c.actual, optimal_plan, dd, err, &c.nominal, &pc.design)) {
    ADD_FAILURE() << err;
    return pc;
  }
  EXPECT_EQ(dd.poses.size(), 102u);
  EXPECT_EQ(dd.pairs.size(), 2432u);
  calib::DistanceOptions opt;
  opt.effect_loop = false;
  std::vector<pivot::Diagnostic> diags;
  pc.ok = calib::identify_distances(c.nominal, dr, opt, pc.random, diags) &&
          calib::identify_distances(c.nominal, dd, opt, pc.optimal, diags);
  return pc;
}

// The seed's plan (102 random poses, 2432 distances) against 102 D-optimal
// poses of 1000 candidates with the same 2432 distances, same seed, same run.
TEST(DOptimal, MeasuredGainOverTheSeedsPlanAtTheSameNumberOfDistances) {
  const auto c = exechon();
  const PlanComparison pc = compare_plans(c, calib::AacmmPlan::Design::DOptimal);
  ASSERT_TRUE(pc.ok);
  const calib::DistanceReport &rr = pc.random, &rd = pc.optimal;
  const calib::DesignSummary& design = pc.design;
  // The design's identifiable subset is the identification's (found apart).
  EXPECT_EQ(design.identifiable, rr.identified);
  EXPECT_EQ(rd.identified, rr.identified);
  EXPECT_GT(design.log_det_selected, design.log_det_first);

  std::cout << "[ design ] condition number: random " << rr.condition_number << ", D-optimal " << rd.condition_number
            << "; D-efficiency x" << design.d_efficiency_gain << " (" << design.exchanges << " exchanges)\n";
  std::vector<double> ratios;
  for (std::size_t k = 0; k < rr.parameters.size(); ++k) {
    const calib::ParameterResult& a = rr.parameters[k];
    const calib::ParameterResult& b = rd.parameters[k];
    ASSERT_EQ(a.index, b.index);
    if (!a.estimated) continue;
    ratios.push_back(b.sigma / a.sigma);
    std::cout << "[ design ] sigma " << hyb::kParamNames[static_cast<std::size_t>(a.index)] << ": " << a.sigma << " -> "
              << b.sigma << "\n";
  }
  std::sort(ratios.begin(), ratios.end());
  const double median = ratios[ratios.size() / 2];
  double geo = 0.0;
  for (double r : ratios) geo += std::log(r);
  geo = std::exp(geo / static_cast<double>(ratios.size()));
  std::cout << "[ design ] sigma ratio D-optimal / random: median " << median << ", geometric mean " << geo
            << ", worst " << ratios.back() << "\n";
  EXPECT_LT(rd.condition_number, rr.condition_number);
  EXPECT_LT(geo, 0.8);
  EXPECT_LT(median, 0.8);
  // The design does not make the fit worse: the residual stays at the noise floor.
  EXPECT_LT(rd.rms_after_um, 1.25 * rd.noise_floor_um);
}

// E-optimal: with 4 candidates outside the 12 chosen every swap is tried
// exactly, so no single swap may raise the smallest eigenvalue. Oracle for
// a subset's smallest eigenvalue: the D routine with no passes on that
// subset first (the same information matrix, computed apart from the
// E exchange).
TEST(EOptimal, NoSingleSwapRaisesTheSmallestEigenvalue) {
  const auto c = exechon();
  const std::vector<hyb::HybridJoints> cand = small_candidates(c);
  const int n = 12;
  calib::DesignSummary s;
  const std::vector<int> chosen = calib::e_optimal_poses(c.nominal, cand, n, s);
  ASSERT_EQ(static_cast<int>(chosen.size()), n);
  EXPECT_GE(s.min_eig_selected, s.min_eig_first);
  auto min_eig_of = [&](const std::vector<int>& subset) { return subset_summary(c, cand, subset).min_eig_first; };
  std::vector<int> first(n);
  std::iota(first.begin(), first.end(), 0);
  EXPECT_NEAR(min_eig_of(first), s.min_eig_first, 1e-9 * std::max(1.0, s.min_eig_first));
  EXPECT_NEAR(min_eig_of(chosen), s.min_eig_selected, 1e-9 * std::max(1.0, s.min_eig_selected));
  expect_no_better_swap(chosen, static_cast<int>(cand.size()), min_eig_of, s.min_eig_selected * (1.0 + 1e-6));
}

// The seed's plan against 102 E-optimal poses of 1000 candidates, same 2432
// distances, same seed: the smallest eigenvalue of the design and the
// identification's own sigmas (sandwich covariance on the distances).
TEST(EOptimal, MeasuredGainOverTheSeedsPlanAtTheSameNumberOfDistances) {
  const auto c = exechon();
  const PlanComparison pc = compare_plans(c, calib::AacmmPlan::Design::EOptimal);
  ASSERT_TRUE(pc.ok);
  const calib::DistanceReport &rr = pc.random, &re = pc.optimal;
  const calib::DesignSummary& design = pc.design;
  EXPECT_EQ(re.identified, rr.identified);
  EXPECT_GT(design.min_eig_selected, design.min_eig_first);
  std::cout << "[ design ] E-optimal: smallest eigenvalue " << design.min_eig_first << " -> " << design.min_eig_selected
            << " (x" << design.min_eig_selected / design.min_eig_first << ", " << design.exchanges << " exchanges, "
            << design.passes << " passes); condition number random " << rr.condition_number << ", E-optimal "
            << re.condition_number << "\n";
  double worst_r = 0.0, worst_e = 0.0, geo = 0.0;
  int count = 0;
  for (std::size_t k = 0; k < rr.parameters.size(); ++k) {
    const calib::ParameterResult& a = rr.parameters[k];
    const calib::ParameterResult& b = re.parameters[k];
    ASSERT_EQ(a.index, b.index);
    if (!a.estimated) continue;
    std::cout << "[ design ] sigma " << hyb::kParamNames[static_cast<std::size_t>(a.index)] << ": " << a.sigma << " -> "
              << b.sigma << "\n";
    if (hyb::param_unit(a.index) == hyb::Unit::Mm)
      worst_r = std::max(worst_r, a.sigma), worst_e = std::max(worst_e, b.sigma);
    geo += std::log(b.sigma / a.sigma);
    ++count;
  }
  geo = std::exp(geo / count);
  std::cout << "[ design ] E-optimal / random: largest length sigma " << worst_r << " -> " << worst_e
            << " mm, geometric mean sigma ratio " << geo << "\n";
  EXPECT_LT(re.condition_number, rr.condition_number);
  EXPECT_LT(worst_e, worst_r);
  EXPECT_LT(re.rms_after_um, 1.25 * re.noise_floor_um);
}

}  // namespace

// Google Benchmark of the hybrid machine (issue 12 §5): FK and IK poses per
// second, and the identification of the default plan (102 poses, 2432
// distances; target < 1 s).
//   cmake --build build --target pivot_hybrid_bench && build/tests/bench/pivot_hybrid_bench
#include <benchmark/benchmark.h>

#include "pivot/calibration/distance.hpp"
#include "pivot/machines/hybrid.hpp"

namespace hyb = pivot::kin::hybrid;
namespace calib = pivot::calib;

namespace {

const pivot::machines::HybridConfig& exechon() {
  static const pivot::machines::HybridConfig c =
      *pivot::machines::load_hybrid(std::string(PIVOT_SOURCE_DIR) + "/machines/exechon.yaml").config;
  return c;
}

std::vector<hyb::HybridJoints> poses() {
  calib::AacmmPlan plan;
  plan.distances = 1;
  calib::AacmmData d;
  std::string err;
  calib::synthesize_aacmm(exechon().actual, plan, d, err);
  std::vector<hyb::HybridJoints> q;
  for (const auto& p : d.poses) q.push_back(p.q);
  return q;
}

void BM_HybridForward(benchmark::State& st) {
  const hyb::HybridModel& m = exechon().actual;
  const std::vector<hyb::HybridJoints> q = poses();
  std::size_t i = 0;
  for (auto _ : st) {
    const hyb::HybridFk f = hyb::forward(m, q[i++ % q.size()]);  // from home: a cold closure
    benchmark::DoNotOptimize(f.tip);
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_HybridForward);

void BM_HybridInverse(benchmark::State& st) {
  const hyb::HybridModel& m = exechon().actual;
  const std::vector<hyb::HybridJoints> q = poses();
  std::vector<Eigen::Vector3d> tips;
  for (const auto& qq : q) tips.push_back(hyb::forward(m, qq).tip);
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t k = i++ % q.size();
    const hyb::HybridIk ik = hyb::inverse(m, tips[k], q[k](3), q[k](4), m.home);
    benchmark::DoNotOptimize(ik.q);
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_HybridInverse);

void BM_DistanceIdentificationDefaultPlan(benchmark::State& st) {
  calib::AacmmData d;
  std::string err;
  calib::synthesize_aacmm(exechon().actual, calib::AacmmPlan{}, d, err);
  calib::DistanceOptions opt;
  opt.effect_loop = st.range(0) != 0;
  for (auto _ : st) {
    calib::DistanceReport r;
    std::vector<pivot::Diagnostic> diags;
    calib::identify_distances(exechon().nominal, d, opt, r, diags);
    benchmark::DoNotOptimize(r.rms_after_um);
  }
}
BENCHMARK(BM_DistanceIdentificationDefaultPlan)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

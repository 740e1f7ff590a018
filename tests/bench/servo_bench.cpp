// pivot servo: the Section-4 experiment (5.5 s at 1 kHz, five drives, true
// contour-error search and every estimator per sample), and the friction
// root search. Issue 11 target: the experiment simulated and analysed in
// < 50 ms.
//   cmake --build build --target pivot_servo_bench && build/tests/bench/pivot_servo_bench
#include <benchmark/benchmark.h>

#include "pivot/machines/config.hpp"
#include "pivot/servo/experiment.hpp"

namespace {

pivot::machines::Drives drives() {
  const pivot::machines::LoadResult r = pivot::machines::load(PIVOT_SOURCE_DIR "/machines/sencer-ac.yaml");
  return *r.config->drives;
}

void BM_Section4Experiment(benchmark::State& state) {
  const pivot::machines::Drives d = drives();
  pivot::servo::RunOptions opt;
  opt.rotary_coulomb_V = 0.0826;
  std::vector<pivot::servo::ServoSample> run;
  pivot::servo::run_experiment(d, opt, run);  // sizes the buffer once
  for (auto _ : state) {
    pivot::servo::run_experiment(d, opt, run);
    const pivot::servo::Summary s = pivot::servo::summarise(d, opt, run);
    benchmark::DoNotOptimize(s.peak_um);
  }
  state.counters["axis_samples_per_s"] =
      benchmark::Counter(static_cast<double>(run.size()) * 5.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Section4Experiment)->Unit(benchmark::kMillisecond);

void BM_FrictionRootSearch(benchmark::State& state) {
  const pivot::machines::Drives d = drives();
  std::vector<pivot::servo::ServoSample> run;
  for (auto _ : state) {
    const pivot::servo::TuneResult t = pivot::servo::tune_rotary_friction(d, {}, 300.0, run);
    benchmark::DoNotOptimize(t.rotary_coulomb_V);
  }
}
BENCHMARK(BM_FrictionRootSearch)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

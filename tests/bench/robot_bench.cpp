// The full robot calibration loop on the 700 real poses of
// ../shared/data/abb-irb120-lt (import excluded):
//   cmake --build build --target robot_bench && build/tests/bench/robot_bench
// BM_RobotLoop700/1: analytic Jacobians (the default); /0: the same loop with
// finite-difference Jacobians (as before the analytic chain Jacobian), so one
// run gives the before/after ratio on an equally loaded machine.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "pivot/calibration/robot_calibrate.hpp"
#include "pivot/machines/robot.hpp"

namespace {

void BM_RobotLoop700(benchmark::State& state) {
  using namespace pivot;
  const std::filesystem::path dir = std::filesystem::path(PIVOT_SHARED_DIR) / "data/abb-irb120-lt/full_run";
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  machines::RobotLoadResult lr = machines::load_robot(std::string(PIVOT_SOURCE_DIR) + "/machines/abb-irb120.yaml");
  if (!calib::import_abb_lt(dir, 1, d, diags) || !lr.config) {
    state.SkipWithError("abb-irb120-lt data or machine file missing");
    return;
  }
  for (auto _ : state) {
    calib::RobotCalibrationReport r;
    calib::RobotModel m;
    calib::RobotCalibrationOptions o;
    o.analytic_jacobian = state.range(0) != 0;
    calib::calibrate_robot(d, lr.config->robot, o, r, m, diags);
    benchmark::DoNotOptimize(r.final_fit.rms_mm);
  }
}
BENCHMARK(BM_RobotLoop700)->Arg(1)->Arg(0)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();

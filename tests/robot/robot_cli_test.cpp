// The interface contract of issue 13, through the command functions:
//   pivot import abb-lt DIR -o DATA.csv [--first-row N]
//   pivot calibrate DATA.csv --machine abb-irb120 --save-model M.json
//   pivot predict M.json DATA.csv --json R.json   (rms_mm, p95_mm, max_mm)
// and the shipped model programs/robot/abb-irb120.model.json re-fitted.
#include <gtest/gtest.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pivot/app/calibrate.hpp"
#include "pivot/app/robot_cli.hpp"
#include "pivot/calibration/robot_calibrate.hpp"
#include "../support/machines.hpp"  // machines/ by name from any working directory

using namespace pivot;
namespace fs = std::filesystem;

namespace {

int run(std::vector<std::string> args, std::string& out, std::string& err) {
  CLI::App app{"pivot"};
  app.require_subcommand(1);
  app::add_calibrate_commands(app);
  app::add_robot_commands(app);
  std::vector<const char*> argv = {"pivot"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    err = e.what();
    return 2;
  }
  std::ostringstream o, e;
  int rc = 2;
  if (app::robot_command_parsed())
    rc = app::run_robot_command(o, e);
  else if (app::calibrate_command_parsed())
    rc = app::run_calibrate_command(o, e);
  out = o.str();
  err = e.str();
  return rc;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

double json_number(const std::string& j, const std::string& key) {
  const size_t at = j.find("\"" + key + "\": ");
  if (at == std::string::npos) return NAN;
  return std::stod(j.substr(at + key.size() + 4));
}

}  // namespace

TEST(RobotCli, ImportCalibratePredictAndTheShippedModel) {
  const fs::path dir = fs::path(PIVOT_SHARED_DIR) / "data/abb-irb120-lt/full_run";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " absent";
  const fs::path tmp = fs::temp_directory_path() / ("pivot_robot_cli_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  std::string out, err;
  ASSERT_EQ(run({"import", "abb-lt", dir.string(), "-o", (tmp / "data.csv").string()}, out, err), 0) << err;
  EXPECT_NE(out.find("700 poses (seq 1-700)"), std::string::npos) << out;
  ASSERT_EQ(run({"calibrate", (tmp / "data.csv").string(), "--machine", "abb-irb120", "--save-model",
                 (tmp / "m.json").string(), "--json", (tmp / "report.json").string()},
                out, err),
            0)
      << err;
  const std::string cal_out = out;
  ASSERT_EQ(
      run({"predict", (tmp / "m.json").string(), (tmp / "data.csv").string(), "--json", (tmp / "r.json").string()}, out,
          err),
      0)
      << err;
  const std::string r = slurp(tmp / "r.json");
  const double rms = json_number(r, "rms_mm"), p95 = json_number(r, "p95_mm"), mx = json_number(r, "max_mm");
  EXPECT_GT(rms, 0);
  EXPECT_LE(rms, p95 * 1.5);
  EXPECT_LE(p95, mx);
  EXPECT_NE(r.find("\"predicted_mm\": ["), std::string::npos);
  EXPECT_NE(r.find("\"measured_mm\": ["), std::string::npos);
  // Pinned figures of the real run (docs/robot.md; measured with the command above).
  EXPECT_NE(cal_out.find("rank 33"), std::string::npos) << cal_out;
  const std::string rep = slurp(tmp / "report.json");
  EXPECT_NEAR(json_number(rep, "noise_floor_um"), 4.1, 0.1);
  EXPECT_NE(rep.find("\"joints\": \"commanded\""), std::string::npos);
  {
    // validation RMS after the geometry step (second step) and of the last step
    const size_t geo = rep.find("\"step\": \"+ identifiable geometry\"");
    ASSERT_NE(geo, std::string::npos);
    const std::string g = rep.substr(rep.find("\"validation\":", geo));
    EXPECT_NEAR(json_number(g, "rms_mm"), 0.3100, 0.003);
  }
  // predict on the data it was fitted on reproduces the fit's own figure.
  const size_t fin = rep.find("\"final\": {\"poses\"");
  ASSERT_NE(fin, std::string::npos);
  EXPECT_NEAR(json_number(rep.substr(fin), "rms_mm"), rms, 1e-6);
  EXPECT_NEAR(rms, 0.0993, 0.002);

  // The shipped model is what this command gives on rows 1-700.
  const fs::path shipped = fs::path(PIVOT_SOURCE_DIR) / "programs/robot/abb-irb120.model.json";
  ASSERT_TRUE(fs::exists(shipped));
  calib::RobotModel a, b;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(calib::read_robot_model(slurp(shipped), shipped.string(), a, diags));
  ASSERT_TRUE(calib::read_robot_model(slurp(tmp / "m.json"), "m.json", b, diags));
  EXPECT_EQ(a.effects, b.effects);
  EXPECT_EQ(a.joints, b.joints);
  calib::RobotData d;
  ASSERT_TRUE(calib::read_robot_csv(tmp / "data.csv", d, diags));
  std::vector<calib::RobotPrediction> pa, pb;
  calib::predict_robot(a, d, pa);
  calib::predict_robot(b, d, pb);
  ASSERT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i].predicted_mm - pb[i].predicted_mm).norm());
  EXPECT_LT(worst, 1e-4) << "re-fitted model predicts differently from the shipped one";
  fs::remove_all(tmp);
}

TEST(RobotCli, BadInput) {
  std::string out, err;
  EXPECT_EQ(run({"import", "abb-lt", "/nonexistent-dir", "-o", "/tmp/x.csv"}, out, err), 1);
  EXPECT_NE(err.find("measured_joints.txt: error: missing (required)"), std::string::npos) << err;
  const fs::path tmp = fs::temp_directory_path() / ("pivot_robot_cli_bad_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  {
    std::ofstream o(tmp / "m.json");
    o << "{\"format\": \"pivot-robot-model v1\",\n \"joints\": 3}\n";
  }
  {
    std::ofstream o(tmp / "d.csv");
    o << "# format: robot-lt v1\n1,2\n";
  }
  EXPECT_EQ(run({"predict", (tmp / "m.json").string(), (tmp / "d.csv").string()}, out, err), 1);
  EXPECT_NE(err.find("m.json:2:"), std::string::npos) << err;
  EXPECT_EQ(run({"calibrate", (tmp / "d.csv").string(), "--machine", "abb-irb120"}, out, err), 1);
  EXPECT_NE(err.find("d.csv:2:1: error: expected 31 comma-separated fields, got 2"), std::string::npos) << err;
  // A robot-only option on other data is a usage error, not silently ignored.
  EXPECT_EQ(run({"calibrate", PIVOT_SOURCE_DIR "/programs/calibration/01_pivots_only.csv", "--machine", "bc-trunnion",
                 "--save-model", (tmp / "x.json").string()},
                out, err),
            2);
  EXPECT_NE(err.find("--save-model applies to serial-robot data only"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(tmp / "x.json"));
  fs::remove_all(tmp);
}

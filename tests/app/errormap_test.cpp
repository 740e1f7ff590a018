// pivot errormap on the shipped experiment (programs/errormap): the error
// maps come out of NC programs run on the virtual machine (G31 touches of
// the virtual probe, the O9810 nine-touch macro, DPRNT logs), and are checked
// here against the closed form of SCIENCE.md §1 computed from the raw numbers
// of the reconstruction (not from the report's own closed-form field):
//   C sweep radius = |dC_xy|, B sweep radius = |dB_xz|,
//   dB, dC = true pivot - the pivot the mode believes (G54 for dpp/rtdfo,
//   the P1970x page for rtcp/tw), stored values inflated by +0.250 mm and
//   G54 Y by a further +0.057 mm.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "../support/trace_csv.hpp"
#include "pivot/app/calibrate.hpp"
#include "pivot/sim/diff.hpp"
#include "pivot/app/errormap.hpp"
#include "pivot/app/post.hpp"
#include "pivot/app/run.hpp"
#include "pivot/machines/config.hpp"
#include "../support/support.hpp"

namespace fs = std::filesystem;

namespace {

using pivot::test::read_file;

const fs::path kDir = fs::path(PIVOT_SOURCE_DIR) / "programs" / "errormap";
const char* kModes[] = {"dpp", "rtdfo", "rtcp", "tw"};

// SCIENCE.md §1, mm
const Eigen::Vector3d kTrueB(-300.000, -200.000, -450.000), kTrueC(-299.996, -200.006, -450.0);
const Eigen::Vector3d kStoredB(-299.998, -200.000, -450.003), kStoredC(-299.997, -200.004, -450.0);
const Eigen::Vector3d kStoredG54(-299.988, -200.004, -450.003);

struct Expect {
  double c_g54, c_p, b_g54, b_p;  // um
};
Expect closed_form(double inflate, double extra_y) {
  const Eigen::Vector3d inf = Eigen::Vector3d::Constant(inflate);
  const Eigen::Vector3d g = kStoredG54 + inf + Eigen::Vector3d(0, extra_y, 0);
  const Eigen::Vector3d pb = kStoredB + inf, pc = kStoredC + inf;
  auto xy = [](const Eigen::Vector3d& v) { return std::hypot(v.x(), v.y()) * 1000.0; };
  auto xz = [](const Eigen::Vector3d& v) { return std::hypot(v.x(), v.z()) * 1000.0; };
  return {xy(kTrueC - g), xy(kTrueC - pc), xz(kTrueB - g), xz(kTrueB - pb)};
}

// The folders of this run are removed when the tests end.
struct RemoveTempFolders : ::testing::Environment {
  void TearDown() override {
    const std::string prefix = "pivot-errormap-test-" + std::to_string(::getpid()) + "-";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(fs::temp_directory_path(), ec))
      if (e.path().filename().string().rfind(prefix, 0) == 0) fs::remove_all(e.path(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kRemoveTempFolders =
    ::testing::AddGlobalTestEnvironment(new RemoveTempFolders);

fs::path tmp(const std::string& tag) {
  fs::path d = fs::temp_directory_path() / ("pivot-errormap-test-" + std::to_string(::getpid()) + "-" + tag);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The report's "<key>": value inside modes.<mode>.maps.<map> (our own writer's layout).
double report_value(const std::string& json, const std::string& mode, int map, const std::string& key) {
  size_t m = json.find("\"" + mode + "\": {");
  EXPECT_NE(m, std::string::npos) << mode;
  size_t p = json.find("\"" + std::to_string(map) + "\": {", m);
  EXPECT_NE(p, std::string::npos) << mode << " map " << map;
  size_t k = json.find("\"" + key + "\": ", p);
  EXPECT_NE(k, std::string::npos) << key;
  return std::stod(json.substr(k + key.size() + 4));
}
std::vector<double> report_list(const std::string& json, const std::string& mode, int map, const std::string& key) {
  size_t m = json.find("\"" + mode + "\": {");
  size_t p = json.find("\"" + std::to_string(map) + "\": {", m);
  size_t k = json.find("\"" + key + "\": [", p);
  std::vector<double> v;
  std::stringstream ss(json.substr(k + key.size() + 5, json.find(']', k) - k - key.size() - 5));
  for (std::string f; std::getline(ss, f, ',');) v.push_back(std::stod(f));
  return v;
}

// A copy of the experiment folder with the setup's text edited.
fs::path edited_copy(const std::string& tag, const std::string& from, const std::string& to) {
  fs::path d = tmp(tag);
  for (const auto& e : fs::directory_iterator(kDir))
    if (e.is_regular_file()) fs::copy_file(e.path(), d / e.path().filename());
  std::string s = read_file(kDir / "setup.yaml");
  const std::string machine = "machine: ../../machines/bc-trunnion.yaml";
  s.replace(s.find(machine), machine.size(),
            "machine: " + (fs::path(PIVOT_SOURCE_DIR) / "machines/bc-trunnion.yaml").string());
  if (!from.empty()) {
    size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    s.replace(at, from.size(), to);
  }
  std::ofstream(d / "setup.yaml") << s;
  return d;
}

std::string run_errormap(const fs::path& setup, const fs::path& json, std::optional<fs::path> work = std::nullopt) {
  pivot::app::ErrormapRequest rq;
  rq.setup = setup;
  rq.json = json;
  rq.quiet = true;
  rq.work_dir = work;
  std::ostringstream out, err;
  EXPECT_EQ(pivot::app::errormap_command(rq, out, err), 0) << err.str();
  return read_file(json);
}

TEST(Errormap, NoiseFreeRadiiEqualTheClosedFormToTenNanometres) {
  const fs::path d = tmp("shipped");
  const std::string j = run_errormap(kDir / "setup.yaml", d / "r.json");
  const Expect e = closed_form(0.250, 0.057);
  for (const char* mode : kModes) {
    const bool g54 = std::string(mode) == "dpp" || std::string(mode) == "rtdfo";
    for (int map = 1; map <= 3; ++map) {
      EXPECT_NEAR(report_value(j, mode, map, "radius_um"), g54 ? e.c_g54 : e.c_p, 0.01) << mode << " map " << map;
      // a full circle: every indexation is one radius from the map average
      for (double dist : report_list(j, mode, map, "dist_from_mean_um"))
        EXPECT_NEAR(dist, g54 ? e.c_g54 : e.c_p, 0.01) << mode << " map " << map;
    }
    EXPECT_NEAR(report_value(j, mode, 4, "radius_um"), g54 ? e.b_g54 : e.b_p, 0.01) << mode;
    EXPECT_LT(report_value(j, mode, 1, "circle_rms_um"), 0.01) << mode;
  }
}

TEST(Errormap, LocationEstimatesRecoverTheMismatchOfEachMode) {
  const fs::path d = tmp("estimates");
  const std::string j = run_errormap(kDir / "setup.yaml", d / "r.json");
  const Eigen::Vector3d inf = Eigen::Vector3d::Constant(0.250);
  const Eigen::Vector3d g = kStoredG54 + inf + Eigen::Vector3d(0, 0.057, 0);
  const Eigen::Vector3d dC_p = (kTrueC - (kStoredC + inf)) * 1000, dC_g = (kTrueC - g) * 1000;
  const Eigen::Vector3d dB_p = (kTrueB - (kStoredB + inf)) * 1000, dB_g = (kTrueB - g) * 1000;
  EXPECT_NEAR(report_value(j, "rtcp", 1, "dx0c_um"), dC_p.x(), 0.01);
  EXPECT_NEAR(report_value(j, "rtcp", 1, "dy0c_um"), dC_p.y(), 0.01);
  EXPECT_NEAR(report_value(j, "dpp", 1, "dx0c_um"), dC_g.x(), 0.01);
  EXPECT_NEAR(report_value(j, "dpp", 1, "dy0c_um"), dC_g.y(), 0.01);
  EXPECT_NEAR(report_value(j, "tw", 4, "dx0b_um"), dB_p.x(), 0.01);
  EXPECT_NEAR(report_value(j, "tw", 4, "dz0b_um"), dB_p.z(), 0.01);
  EXPECT_NEAR(report_value(j, "rtdfo", 4, "dx0b_um"), dB_g.x(), 0.01);
  EXPECT_NEAR(report_value(j, "rtdfo", 4, "dz0b_um"), dB_g.z(), 0.01);
}

TEST(Errormap, PublishedTrendG54GroupLargerOnMapsOneToThreeNearlyEqualOnMapFour) {
  const fs::path d = tmp("trend");
  const std::string j = run_errormap(kDir / "setup.yaml", d / "r.json");
  for (int map = 1; map <= 3; ++map) {
    const double diff = report_value(j, "dpp", map, "radius_um") - report_value(j, "rtcp", map, "radius_um");
    EXPECT_GT(diff, 34.0) << map;  // the seed: 34-50 um larger for the G54 group
    EXPECT_LT(diff, 50.3) << map;
    EXPECT_NEAR(report_value(j, "rtdfo", map, "radius_um"), report_value(j, "dpp", map, "radius_um"), 0.01);
    EXPECT_NEAR(report_value(j, "tw", map, "radius_um"), report_value(j, "rtcp", map, "radius_um"), 0.01);
  }
  // map 4: the B sweep sees only the 9 um X discrepancy (x, z of the B line)
  const double d4 = report_value(j, "dpp", 4, "radius_um") - report_value(j, "rtcp", 4, "radius_um");
  EXPECT_GT(d4, 0.0);
  EXPECT_LT(d4, 9.0);
}

TEST(Errormap, WithTheSeedsProbeRepeatabilityRadiiStayWithinTheSpread) {
  const fs::path d = edited_copy("noise", "repeatability_um: 0 ", "repeatability_um: 1.3 ");
  const std::string j = run_errormap(d / "setup.yaml", d / "r.json");
  const Expect e = closed_form(0.250, 0.057);
  int differs = 0;
  for (const char* mode : kModes) {
    const bool g54 = std::string(mode) == "dpp" || std::string(mode) == "rtdfo";
    for (int map = 1; map <= 3; ++map) {
      const double r = report_value(j, mode, map, "radius_um");
      // 9-touch centres scatter ~ sigma; the reference at B = C = 0 shifts
      // every expected centre by its own error: a few sigma at most
      EXPECT_NEAR(r, g54 ? e.c_g54 : e.c_p, 3 * 1.3) << mode << " map " << map;
      differs += std::abs(r - (g54 ? e.c_g54 : e.c_p)) > 0.01;
      EXPECT_GT(report_value(j, mode, map, "circle_rms_um"), 0.05) << "noise must show in the circle fit";
    }
  }
  EXPECT_GT(differs, 8);
}

TEST(Errormap, SweepingInflationAndMismatchMovesTheMapsByTheClosedForm) {
  const struct { double inflate, extra; } cases[] = {{0.0, 0.0}, {0.100, 0.057}, {0.250, 0.0}, {0.250, 0.120}};
  for (const auto& c : cases) {
    const std::string tag = "sweep-" + std::to_string(static_cast<int>(c.inflate * 1000)) + "-" +
                            std::to_string(static_cast<int>(c.extra * 1000));
    fs::path d = edited_copy(tag, "inflate_mm: 0.250", "inflate_mm: " + std::to_string(c.inflate));
    std::string s = read_file(d / "setup.yaml");
    const std::string from = "g54_extra_mm: [0, 0.057, 0]";
    s.replace(s.find(from), from.size(), "g54_extra_mm: [0, " + std::to_string(c.extra) + ", 0]");
    std::ofstream(d / "setup.yaml") << s;
    const std::string j = run_errormap(d / "setup.yaml", d / "r.json");
    const Expect e = closed_form(c.inflate, c.extra);
    EXPECT_NEAR(report_value(j, "dpp", 1, "radius_um"), e.c_g54, 0.01) << tag;
    EXPECT_NEAR(report_value(j, "rtcp", 2, "radius_um"), e.c_p, 0.01) << tag;
    EXPECT_NEAR(report_value(j, "rtdfo", 4, "radius_um"), e.b_g54, 0.01) << tag;
    EXPECT_NEAR(report_value(j, "tw", 3, "radius_um"), e.c_p, 0.01) << tag;
  }
}

// The same probing program in a G54 mode and a P1970x mode: their actual
// tool-tip traces (block ends, table frame) differ where the two beliefs
// differ; at C = 180 deg of map 1 the positioning points are 2 |dC_G54 -
// dC_P1970x|_xy apart, the largest anywhere in the map.
TEST(Errormap, DiffOfActualTracesShowsTheMismatchPerIndexation) {
  const fs::path d = tmp("diff");
  run_errormap(kDir / "setup.yaml", d / "r.json", d / "work");
  ASSERT_TRUE(fs::exists(d / "work" / "offsets"));
  ASSERT_TRUE(fs::exists(d / "work" / "params.log"));
  for (const char* mode : {"dpp", "rtcp"}) {
    pivot::app::RunRequest rq;
    rq.program = kDir / (std::string("map1_") + mode + ".nc");
    rq.setup = kDir / "setup.yaml";
    rq.offsets = d / "work" / "offsets";
    rq.params = d / "work" / "params";
    rq.save_offsets = false;
    rq.trace = d / (std::string(mode) + ".csv");
    rq.trace_options.endpoints_only = true;
    rq.trace_options.decimals = 7;
    rq.quiet = true;
    std::ostringstream out, err;
    ASSERT_EQ(pivot::app::run_program(rq, out, err), 0) << err.str();
  }
  const std::vector<pivot::test::TraceRow> a = pivot::test::read_trace(d / "dpp.csv");
  const std::vector<pivot::test::TraceRow> b = pivot::test::read_trace(d / "rtcp.csv");
  ASSERT_EQ(a.size(), b.size());
  const Eigen::Vector3d inf = Eigen::Vector3d::Constant(0.250);
  const Eigen::Vector3d g = kStoredG54 + inf + Eigen::Vector3d(0, 0.057, 0), pc = kStoredC + inf;
  const double expected_max = 2.0 * std::hypot(g.x() - pc.x(), g.y() - pc.y());
  auto act = [](const pivot::test::TraceRow& r) {
    return Eigen::Vector3d(r.v.at("act_x"), r.v.at("act_y"), r.v.at("act_z"));
  };
  // positioning blocks of the main program (not the touches inside O9810,
  // whose contact points also differ along the probing direction)
  double max_dev = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].source.find("map1_dpp.nc") != std::string::npos) {
      EXPECT_NE(b[i].source.find("map1_rtcp.nc"), std::string::npos) << "samples not aligned at " << i;
      max_dev = std::max(max_dev, (act(a[i]) - act(b[i])).norm());
    }
  EXPECT_NEAR(max_dev, expected_max, 1e-6);
  // and pivot diff reports the same
  std::vector<pivot::Diagnostic> diags;
  pivot::sim::DiffOptions o;
  o.which = pivot::sim::DiffWhich::Actual;
  o.tol_mm = 0.001;
  pivot::sim::DiffResult r;
  ASSERT_TRUE(pivot::sim::diff_traces(d / "dpp.csv", d / "rtcp.csv", o, r, diags));
  EXPECT_EQ(r.only_in_a + r.only_in_b, 0);
  EXPECT_GE(r.max_tip_mm, expected_max - 1e-6);
  EXPECT_LT(r.max_tip_mm, expected_max + 1e-4);  // touches add their few-um shift along the probe axis
}

// The shipped programs are pivot post's output (programs/errormap/post_all.sh).
TEST(Errormap, ShippedProgramsAreWhatPivotPostWrites) {
  const pivot::machines::LoadResult lr =
      pivot::machines::load(fs::path(PIVOT_SOURCE_DIR) / "machines" / "bc-trunnion.yaml");
  ASSERT_TRUE(lr.config);
  const char* names[] = {"dpp", "rtdfo", "rtcp", "tw"};
  const pivot::kin::ProgrammingMode modes[] = {pivot::kin::ProgrammingMode::Dpp, pivot::kin::ProgrammingMode::Rtdfo,
                                               pivot::kin::ProgrammingMode::Rtcp, pivot::kin::ProgrammingMode::Tw};
  for (int map = 1; map <= 4; ++map) {
    pivot::post::ClData cl;
    std::vector<pivot::Diagnostic> diags;
    // post_all.sh passes the absolute path; the program quotes only the file name
    ASSERT_TRUE(pivot::post::read_cl(kDir / "cl" / ("map" + std::to_string(map) + ".csv"), cl, diags));
    for (int k = 0; k < 4; ++k) {
      pivot::post::PostOptions o;
      o.mode = modes[k];
      o.probe_macro = 9810;
      o.probe_radius_mm = 15.69;
      o.probe_clearance_mm = 3;
      o.probe_feed_mm_per_min = 200;
      o.program_number = 100 + 10 * map + k;
      o.title = "ERROR MAP " + std::to_string(map) + " - " + names[k];
      pivot::post::PostResult r;
      ASSERT_TRUE(pivot::post::postprocess(*lr.config, cl, o, r, diags));
      const fs::path shipped = kDir / ("map" + std::to_string(map) + "_" + names[k] + ".nc");
      EXPECT_EQ(r.program, read_file(shipped)) << shipped << ": rerun programs/errormap/post_all.sh and review";
    }
  }
}

TEST(Errormap, GoldenReportOfTheShippedExperiment) {
  const fs::path d = tmp("golden");
  std::string j = run_errormap(kDir / "setup.yaml", d / "r.json");
  const std::string setup_line = "\"setup\": \"" + (kDir / "setup.yaml").string() + "\"";
  ASSERT_NE(j.find(setup_line), std::string::npos);
  j.replace(j.find(setup_line), setup_line.size(), "\"setup\": \"programs/errormap/setup.yaml\"");
  const fs::path golden = fs::path(PIVOT_SOURCE_DIR) / "tests" / "golden" / "errormap" / "expected.json";
  if (std::getenv("PIVOT_UPDATE_GOLDEN")) {
    fs::create_directories(golden.parent_path());
    std::ofstream(golden) << j;
  }
  EXPECT_EQ(j, read_file(golden)) << "review, then PIVOT_UPDATE_GOLDEN=1";
}

// pivot errormap -> pivot calibrate: the virtual machine carries an effect
// the controller's model lacks (an 8 um stand sag at B = +-90, machine.yaml of
// programs/calibration/errormap_sag); the probing programs measure it, the
// calibration loop must add load.sag with the right value and find the true
// pivots, with the residual at the noise floor.
TEST(Errormap, ProbeDataFeedsCalibrateEndToEnd) {
  const fs::path src = fs::path(PIVOT_SOURCE_DIR) / "programs" / "calibration" / "errormap_sag";
  const fs::path d = tmp("e2e");
  pivot::app::ErrormapRequest rq;
  rq.setup = src / "setup.yaml";
  rq.modes = {"rtcp"};
  rq.probe_sphere_out = d;
  rq.quiet = true;
  std::ostringstream out, err;
  ASSERT_EQ(pivot::app::errormap_command(rq, out, err), 0) << err.str();
  pivot::app::CalibrateRequest cq;
  cq.data = (d / "probe_sphere_rtcp.csv").string();
  cq.machine = (src / "machine.yaml").string();
  cq.json = d / "cal.json";
  std::ostringstream cout_, cerr_;
  ASSERT_EQ(pivot::app::calibrate_command(cq, cout_, cerr_), 0) << cerr_.str();
  const std::string j = read_file(d / "cal.json");
  // exactly one effect: load.sag
  const size_t ea = j.find("\"effects_added\"");
  ASSERT_NE(ea, std::string::npos);
  const std::string effects = j.substr(ea, j.find("\n  ]", ea) - ea);
  EXPECT_NE(effects.find("{\"name\": \"load.sag\""), std::string::npos) << effects;
  size_t added = 0;  // one delta_bic per added effect
  for (size_t p = effects.find("\"delta_bic\""); p != std::string::npos; p = effects.find("\"delta_bic\"", p + 1))
    ++added;
  EXPECT_EQ(added, 1u) << effects;
  auto field = [&](const std::string& text, const std::string& key) {
    const size_t k = text.find("\"" + key + "\": ");
    EXPECT_NE(k, std::string::npos) << key;
    return std::stod(text.substr(k + key.size() + 4));
  };
  const double sag = field(effects, "value"), sigma = field(effects, "sigma");
  EXPECT_NEAR(sag, 8.0, 4 * sigma + 0.05);
  EXPECT_LT(sigma, 0.5);
  EXPECT_EQ(j.find("\"unexplained\": true"), std::string::npos);
  EXPECT_LT(field(j, "rms_after_um"), 0.5 * std::sqrt(3.0) * 1.3);  // noise floor 0.5 um per coordinate
  EXPECT_GT(field(j, "rms_before_um"), 2.0);                        // the sag showed before
}

TEST(Errormap, ProbeLogsRoundTripAndBadLogsGiveFileLine) {
  const fs::path d = tmp("logs");
  pivot::app::ErrormapRequest rq;
  rq.setup = kDir / "setup.yaml";
  rq.json = d / "a.json";
  rq.logs_out = d / "logs";
  rq.quiet = true;
  std::ostringstream out, err;
  ASSERT_EQ(pivot::app::errormap_command(rq, out, err), 0) << err.str();
  // the logs, read back as a real machine's logs, give the same report
  pivot::app::ErrormapRequest back = rq;
  back.logs_out.reset();
  back.logs_in = d / "logs";
  back.json = d / "b.json";
  ASSERT_EQ(pivot::app::errormap_command(back, out, err), 0) << err.str();
  EXPECT_EQ(read_file(d / "a.json"), read_file(d / "b.json"));
  // a damaged line
  std::string log = read_file(d / "logs" / "map2_rtcp.log");
  size_t second = log.find('\n') + 1;
  log.insert(second, "90.0000,15.0000,abc,0,0,15.69\n");
  std::ofstream(d / "logs" / "map2_rtcp.log") << log;
  std::ostringstream err2;
  EXPECT_EQ(pivot::app::errormap_command(back, out, err2), 1);
  EXPECT_NE(err2.str().find("map2_rtcp.log:2:17: error: field 3 'abc' is not a number"), std::string::npos)
      << err2.str();
}

}  // namespace

// The four programming modes of SCIENCE.md section 1 on the BC trunnion:
// programs/20-23 put the tool tip on one sphere centre, 100 mm above the B
// pivot, at four B/C indexations, as DPP, RTDFO (G54.2), RTCP (G43.4) and
// TW (G68.2 + G53.1).
//  - On an error-free machine commanded and actual tips agree and every
//    mode reaches the same point.
//  - With the G54 pivot stored wrong (+57 um in Y), the actual error of the
//    G54 modes and of the P1970x modes each follow the closed form
//      e = (I - Ry(b)) dB + Ry(b) (I - Rz(c)) dC,  act - cmd = -(Ry Rz)^T e,
//    with dB, dC = true pivots - the pivots that mode believes.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

#include "pivot/app/run.hpp"
#include "../support/trace_csv.hpp"

namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
const char* kModes[] = {"20_sphere_dpp", "21_sphere_rtdfo", "22_sphere_rtcp", "23_sphere_tw"};

Eigen::Matrix3d ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

using Row = pivot::test::TraceRow;
using pivot::test::read_trace;

fs::path tmp() {
  fs::path d = fs::temp_directory_path() / ("pivot-modes-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

/// Run programs/<name>.nc (optionally with its G54 line replaced) and return
/// the block-end rows where the tip is at the sphere centre.
std::vector<Row> centre_rows(const std::string& name, const std::string& machine, const std::string& g54) {
  EXPECT_EQ(::chdir(PIVOT_SOURCE_DIR), 0);
  std::ifstream in("programs/" + name + ".nc");
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  const std::string line = "G10 L2 P1 X-300. Y-200. Z-450.";
  size_t at = text.find(line);
  EXPECT_NE(at, std::string::npos);
  if (!g54.empty()) text.replace(at, line.size(), g54);
  fs::path prog = tmp() / (name + ".nc");
  std::ofstream(prog) << text;
  pivot::app::RunRequest rq;
  rq.program = prog;
  rq.machine = machine;
  rq.trace = tmp() / (name + ".csv");
  rq.trace_options.endpoints_only = true;
  rq.trace_options.decimals = 10;
  rq.quiet = true;
  std::ostringstream out, err;
  EXPECT_EQ(pivot::app::run_program(rq, out, err), 0) << err.str();
  std::vector<Row> rows;
  for (const Row& r : read_trace(*rq.trace))
    if (r.kind == "G01" && std::abs(r.v.at("cmd_z") - 100.0) < 1e-6 && std::abs(r.v.at("cmd_x")) < 1e-6)
      rows.push_back(r);
  return rows;
}

fs::path error_free_machine() {
  fs::path p = tmp() / "bc-nominal.yaml";
  std::ifstream in(std::string(PIVOT_SOURCE_DIR) + "/machines/bc-trunnion.yaml");
  std::ofstream o(p);
  std::string l;
  while (std::getline(in, l)) {
    if (l.rfind("true_geometry:", 0) == 0) break;
    o << l << '\n';
  }
  return p;
}

}  // namespace

TEST(Modes, ErrorFreeMachineEveryModeReachesTheCentre) {
  fs::path m = error_free_machine();
  for (const char* name : kModes) {
    std::vector<Row> rows = centre_rows(name, m.string(), "");
    ASSERT_EQ(rows.size(), 4u) << name;
    for (const Row& r : rows) {
      EXPECT_NEAR(r.v.at("act_x"), 0.0, 1e-9) << name;
      EXPECT_NEAR(r.v.at("act_y"), 0.0, 1e-9) << name;
      EXPECT_NEAR(r.v.at("act_z"), 100.0, 1e-9) << name;
      for (const char* k : {"x", "y", "z", "i", "j", "k"})
        EXPECT_NEAR(r.v.at(std::string("act_") + k), r.v.at(std::string("cmd_") + k), 1e-9) << name << " " << k;
    }
  }
}

TEST(Modes, MismatchedG54FollowsTheClosedFormPerMode) {
  // bc-trunnion: true B line through (-300, -200, -450), true C line
  // through (-299.996, -200.006); the P1970x page (nominal) believes
  // (-300, -200) for both; G54 is stored 57 um off in Y.
  const Eigen::Vector3d pB_true(-300.0, -200.0, -450.0), pC_true(-299.996, -200.006, -450.0);
  const Eigen::Vector3d p1970x(-300.0, -200.0, -450.0);
  const Eigen::Vector3d g54(-300.0, -200.0 + 0.057, -450.0);
  const std::string g54_line = "G10 L2 P1 X-300. Y-199.943 Z-450.";
  for (const char* name : kModes) {
    const bool g54_mode =
        std::string(name).find("dpp") != std::string::npos || std::string(name).find("rtdfo") != std::string::npos;
    const Eigen::Vector3d believed = g54_mode ? g54 : p1970x;
    const Eigen::Vector3d dB = pB_true - believed, dC = pC_true - believed;
    std::vector<Row> rows = centre_rows(name, "bc-trunnion", g54_line);
    ASSERT_EQ(rows.size(), 4u) << name;
    for (const Row& r : rows) {
      const double b = r.v.at("B") * kDeg, c = r.v.at("C") * kDeg;
      // dB has no y part that matters for Ry; dC's z is along the C line.
      const Eigen::Vector3d e =
          (Eigen::Matrix3d::Identity() - ry(b)) * dB + ry(b) * (Eigen::Matrix3d::Identity() - rz(c)) * dC;
      const Eigen::Vector3d expected = -(ry(b) * rz(c)).transpose() * e;
      const Eigen::Vector3d got(r.v.at("act_x") - r.v.at("cmd_x"), r.v.at("act_y") - r.v.at("cmd_y"),
                                r.v.at("act_z") - r.v.at("cmd_z"));
      EXPECT_LT((got - expected).norm(), 2e-7) << name << " B " << r.v.at("B") << " C " << r.v.at("C") << "\n got "
                                               << got.transpose() << "\n expected " << expected.transpose();
    }
  }
}

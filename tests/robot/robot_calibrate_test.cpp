// The robot calibration loop: synthetic robots with planted effects
// recovered within their uncertainty, the identifiable-parameter count
// against Everett's closed form, saved models that round-trip, and pinned
// figures on the real ABB IRB 120 data (../shared/data/abb-irb120-lt).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "pivot/calibration/robot_calibrate.hpp"
#include "pivot/machines/robot.hpp"

using namespace pivot;
namespace rp = kin::robot_param;
namespace re = calib::robot_effect;
namespace fs = std::filesystem;

namespace {

kin::SerialRobot irb120() {
  machines::RobotLoadResult r = machines::load_robot(std::string(PIVOT_SOURCE_DIR) + "/machines/abb-irb120.yaml");
  EXPECT_TRUE(r.config.has_value());
  return r.config ? r.config->robot : kin::SerialRobot{};
}

// Seeded normal deviates: mt19937_64 + Box-Muller (not std::normal_distribution,
// whose sequence differs between standard libraries).
struct Normal {
  std::mt19937_64 g;
  explicit Normal(std::uint64_t seed) : g(seed) {}
  double uniform() { return (static_cast<double>(g() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  double operator()() {
    const double u1 = uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
};

// A truth model: registration like the real cell, tool reflectors ~0.2 m out.
calib::RobotModel truth_model() {
  calib::RobotModel m;
  m.robot = irb120();
  m.reflectors = {true, true, true};
  m.p(0) = 3000;
  m.p(1) = 350;
  m.p(2) = -620;
  m.p(5) = -2.59;
  m.p(4) = 0.01;
  m.p(3) = -0.003;
  const double tools[3][3] = {{75, 88, 217}, {-60, 95, 190}, {10, -110, 205}};
  for (int k = 0; k < 3; ++k)
    for (int a = 0; a < 3; ++a) m.p(rp::tool(k, a)) = tools[k][a];
  return m;
}

calib::RobotData synth(const calib::RobotModel& truth, int n, double noise_mm, std::uint64_t seed,
                       const Eigen::Vector3d& fixed_drift_amp_mm = Eigen::Vector3d::Zero(), double fixed_tau = 0,
                       double (*bump_j3_rad)(double q3_deg) = nullptr) {
  Normal nd(seed);
  calib::RobotData d;
  d.file = "synthetic";
  const double lo[6] = {-150, -60, -80, -150, -100, -180}, hi[6] = {150, 80, 50, 150, 100, 180};
  const calib::RobotPose* prev = nullptr;
  d.poses.reserve(static_cast<size_t>(n));
  const Eigen::Vector3d fixed_ref[3] = {{2478.9, 547.6, -561.7}, {2910.3, 825.2, -558.0}, {2778.0, -5.6, -562.9}};
  for (int i = 0; i < n; ++i) {
    calib::RobotPose p;
    p.seq = i + 1;
    for (size_t j = 0; j < 6; ++j) {
      p.q_deg[j] = lo[j] + (hi[j] - lo[j]) * nd.uniform();
      p.q_cmd_deg[j] = p.q_deg[j];
    }
    calib::RobotPoseInput in = calib::robot_pose_input(truth, p, prev);
    if (bump_j3_rad) in.q_rad(2) += bump_j3_rad(p.q_deg[2]);
    const double t = p.seq - 1.0;
    const Eigen::Vector3d fdrift =
        fixed_tau > 0 ? Eigen::Vector3d(fixed_drift_amp_mm * (1 - std::exp(-t / fixed_tau))) : Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      p.tool_mm[static_cast<size_t>(k)] =
          calib::robot_predict(truth, truth.p, in, k) + fdrift + noise_mm * Eigen::Vector3d(nd(), nd(), nd());
      p.tool_ok[static_cast<size_t>(k)] = true;
      p.fixed_mm[static_cast<size_t>(k)] = fixed_ref[k] + fdrift + noise_mm * Eigen::Vector3d(nd(), nd(), nd());
      p.fixed_ok[static_cast<size_t>(k)] = true;
    }
    d.poses.push_back(p);
    prev = &d.poses.back();
  }
  return d;
}

const calib::RobotCalibrationReport::Estimate* estimate(const calib::RobotCalibrationReport& r, const std::string& s) {
  for (const auto& e : r.final_estimates)
    if (e.slot == s) return &e;
  return nullptr;
}

bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

/// The calibration tests' set-up: fit poses 1..fit_last, validate on the
/// rest up to `last`, measured joints, no distance comparison; the report,
/// model and diagnostics of calibrate().
class RobotCalibrate : public testing::Test {
 protected:
  static calib::RobotCalibrationOptions options(int fit_last, int last, std::vector<std::string> candidates = {}) {
    calib::RobotCalibrationOptions o;
    o.fit_first = 1;
    o.fit_last = fit_last;
    o.validation_first = fit_last + 1;
    o.validation_last = last;
    o.joints = calib::JointSource::Measured;
    if (!candidates.empty()) o.candidates = std::move(candidates);
    o.distance_comparison = false;
    return o;
  }
  bool calibrate(const calib::RobotData& d, const calib::RobotCalibrationOptions& o) {
    return calib::calibrate_robot(d, irb120(), o, r, m, diags);
  }
  calib::RobotCalibrationReport r;
  calib::RobotModel m;
  std::vector<Diagnostic> diags;
};

}  // namespace

TEST_F(RobotCalibrate, PlantedGeometryAndGravityComplianceAreRecovered) {
  calib::RobotModel truth = truth_model();
  // Geometric errors of a real arm's size (tens of um, tens of urad) ...
  truth.p(rp::link(1, rp::kDTheta)) = 3e-4;
  truth.p(rp::link(2, rp::kDTheta)) = -2e-4;
  truth.p(rp::link(1, rp::kDa)) = 0.15;
  truth.p(rp::link(2, rp::kDa)) = -0.08;
  truth.p(rp::link(3, rp::kDd)) = 0.12;
  truth.p(rp::link(1, rp::kDBeta)) = 1.5e-4;
  truth.p(rp::link(3, rp::kDAlpha)) = -2e-4;
  // ... and joint compliance under gravity: 150 urad at a 300 mm lever on J2, 100 on J3.
  truth.p(re::kComplianceJ2) = 5e-7;
  truth.p(re::kComplianceJ3) = 3.3e-7;
  const double noise = 0.005;
  const calib::RobotData d = synth(truth, 450, noise, 13);
  ASSERT_TRUE(calibrate(d, options(300, 450)));
  EXPECT_TRUE(has(r.final_effects, "compliance.J2"));
  EXPECT_TRUE(has(r.final_effects, "compliance.J3"));
  EXPECT_FALSE(has(r.final_effects, "backlash"));
  EXPECT_FALSE(has(r.final_effects, "drift.linear"));
  for (const char* s : {"compliance.J2", "compliance.J3"}) {
    const auto* e = estimate(r, s);
    ASSERT_NE(e, nullptr) << s;
    const double want = std::string(s) == "compliance.J2" ? 5e-7 : 3.3e-7;
    EXPECT_GT(e->sigma, 0);
    EXPECT_LT(std::abs(e->value - want), 3 * e->sigma) << s << " " << e->value << " +- " << e->sigma;
    EXPECT_LT(e->sigma, 0.1 * want) << s;
  }
  // After the loop only the noise is left: 3-D RMS of noise = noise * sqrt(3).
  const calib::RobotStep& last = r.steps.back();
  EXPECT_LT(last.validation.rms_mm, 1.15 * noise * std::sqrt(3.0));
  EXPECT_GT(last.validation.rms_mm, 0.85 * noise * std::sqrt(3.0));
  // The noise floor from the reflectors' mutual distances finds the planted noise.
  EXPECT_NEAR(r.noise_floor_um, 5.0, 0.5);
}

TEST_F(RobotCalibrate, IdentifiableCountIsEverettsPlusTheReflectorTriangle) {
  // Everett, Driels & Mooring (1987): a complete, minimal model of an
  // R-revolute arm with full-pose measurement has 4R + 6 parameters (base
  // and tool frames included): 30 for six joints. Three points on the tool
  // instead of its frame add 3 (the triangle's shape): 33.
  const calib::RobotModel truth = truth_model();
  const calib::RobotData d = synth(truth, 120, 0.0, 5);
  ASSERT_TRUE(calibrate(d, options(120, 120)));
  EXPECT_EQ(r.identifiability.candidates, 45);
  EXPECT_EQ(r.identifiability.rank, 33);
  bool j1 = false, j6 = false;
  for (const auto& dr : r.identifiability.dropped) {
    const std::string n = calib::robot_slot_name(dr.slot);
    if (n == "J1.dtheta") {
      j1 = true;
      EXPECT_NE(dr.why.find("base"), std::string::npos) << dr.why;
    }
    if (n == "J6.dd") {
      j6 = true;
      EXPECT_NE(dr.why.find("tool"), std::string::npos) << dr.why;
    }
  }
  EXPECT_TRUE(j1);
  EXPECT_TRUE(j6);
  // Noise-free data of the nominal robot: the registration step fits to rounding.
  EXPECT_LT(r.steps[0].fit.max_mm, 1e-6);
}

TEST_F(RobotCalibrate, SettlingDriftTimeConstantIsFitted) {
  // A first-order settling drift (amplitude 60 um, tau 120 poses) with no
  // fixed reflectors to correct it: drift.settling recovers tau within its
  // uncertainty, and extrapolates to the later (validation) poses better
  // than a constant rate.
  calib::RobotModel truth = truth_model();
  truth.p(re::kDriftSettling) = 0.05;
  truth.p(re::kDriftSettling + 1) = -0.03;
  truth.p(re::kDriftSettling + 2) = 0.02;
  truth.p(re::kDriftSettling + 3) = 120;
  const calib::RobotData d = synth(truth, 600, 0.004, 21);
  ASSERT_TRUE(calibrate(d, options(400, 600, {"drift.linear", "drift.settling", "compliance.J2"})));
  EXPECT_TRUE(has(r.final_effects, "drift.settling"));
  EXPECT_FALSE(has(r.final_effects, "drift.linear"));
  const auto* tau = estimate(r, "drift.settling.tau");
  ASSERT_NE(tau, nullptr);
  EXPECT_LT(std::abs(tau->value - 120), 3 * tau->sigma) << tau->value << " +- " << tau->sigma;
  double lin_val = 0, set_val = 0;
  for (const auto& t : r.trials) {
    if (t.round != 1) continue;
    if (t.name == "drift.linear") lin_val = t.validation_rms_mm;
    if (t.name == "drift.settling") set_val = t.validation_rms_mm;
  }
  EXPECT_GT(lin_val, 0);
  EXPECT_LT(set_val, lin_val);
}

TEST_F(RobotCalibrate, FixedReflectorsCorrectTheTrackerDrift) {
  const calib::RobotModel truth = truth_model();
  const calib::RobotData d = synth(truth, 400, 0.004, 8, Eigen::Vector3d(0.06, -0.04, 0.03), 80);
  ASSERT_TRUE(calibrate(d, options(250, 400, {"drift.fixed", "compliance.J2"})));
  EXPECT_TRUE(has(r.final_effects, "drift.fixed"));
  EXPECT_FALSE(has(r.final_effects, "compliance.J2"));
  // Noise of the point plus that of the mean of three fixed points.
  EXPECT_LT(r.steps.back().validation.rms_mm, 1.2 * 0.004 * std::sqrt(3.0) * std::sqrt(1 + 1.0 / 3));
}

TEST(RobotModel, JsonRoundTripPredictsIdentically) {
  calib::RobotModel truth = truth_model();
  truth.p(re::kComplianceJ2) = 5e-7;
  truth.p(rp::link(2, rp::kDa)) = 0.1;
  truth.effects = {"compliance.J2", "drift.fixed"};
  truth.drift_fixed = true;
  truth.fixed_ref_mm = {Eigen::Vector3d(2478.9, 547.6, -561.7), Eigen::Vector3d(2910.3, 825.2, -558.0),
                        Eigen::Vector3d(2778.0, -5.6, -562.9)};
  truth.fixed_ref_ok = {true, true, false};
  truth.robot.name = "abb-irb120";
  const calib::RobotData d = synth(truth, 30, 0.004, 3);
  calib::RobotModel back;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(calib::read_robot_model(calib::robot_model_json(truth, nullptr), "m.json", back, diags));
  std::vector<calib::RobotPrediction> a, b;
  const calib::ErrorStats ea = calib::predict_robot(truth, d, a);
  const calib::ErrorStats eb = calib::predict_robot(back, d, b);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_LT((a[i].predicted_mm - b[i].predicted_mm).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(ea.rms_mm, eb.rms_mm);
  // Bad model text: file:line:col.
  std::string bad = calib::robot_model_json(truth, nullptr);
  bad.replace(bad.find("\"joints\": \"measured\""), 20, "\"joints\": \"guessed\"");
  diags.clear();
  EXPECT_FALSE(calib::read_robot_model(bad, "bad.json", back, diags));
  ASSERT_FALSE(diags.empty());
  EXPECT_NE(format(diags[0]).find("bad.json:4:"), std::string::npos) << format(diags[0]);
}

TEST_F(RobotCalibrate, LocalBumpIsFlaggedWithItsRegion) {
  // A local error outside every model family: J3 reads 80 urad off, raised
  // cosine, only for q3 in [0, 12] deg (~9 % of the poses; ~25 um at the tool).
  // The loop cannot explain it; the residual study must flag q3 and say where.
  const calib::RobotModel truth = truth_model();
  auto bump = +[](double q3) { return (q3 > 0 && q3 < 12) ? 80e-6 * 0.5 * (1 - std::cos(2 * M_PI * q3 / 12)) : 0.0; };
  const calib::RobotData d = synth(truth, 900, 0.005, 31, Eigen::Vector3d::Zero(), 0, bump);
  ASSERT_TRUE(calibrate(d, options(450, 900, {"compliance.J2"})));
  const calib::StudyFactor* q3 = nullptr;
  double others = 1;
  for (const auto& f : r.study_after) {
    if (f.name == "q3_deg")
      q3 = &f;
    else if (f.name.rfind("q", 0) == 0)
      others = std::min(others, f.p_corrected);
  }
  ASSERT_NE(q3, nullptr);
  EXPECT_LT(q3->p_corrected, 1e-3) << q3->max_z;
  ASSERT_GE(q3->worst_bin, 0);
  const calib::StudyBin& b = q3->bins[static_cast<size_t>(q3->worst_bin)];
  EXPECT_LT(b.lo, 12.0);
  EXPECT_GT(b.hi, 0.0);
  // The whole-set figure is only mildly above the noise (3-D: 5 um * sqrt 3 = 8.7 um).
  EXPECT_LT(r.steps.back().validation.rms_mm, 0.012);
}

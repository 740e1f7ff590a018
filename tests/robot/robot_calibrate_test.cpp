// The robot calibration loop: synthetic robots with planted effects
// recovered within their uncertainty, the identifiable-parameter count
// against Everett's closed form, saved models that round-trip, and pinned
// figures on the real ABB IRB 120 data (../shared/data/abb-irb120-lt).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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
                       double (*bump_rad)(double q_deg) = nullptr, int bump_joint0 = 2) {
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
    if (bump_rad) in.q_rad(bump_joint0) += bump_rad(p.q_deg[static_cast<size_t>(bump_joint0)]);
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

TEST(RobotPredictJacobian, MatchesCentralDifferences) {
  // Every slot (geometry and effects: compliance, backlash, both drifts),
  // analytic against central differences of robot_predict, relative 1e-6 of
  // each column's norm, at the poses of a synthetic run (seed 7).
  calib::RobotModel m = truth_model();
  m.p(rp::link(1, rp::kDTheta)) = 3e-4;
  m.p(rp::link(2, rp::kDBeta)) = -2e-4;
  m.p(rp::link(3, rp::kDa)) = 0.1;
  m.p(re::kComplianceJ2) = 5e-7;
  m.p(re::kComplianceJ3) = -3e-7;
  m.p(re::kComplianceWrist) = 2e-5;
  m.p(re::kComplianceWrist + 1) = -1e-5;
  for (int i = 0; i < 6; ++i) m.p(re::kBacklash + i) = 1e-5 * (i + 1);
  m.p.segment<3>(re::kDriftLinear) = Eigen::Vector3d(1e-4, -2e-4, 5e-5);
  m.p.segment<3>(re::kDriftSettling) = Eigen::Vector3d(0.1, -0.02, 0.12);
  m.p(re::kDriftSettling + 3) = 170;
  const calib::RobotData d = synth(m, 40, 0.0, 7);
  const calib::RobotPose* prev = nullptr;
  for (const calib::RobotPose& pose : d.poses) {
    const calib::RobotPoseInput in = calib::robot_pose_input(m, pose, prev);
    prev = &pose;
    std::array<Eigen::Vector3d, 3> pred;
    std::array<calib::RobotJacobian, 3> J;
    calib::robot_predict_jacobian(m, m.p, in, pred, J);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR((pred[static_cast<size_t>(k)] - calib::robot_predict(m, m.p, in, k)).norm(), 0.0, 1e-9);
      for (int i = 0; i < re::kCount; ++i) {
        // Steps small against each slot's scale: mm, rad, rad/mm, mm/pose, poses.
        const double h = i < rp::kCount               ? (kin::robot_param_is_angle(i) ? 1e-6 : 1e-4)
                         : i < re::kBacklash          ? 1e-7
                         : i < re::kDriftLinear       ? 1e-6
                         : i < re::kDriftSettling     ? 1e-7
                         : i < re::kDriftSettling + 3 ? 1e-4
                                                      : 1e-3;
        calib::RobotVector pp = m.p, pm = m.p;
        pp(i) += h;
        pm(i) -= h;
        const Eigen::Vector3d num = (calib::robot_predict(m, pp, in, k) - calib::robot_predict(m, pm, in, k)) / (2 * h);
        EXPECT_LE((J[static_cast<size_t>(k)].col(i) - num).norm(), 1e-6 * std::max(1.0, num.norm()))
            << "seq " << pose.seq << " reflector " << k + 1 << " " << calib::robot_slot_name(i);
      }
    }
  }
}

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

namespace {

// A J2 bump: 40 urad raised cosine for q2 in [20, 30] deg only (~7 % of the
// synthetic poses, q2 uniform in [-60, 80]).
double bump_j2(double q2) {
  return (q2 > 20 && q2 < 30) ? 40e-6 * 0.5 * (1 - std::cos(2 * M_PI * (q2 - 20) / 10)) : 0.0;
}

calib::RobotCalibrationReport run_local(std::uint64_t seed, bool with_bump) {
  const calib::RobotData d =
      synth(truth_model(), 900, 0.005, seed, Eigen::Vector3d::Zero(), 0, with_bump ? &bump_j2 : nullptr, 1);
  calib::RobotCalibrationOptions o;
  o.fit_first = 1;
  o.fit_last = 450;
  o.validation_first = 451;
  o.validation_last = 900;
  o.joints = calib::JointSource::Measured;
  o.candidates = {"compliance.J2"};
  o.distance_comparison = false;
  calib::RobotCalibrationReport r;
  calib::RobotModel m;
  std::vector<Diagnostic> diags;
  EXPECT_TRUE(calib::calibrate_robot(d, irb120(), o, r, m, diags));
  return r;
}

}  // namespace

TEST(RobotLocalScan, J2BumpIsFlaggedByTheScanWithItsRegion) {
  // Seed 41: the bump is flagged by the scan (permutation-corrected over
  // every window, width and factor) on q2 with a region overlapping
  // [20, 30] deg, while the overall residual is only mildly above the noise.
  const calib::RobotCalibrationReport r = run_local(41, true);
  const calib::LocalScanReport& l = r.local_after;
  ASSERT_GE(l.worst, 0);
  const calib::LocalScanResult& w = l.factors[static_cast<size_t>(l.worst)];
  EXPECT_TRUE(l.flagged);
  EXPECT_LT(l.family_p, 0.01);
  EXPECT_EQ(w.name, "q2_deg");
  EXPECT_LT(w.lo, 30.0);
  EXPECT_GT(w.hi, 20.0);
  EXPECT_LT(w.hi - w.lo, 40.0) << w.lo << " " << w.hi;
  // Mild: validation RMS within 30 % of the noise-only 3-D figure (5 um * sqrt 3 = 8.7 um).
  EXPECT_LT(r.steps.back().validation.rms_mm, 1.3 * 0.005 * std::sqrt(3.0));
  // The same data without the bump: nothing flagged.
  const calib::RobotCalibrationReport c = run_local(41, false);
  EXPECT_FALSE(c.local_after.flagged) << c.local_after.family_p << " " << c.local_after.runs_family_p;
  std::printf("J2 bump: validation rms %.4f mm (without %.4f); q2 window [%.1f, %.1f] deg, family p %.3g\n",
              r.steps.back().validation.rms_mm, c.steps.back().validation.rms_mm, w.lo, w.hi, l.family_p);
  // The fixed-bin study alone (the loop before the scan), for the record.
  for (const auto& f : r.study_after)
    if (f.name == "q2_deg") std::printf("fixed bins on q2: max z %.2f, Bonferroni p %.3g\n", f.max_z, f.p_corrected);
}

TEST(LocalScan, FalseAlarmRateOnPureNoise) {
  // 50 seeded sets of 450 noise-only residual vectors and the ten factors'
  // worth of independent uniform orderings: the flag's false-alarm rate at
  // alpha = 0.01 (scan and runs together) is measured; with 50 sets, more
  // than 3 alarms would be p < 0.002 for a true 1-2 % rate.
  int alarms = 0, scan_alarms = 0, runs_alarms = 0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    Normal nd(seed);
    std::vector<Eigen::Vector3d> r(450);
    for (Eigen::Vector3d& v : r) v = 0.005 * Eigen::Vector3d(nd(), nd(), nd());
    std::vector<calib::LocalFactor> f(10);
    for (size_t k = 0; k < f.size(); ++k) {
      f[k].name = "f" + std::to_string(k);
      for (size_t i = 0; i < r.size(); ++i) f[k].value.push_back(nd.uniform());
    }
    calib::LocalScanOptions o;
    o.permutations = 199;
    o.seed = seed;
    const calib::LocalScanReport l = calib::local_scan(f, r, o);
    alarms += l.flagged;
    scan_alarms += l.family_p < o.alpha;
    runs_alarms += l.runs_family_p < o.alpha;
  }
  RecordProperty("alarms_of_50", alarms);
  std::printf("false alarms over 50 seeds: %d (scan %d, runs %d)\n", alarms, scan_alarms, runs_alarms);
  EXPECT_LE(alarms, 3);
}

TEST(LocalScan, ClosedFormsOfTheRunsTestAndTheWindow) {
  // Residuals alternating +-1 along the factor: the most runs possible (z >
  // 0, p = 1); sorted halves (+ then -): 2 runs, z = -(n - 2) / sqrt(n - 1)
  // for n/2 of each sign (mu = n/2 + 1, var = n (n - 2) / (4 (n - 1))).
  const int n = 40;
  std::vector<Eigen::Vector3d> r(n);
  calib::LocalFactor f{"x", {}};
  for (int i = 0; i < n; ++i) {
    f.value.push_back(i);
    r[static_cast<size_t>(i)] = Eigen::Vector3d::Constant(i % 2 ? 1.0 : -1.0);
  }
  calib::LocalScanOptions o;
  o.permutations = 99;
  calib::LocalScanReport l = calib::local_scan({f}, r, o);
  ASSERT_EQ(l.factors.size(), 1u);
  EXPECT_GT(l.factors[0].runs_z, -1e-12);
  EXPECT_DOUBLE_EQ(l.factors[0].runs_p, 1.0);
  for (int i = 0; i < n; ++i) r[static_cast<size_t>(i)] = Eigen::Vector3d::Constant(i < n / 2 ? 1.0 : -1.0);
  l = calib::local_scan({f}, r, o);
  const double mu = n / 2.0 + 1, var = n * (n - 2.0) / (4.0 * (n - 1.0));
  EXPECT_NEAR(l.factors[0].runs_z, (2 - mu) / std::sqrt(var), 1e-12);
  // The largest window (20 % = 8 poses) lies inside one half: S = 3 axes * 8 * (1/sd)^2, sd^2 = n / (n - 1).
  EXPECT_NEAR(l.factors[0].scan_chi2, 3 * 8 * (n - 1.0) / n, 1e-9);
  EXPECT_EQ(l.factors[0].window_n, 8);
}

// The false-alarm rate of the whole loop (fit, then the local-structure flag
// on the validation residuals) over 50 bump-free seeds, and the detection
// rate with the bump: ~1 min, so run on demand:
//   build/tests/robot/robot_calibrate_test --gtest_also_run_disabled_tests --gtest_filter='*DISABLED_LocalFlagRates*'
TEST(RobotLocalScan, DISABLED_FlagRates) {
  int false_alarms = 0, detections = 0;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    false_alarms += run_local(1000 + seed, false).local_after.flagged;
    detections += run_local(1000 + seed, true).local_after.flagged;
  }
  std::printf("full loop, 50 seeds: false alarms %d, bump detected %d\n", false_alarms, detections);
  EXPECT_LE(false_alarms, 3);
  EXPECT_GE(detections, 45);
}

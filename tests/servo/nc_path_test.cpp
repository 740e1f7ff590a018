// NC programs as servo references (pivot_servo_nc): programs/servo/helix.nc
// is the eq. (35) helix written through the paper's eq. (6) by an
// independent generator (docs/servo.md); through the controller it must give
// eq. (6)'s joints, and `pivot servo --path programs/servo/helix.nc` the
// contour errors of `--path sencer-helix` to the discretisation tolerance.
#include "pivot/servo_nc/nc_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "../support/support.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/offsets/store.hpp"
#include "pivot/servo/experiment.hpp"

namespace pivot::servo {
namespace {

namespace fs = std::filesystem;
using test::contains;
using test::run_pivot;

constexpr int kChords = 2740;                      // programs/servo/helix.nc
constexpr double kTunedRotaryFriction = 0.082575;  // docs/servo.md (root search, 300 um)

const machines::MachineConfig& machine() {
  static const machines::MachineConfig mc = [] {
    machines::LoadResult lr = machines::load(fs::path(PIVOT_SOURCE_DIR) / "machines" / "sencer-ac.yaml");
    EXPECT_TRUE(lr.config);
    return *lr.config;
  }();
  return mc;
}

bool build(const fs::path& program, JointPath& path, std::vector<Diagnostic>& diags,
           JoinMode cutting = JoinMode::Continuous) {
  offsets::Store store = interp::make_store(machine().nominal);
  interp::Controller c(machine().nominal, store);
  NcPathOptions o;
  o.cutting = cutting;
  NcPathBuilder b(machine().nominal, path, o);
  b.attach(&c);
  return c.run_file(program.string(), b, diags) && b.error().empty();
}

TEST(NcPath, HelixProgramGivesEq6JointsAtEveryBlockEnd) {
  JointPath path;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(build(fs::path(PIVOT_SOURCE_DIR) / "programs/servo/helix.nc", path, diags)) << diags.size();
  ASSERT_EQ(path.blocks().size(), static_cast<std::size_t>(kChords + 1));  // the G00 approach + the chords
  EXPECT_EQ(path.blocks()[0].join, JoinMode::ExactStop);                   // rapid: in-position check
  const HelixPath h;
  const AcGeometry g;
  double worst_mm = 0, worst_rad = 0;
  for (int k = 0; k <= kChords; ++k) {
    const double l = h.l_end * k / kChords;
    const PathPoint p = h.at(l);
    const Eigen::Vector3d xyz = drives_from_tip(g, p.P, p.a, p.c);
    const Vec5& q = path.knots()[static_cast<std::size_t>(path.blocks()[static_cast<std::size_t>(k)].last_knot)];
    worst_mm = std::max(worst_mm, (q.head<3>() - xyz).cwiseAbs().maxCoeff());
    worst_rad = std::max(worst_rad, std::max(std::abs(q(3) - p.a), std::abs(q(4) - p.c)));
  }
  EXPECT_LT(worst_mm, 5.1e-6);  // the program's 5 decimals
  EXPECT_LT(worst_rad, 1e-8);   // 6 decimals of a degree
  // G93 inverse time: every chord at 50 mm/s of tool tip.
  EXPECT_NEAR(path.blocks()[1].speed, 50.0, 1e-2);  // chord lengths of 5-decimal joints: 1e-4 relative
  EXPECT_NEAR(path.blocks()[kChords].speed, 50.0, 1e-2);
}

TEST(NcPath, ExactStopModeG61StopsEveryJoin) {
  test::TempDir dir;
  const fs::path prog = dir / "square.nc";
  test::write_file(prog,
                   "G21 G90 G94 G49 G54\nG10 L2 P1 X0 Y0 Z0 A0 C0\nG0 X0 Y0 Z-70. A0 C0\nG61\nG1 X10. F1200.\n"
                   "Y10.\nG64\nX0\nY0\nM30\n");
  JointPath path;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(build(prog, path, diags));
  ASSERT_EQ(path.blocks().size(), 5u);
  EXPECT_EQ(path.blocks()[1].join, JoinMode::ExactStop);  // G61 block
  EXPECT_EQ(path.blocks()[2].join, JoinMode::ExactStop);
  EXPECT_EQ(path.blocks()[3].join, JoinMode::Continuous);  // G64
  const PolylineReference r(path, *machine().drives);
  ASSERT_EQ(r.plans().size(), 5u);  // the corner binds (10 < 20 mm/s): no span joins two blocks
  EXPECT_EQ(r.plans()[2].v0, 0.0);
  EXPECT_EQ(r.plans()[3].v0, 0.0);                   // the G61 block before it stopped
  EXPECT_GT(r.plans()[4].v0, 0.0);                   // G64 corner passed at speed
  EXPECT_NEAR(r.plans()[4].v0, 10000 * 1e-3, 1e-9);  // amax T of X and Y, as in servo_path_test
}

// G09: exact stop at the end of its block only (a one-shot G code); the
// neighbouring G64 corners are passed at the corner speed amax T / |du| =
// 10000 * 1e-3 = 10 mm/s (the closed form of the G61 test above).
TEST(NcPath, G09StopsAtTheEndOfItsBlockOnly) {
  test::TempDir dir;
  const fs::path prog = dir / "g09.nc";
  test::write_file(prog,
                   "G21 G90 G94 G49 G54 G64\nG10 L2 P1 X0 Y0 Z0 A0 C0\nG0 X0 Y0 Z-70. A0 C0\nG1 X10. F1200.\n"
                   "G09 Y10.\nX0\nY0\nM30\n");
  JointPath path;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(build(prog, path, diags));
  ASSERT_EQ(path.blocks().size(), 5u);
  EXPECT_EQ(path.blocks()[1].join, JoinMode::Continuous);
  EXPECT_EQ(path.blocks()[2].join, JoinMode::ExactStop);  // G09
  EXPECT_EQ(path.blocks()[3].join, JoinMode::Continuous);
  const PolylineReference r(path, *machine().drives);
  ASSERT_EQ(r.plans().size(), 5u);
  EXPECT_NEAR(r.plans()[2].v0, 10.0, 1e-9);  // G64 corner before the G09 block
  EXPECT_EQ(r.plans()[2].v1, 0.0);           // the G09 block ends at rest
  EXPECT_EQ(r.plans()[3].v0, 0.0);
  EXPECT_NEAR(r.plans()[4].v0, 10.0, 1e-9);  // the next G64 corner again at speed
  // The reference velocity itself: zero at the end of the G09 block, the
  // corner speed at the ends of its neighbours.
  auto speed_at_end = [&](int i) {
    const BlockPlan& p = r.plans()[static_cast<std::size_t>(i)];
    return r.feed_at(p.t0 + p.duration()).sd;
  };
  EXPECT_NEAR(speed_at_end(1), 10.0, 1e-6);
  EXPECT_NEAR(speed_at_end(2), 0.0, 1e-9);
  EXPECT_NEAR(speed_at_end(3), 10.0, 1e-6);
}

// G05.1 Q1 (AI contour): the corners blend within the corner tolerance at
// sqrt(A R), R = tol sin h / (1 - sin h), h = 45 deg, A = 1500 mm/s^2,
// tol = 0.01 mm: 6.0184 mm/s (the closed form of servo_path_test); G05.1 Q0
// returns to G64. It blends also where G64 is told to stop (--join exact).
TEST(NcPath, G051Q1BlendsTheCornersAndQ0ReturnsToG64) {
  test::TempDir dir;
  const fs::path prog = dir / "g051.nc";
  test::write_file(prog,
                   "G21 G90 G94 G49 G54 G64\nG10 L2 P1 X0 Y0 Z0 A0 C0\nG0 X0 Y0 Z-70. A0 C0\nG1 X10. F1200.\n"
                   "Y10.\nG05.1 Q1\nX0\nY0\nG05.1 Q0\nX10.\nY10.\nM30\n");
  const double sh = std::sin(std::numbers::pi / 4);
  const double v_blend = std::sqrt(1500.0 * 0.01 * sh / (1.0 - sh));
  for (JoinMode g64 : {JoinMode::Continuous, JoinMode::ExactStop}) {
    JointPath path;
    std::vector<Diagnostic> diags;
    ASSERT_TRUE(build(prog, path, diags, g64));
    ASSERT_EQ(path.blocks().size(), 7u);
    EXPECT_EQ(path.blocks()[2].join, g64);
    EXPECT_EQ(path.blocks()[3].join, JoinMode::LookAhead);  // G05.1 Q1
    EXPECT_EQ(path.blocks()[4].join, JoinMode::LookAhead);
    EXPECT_EQ(path.blocks()[5].join, g64);  // G05.1 Q0: G64 again
    const PolylineReference r(path, *machine().drives);
    ASSERT_EQ(r.plans().size(), 7u);
    const double g64_corner = g64 == JoinMode::Continuous ? 10.0 : 0.0;
    EXPECT_NEAR(r.plans()[3].v0, g64_corner, 1e-9);
    EXPECT_NEAR(r.plans()[4].v0, v_blend, 1e-9);
    EXPECT_NEAR(r.plans()[5].v0, v_blend, 1e-9);
    EXPECT_NEAR(r.plans()[6].v0, g64_corner, 1e-9);
  }
}

struct Route {
  std::vector<ServoSample> run;
  Summary sum;
  double t0 = 0;  // start of the contour (after the approach)
};

Route analytic() {
  Route r;
  RunOptions o;
  o.rotary_coulomb_V = kTunedRotaryFriction;
  run_experiment(*machine().drives, o, r.run);
  r.sum = summarise(*machine().drives, o, r.run);
  return r;
}

TEST(NcPath, HelixProgramReproducesTheAnalyticHelixContourErrors) {
  JointPath path;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(build(fs::path(PIVOT_SOURCE_DIR) / "programs/servo/helix.nc", path, diags));
  const machines::Drives& d = *machine().drives;
  const PolylineReference ref(path, d);
  Route nc;
  RunOptions o;
  o.rotary_coulomb_V = kTunedRotaryFriction;
  run_reference(d, o, ref, nc.run);
  nc.t0 = ref.plans()[1].t0;  // the helix starts after the G00 approach
  const Route an = analytic();
  // Same contour time (within the per-block ramps: none for the cubic).
  EXPECT_NEAR(ref.duration_s() - nc.t0, an.run.back().ref.t, 2e-3);
  // The true tip contour error on the contour, the NC run read at the same
  // time from the contour start (linear between its samples: its contour
  // starts at a fraction of a servo period).
  //  - from 0.3 s: within 2 um. The chords (0.1 mm on a curve of radius
  //    30 mm) sag by 0.04 um; what remains is the sub-sample phase of the
  //    sampled loops against the reference, on the steep edges before the
  //    peaks (<= 5 um/ms * T/2 = 2.5 um).
  //  - before 0.3 s the runs differ by up to 15 um: the analytic run starts
  //    from rest with zero disturbance estimate, the NC run after its 0.54 s
  //    G00 approach (Coulomb stick and the SMC's d_hat left by it).
  const double T = d.period_s;
  auto nc_at = [&](double t) {
    const double x = (t + nc.t0) / T;
    const std::size_t k = static_cast<std::size_t>(std::floor(x));
    if (k + 1 >= nc.run.size()) return nc.run.back().true_um;
    const double f = x - static_cast<double>(k);
    return (1 - f) * nc.run[k].true_um + f * nc.run[k + 1].true_um;
  };
  double worst = 0;
  for (const ServoSample& s : an.run)
    if (s.ref.t >= 0.3) worst = std::max(worst, std::abs(nc_at(s.ref.t) - s.true_um));
  std::printf("worst |true_nc - true_analytic| from 0.3 s = %.4f um (contour start %.6f s)\n", worst, nc.t0);
  EXPECT_LT(worst, 2.0);
  // The large peaks: same size (flat tops) and time.
  std::vector<double> t_nc, y_nc;
  for (const ServoSample& s : nc.run) {
    t_nc.push_back(s.ref.t - nc.t0);
    y_nc.push_back(s.true_um);
  }
  std::vector<Peak> big_an, big_nc;
  for (const Peak& p : an.sum.peaks)
    if (p.um > 40) big_an.push_back(p);
  for (const Peak& p : prominent_peaks(t_nc, y_nc, 3.0))
    if (p.um > 40) big_nc.push_back(p);
  ASSERT_EQ(big_an.size(), 4u);
  ASSERT_EQ(big_nc.size(), big_an.size());
  for (std::size_t i = 0; i < big_an.size(); ++i) {
    EXPECT_NEAR(big_nc[i].t_s, big_an[i].t_s, 1.5e-3) << i;
    EXPECT_NEAR(big_nc[i].um, big_an[i].um, 0.2) << i;
  }
}

TEST(TdGuard, KeepsTheShiftedAndCompensatedEstimatesOfThePpiCascadeAtStartUp) {
  // The P-PI cascade lags while the reference speed is still near zero:
  // eq. 21's t_d = e_t / |Pd| diverges there. Oracle: the true contour error.
  machines::Drives d = *machine().drives;
  d.controller = machines::ServoController::Ppi;
  RunOptions o;
  o.rotary_coulomb_V = 0.205977;  // docs/servo.md: tuned for the P-PI cascade
  std::vector<ServoSample> run;
  run_experiment(d, o, run);
  const Summary guarded = summarise(d, o, run);
  o.td_min_speed_mm_s = 0.0;
  o.td_max_s = 0.0;
  run_experiment(d, o, run);
  const Summary raw = summarise(d, o, run);
  EXPECT_GT(raw.compensated.max_abs_err_um, 100.0);  // without the guard: wrong by millimetres
  EXPECT_GT(raw.shifted.max_abs_err_um, 1.0);
  EXPECT_LT(guarded.compensated.max_abs_err_um, 0.05);
  EXPECT_LT(guarded.shifted.max_abs_err_um, 0.05);
  EXPECT_NEAR(guarded.basic.max_abs_err_um, raw.basic.max_abs_err_um, 1e-12);  // the basic frame has no t_d
}

TEST(NcPath, ServoCliRunsAnNcProgramWithTheContractKeys) {
  test::TempDir dir;
  const fs::path json = dir / "S.json";
  const test::SpawnResult r = run_pivot("servo --path programs/servo/helix.nc --machine sencer-ac --json " +
                                        test::quote(json.string()) + " --rotary-friction 0.082575");
  ASSERT_EQ(r.code, 0) << r;
  const std::string j = test::read_file(json);
  for (const char* key :
       {"\"peak_um\"", "\"peaks\"", "\"a_reversals_s\"", "\"c_reversals_s\"", "\"estimators\"", "\"basic\"",
        "\"shifted\"", "\"compensated\"", "\"orientation\"", "\"friction_V\"", "\"stable\"", "\"join\""})
    EXPECT_TRUE(contains(j, key)) << key;
}

TEST(NcPath, ServoCliReportsAnAlarmAtItsLine) {
  test::TempDir dir;
  const fs::path prog = dir / "bad.nc";
  test::write_file(prog, "G21 G90\nG1 X10. Q\nM30\n");
  const test::SpawnResult r = run_pivot("servo --path " + test::quote(prog.string()) + " --machine sencer-ac");
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "bad.nc:2:")) << r;
}

TEST(NcPath, ServoCliRefusesAMissingProgram) {
  const test::SpawnResult r = run_pivot("servo --path no/such/program.nc --machine sencer-ac");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "no/such/program.nc")) << r;
}

}  // namespace
}  // namespace pivot::servo

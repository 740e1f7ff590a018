// `pivot diff` between programming modes: programs 20-23 put the tool tip on
// one sphere centre in DPP, RTDFO (G54.2), RTCP (G43.4) and TW (G68.2). Their
// traces differ in every sample (different approach moves), but the end
// points of their feed moves are the same four visits, so --align ends
// compares them. On a machine without errors all four agree; on bc-seed the
// G54-pivot modes (DPP, RTDFO) and the P1970x modes (RTCP, TW) put the tip
// at different true table points, by the closed form of SCIENCE.md section 1
// computed here from the published pivots, independently of pivot's code.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>

#include "../support/support.hpp"
#include "../support/trace_csv.hpp"
#include "pivot/app/run.hpp"
#include "pivot/sim/diff.hpp"

namespace {

namespace fs = std::filesystem;
using pivot::test::read_file;
using pivot::test::TempDir;
using pivot::test::write_file;

const bool kInSourceDir = [] {
  if (::chdir(PIVOT_SOURCE_DIR) != 0) std::abort();
  return true;
}();

constexpr const char* kPrograms[4] = {"programs/20_sphere_dpp.nc", "programs/21_sphere_rtdfo.nc",
                                      "programs/22_sphere_rtcp.nc", "programs/23_sphere_tw.nc"};

/// bc-trunnion without its true_geometry section: nominal = true.
fs::path error_free_machine(const TempDir& d) {
  std::string text = read_file("machines/bc-trunnion.yaml");
  const size_t cut = text.find("\ntrue_geometry:");
  EXPECT_NE(cut, std::string::npos);
  text.erase(cut + 1);
  const fs::path p = d / "bc-exact.yaml";
  write_file(p, text);
  return p;
}

/// Run a program and return its trace `name` (9 decimals: the rounding
/// stays far below the 1e-6 mm the comparison asks for).
fs::path trace_of_program(const TempDir& d, const fs::path& program, const std::string& name,
                          const std::string& machine) {
  pivot::app::RunRequest rq;
  rq.program = program;
  rq.machine = machine;
  rq.save_offsets = false;
  rq.trace = d / name;
  rq.trace_options.decimals = 9;
  rq.quiet = true;
  std::ostringstream out, err;
  EXPECT_EQ(pivot::app::run_program(rq, out, err), 0) << program << ": " << err.str();
  return *rq.trace;
}

fs::path trace_of(const TempDir& d, int k, const std::string& machine, const std::string& params = "") {
  if (params.empty()) return trace_of_program(d, kPrograms[k], "t" + std::to_string(k) + ".csv", machine);
  pivot::app::RunRequest rq;
  rq.program = kPrograms[k];
  rq.machine = machine;
  fs::copy_file(params, d / ("p" + std::to_string(k) + ".params"), fs::copy_options::overwrite_existing);
  rq.params = d / ("p" + std::to_string(k) + ".params");
  rq.save_offsets = false;
  rq.trace = d / ("t" + std::to_string(k) + ".csv");
  rq.trace_options.decimals = 9;
  rq.quiet = true;
  std::ostringstream out, err;
  EXPECT_EQ(pivot::app::run_program(rq, out, err), 0) << kPrograms[k] << ": " << err.str();
  return *rq.trace;
}

/// `text` with `what` (which must occur) replaced by `with`, every occurrence.
std::string replaced(std::string text, const std::string& what, const std::string& with) {
  EXPECT_NE(text.find(what), std::string::npos) << what;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + with.size()))
    text.replace(at, what.size(), with);
  return text;
}

/// A test copy of program 20 (DPP, k = 0) or 22 (RTCP, k = 2) with (TAG ...)
/// comments: VISIT on the feed move to the sphere centre, and a feed move
/// labelled TOP added after the final B0 C0, to X0 Y0 Z200 (the same tip in
/// both modes there). `edit` changes the copy further.
fs::path tagged_copy(const TempDir& d, int k, const std::string& name,
                     const std::function<std::string(std::string)>& edit = {}) {
  std::string text = read_file(kPrograms[k]);
  text = replaced(text, "(TIP AT THE SPHERE CENTRE)", "(TIP AT THE SPHERE CENTRE) (TAG VISIT)");
  const size_t end = text.rfind("\nG0 B0 C0\n");  // the last one (RTCP also has one before G43.4)
  EXPECT_NE(end, std::string::npos);
  text.insert(end + 10, "G1 X0 Y0 Z200. F2000. (TAG TOP)\n");
  if (edit) text = edit(text);
  const fs::path p = d / name;
  write_file(p, text);
  return p;
}

pivot::sim::DiffResult diff(const fs::path& a, const fs::path& b, pivot::sim::DiffAlign align,
                            pivot::sim::DiffWhich which = pivot::sim::DiffWhich::Actual) {
  pivot::sim::DiffOptions o;
  o.align = align;
  o.which = which;
  o.tol_mm = 1e-6;
  pivot::sim::DiffResult r;
  std::vector<pivot::Diagnostic> diags;
  EXPECT_TRUE(pivot::sim::diff_traces(a, b, o, r, diags));
  return r;
}

/// The end rows of the G01 motions (the last row of each motion number).
std::vector<pivot::test::TraceRow> feed_ends(const fs::path& trace) {
  const std::vector<pivot::test::TraceRow> rows = pivot::test::read_trace(trace);
  std::vector<pivot::test::TraceRow> out;
  for (size_t k = 0; k < rows.size(); ++k)
    if (rows[k].kind == "G01" && (k + 1 == rows.size() || rows[k + 1].v.at("motion") != rows[k].v.at("motion")))
      out.push_back(rows[k]);
  return out;
}

Eigen::Matrix3d Ry(double deg) {
  return Eigen::AngleAxisd(deg * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Rz(double deg) {
  return Eigen::AngleAxisd(deg * std::numbers::pi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

/// SCIENCE.md section 1: the controller, believing pivots (bB, bC), puts the
/// tip at machine point m = bB + Ry(b)[(bC - bB) + Rz(c)(s - bC)] for the
/// table point s; the true machine (pB, pC) has the table point
/// pC + Rz(-c)[Ry(-b)(m - pB) - (pC - pB)] there.
Eigen::Vector3d true_table_point(const Eigen::Vector3d& s, double b, double c, const Eigen::Vector3d& bB,
                                 const Eigen::Vector3d& bC, const Eigen::Vector3d& pB, const Eigen::Vector3d& pC) {
  const Eigen::Vector3d m = bB + Ry(b) * ((bC - bB) + Rz(c) * (s - bC));
  return pC + Rz(-c) * (Ry(-b) * (m - pB) - (pC - pB));
}

TEST(DiffModes, ProgramsTwentyToTwentyThreeAgreeOnAnErrorFreeMachine) {
  TempDir d("pivot-diff-modes");
  const fs::path machine = error_free_machine(d);
  std::array<fs::path, 4> t;
  for (int k = 0; k < 4; ++k) t[static_cast<size_t>(k)] = trace_of(d, k, machine.string());
  for (size_t a = 0; a < 4; ++a)
    for (size_t b = a + 1; b < 4; ++b)
      for (auto which : {pivot::sim::DiffWhich::Actual, pivot::sim::DiffWhich::Commanded}) {
        pivot::sim::DiffResult r = diff(t[a], t[b], pivot::sim::DiffAlign::Ends, which);
        SCOPED_TRACE(std::string(kPrograms[a]) + " vs " + kPrograms[b]);
        EXPECT_EQ(r.compared, 4);  // the four visits of the sphere centre
        EXPECT_EQ(r.only_in_a + r.only_in_b, 0);
        EXPECT_LT(r.max_tip_mm, 1e-6);
        EXPECT_LT(r.max_axis_deg, 1e-6);
        EXPECT_TRUE(r.within_tolerance());
      }
  // The visits are at the sphere centre, 100 mm above the B pivot (G54).
  const std::vector<pivot::test::TraceRow> visits = feed_ends(t[2]);
  EXPECT_EQ(visits.size(), 4u);
  for (const pivot::test::TraceRow& row : visits) EXPECT_NEAR(row.v.at("act_z"), 100.0, 1e-6);
  // Sample by sample the programs do not compare: their approach moves
  // differ (this was the card's complaint: 477 mm).
  EXPECT_FALSE(diff(t[0], t[2], pivot::sim::DiffAlign::Sample).within_tolerance());
  EXPECT_GT(diff(t[0], t[2], pivot::sim::DiffAlign::Sample).max_tip_mm, 10.0);
}

TEST(DiffModes, OnBcSeedTheG54ModesAndTheP1970xModesDifferByTheClosedForm) {
  TempDir d("pivot-diff-seed");
  std::array<fs::path, 4> t;
  for (int k = 0; k < 4; ++k)
    t[static_cast<size_t>(k)] = trace_of(d, k, "machines/bc-seed.yaml", "machines/bc-seed.params");

  // SCIENCE.md section 1 and the programs: true B line through
  // (-300, -200, -450), true C line through (-299.996, -200.006); the
  // programs set G54 = (-300, -200, -450), the lumped pivot of DPP and
  // RTDFO; bc-seed.params holds B = true + (0.002, 0, -0.003) and C = true +
  // (-0.001, 0.002, 0) for RTCP and TW. Sphere centre 100 mm above G54.
  const Eigen::Vector3d pB(-300, -200, -450), pC(-299.996, -200.006, -450);
  const Eigen::Vector3d g54(-300, -200, -450);
  const Eigen::Vector3d bB = pB + Eigen::Vector3d(0.002, 0, -0.003), bC = pC + Eigen::Vector3d(-0.001, 0.002, 0);
  const Eigen::Vector3d s = g54 + Eigen::Vector3d(0, 0, 100);
  // Per program, where its four visits really put the tip (workpiece frame),
  // at the B C each program commanded: DPP, RTDFO and RTCP index to the
  // programmed B = -60 + 40 k, C = 75 k; TW's G53.1 may choose the other
  // solution with the same tool axis (-B, C + 180), which the true machine
  // does not forgive alike.
  std::array<std::vector<Eigen::Vector3d>, 4> expected;
  for (size_t k = 0; k < 4; ++k) {
    const std::vector<pivot::test::TraceRow> visits = feed_ends(t[k]);
    ASSERT_EQ(visits.size(), 4u) << kPrograms[k];
    for (size_t i = 0; i < 4; ++i) {
      const double b = visits[i].v.at("B"), c = visits[i].v.at("C");
      if (k < 3) {
        EXPECT_NEAR(b, -60.0 + 40.0 * static_cast<double>(i), 1e-9) << kPrograms[k];
        EXPECT_NEAR(std::remainder(c - 75.0 * static_cast<double>(i), 360.0), 0.0, 1e-9) << kPrograms[k];
      }
      const bool g54_mode = k < 2;
      const Eigen::Vector3d e = true_table_point(s, b, c, g54_mode ? g54 : bB, g54_mode ? g54 : bC, pB, pC) - g54;
      expected[k].push_back(e);
      const Eigen::Vector3d act(visits[i].v.at("act_x"), visits[i].v.at("act_y"), visits[i].v.at("act_z"));
      EXPECT_LT((act - e).norm(), 1e-6) << kPrograms[k] << " visit " << i << ": " << act.transpose() << " vs "
                                        << e.transpose();
    }
  }
  double g54_vs_p1970x = 0;
  for (size_t a = 0; a < 4; ++a)
    for (size_t b = a + 1; b < 4; ++b) {
      SCOPED_TRACE(std::string(kPrograms[a]) + " vs " + kPrograms[b]);
      double expected_max = 0;
      for (size_t i = 0; i < 4; ++i) expected_max = std::max(expected_max, (expected[a][i] - expected[b][i]).norm());
      if (a < 2 && b >= 2) g54_vs_p1970x = std::max(g54_vs_p1970x, expected_max);
      const pivot::sim::DiffResult r = diff(t[a], t[b], pivot::sim::DiffAlign::Ends);
      EXPECT_EQ(r.compared, 4);
      EXPECT_NEAR(r.max_tip_mm, expected_max, 1e-6);
      EXPECT_EQ(r.within_tolerance(), expected_max < 1e-6);
      EXPECT_LT(r.max_axis_deg, 1e-6);  // location errors of position only: the same tool axis
      // what every mode commands is the same point
      EXPECT_LT(diff(t[a], t[b], pivot::sim::DiffAlign::Ends, pivot::sim::DiffWhich::Commanded).max_tip_mm, 1e-6);
    }
  // DPP and RTDFO share the G54 belief and the joints: the same points.
  EXPECT_LT(diff(t[0], t[1], pivot::sim::DiffAlign::Ends).max_tip_mm, 1e-6);
  // The G54 modes and the P1970x modes differ by micrometres: the lumped-pivot error.
  EXPECT_GT(g54_vs_p1970x, 0.005);
  EXPECT_LT(g54_vs_p1970x, 0.050);
}

TEST(DiffModes, CliVerdictsAndExitCodes) {
  TempDir d("pivot-diff-cli");
  const fs::path machine = error_free_machine(d);
  const fs::path a = trace_of(d, 0, machine.string()), b = trace_of(d, 2, machine.string());
  const std::string ab = " " + pivot::test::quote(a.string()) + " " + pivot::test::quote(b.string());
  pivot::test::SpawnResult ends = pivot::test::run_pivot("diff --align ends" + ab);
  EXPECT_EQ(ends.code, 0) << ends;
  EXPECT_TRUE(pivot::test::contains(ends.out, "SAME within")) << ends;
  pivot::test::SpawnResult sample = pivot::test::run_pivot("diff --align sample" + ab);
  EXPECT_EQ(sample.code, 3) << sample;
  EXPECT_TRUE(pivot::test::contains(sample.out, "DIFFERENT")) << sample;
  // Different programs share no source lines: nothing aligned is DIFFERENT, exit 3 (it once exited 0).
  pivot::test::SpawnResult line = pivot::test::run_pivot("diff --align line" + ab);
  EXPECT_EQ(line.code, 3) << line;
  EXPECT_TRUE(pivot::test::contains(line.out, "no samples aligned")) << line;
  // Geometrically the two paths differ (retract heights 300 and 250 mm).
  pivot::test::SpawnResult path = pivot::test::run_pivot("diff --align path --tol 1" + ab);
  EXPECT_EQ(path.code, 3) << path;
  EXPECT_TRUE(pivot::test::contains(path.out, "Hausdorff")) << path;
  pivot::test::SpawnResult self = pivot::test::run_pivot("diff --align path " + pivot::test::quote(a.string()) + " " +
                                                         pivot::test::quote(a.string()));
  EXPECT_EQ(self.code, 0) << self;
  pivot::test::SpawnResult usage = pivot::test::run_pivot("diff --align bogus" + ab);
  EXPECT_EQ(usage.code, 2) << usage;
  pivot::test::SpawnResult bad =
      pivot::test::run_pivot("diff --align ends programs/20_sphere_dpp.nc " + pivot::test::quote(b.string()));
  EXPECT_EQ(bad.code, 1) << bad;
}

// --align tag: DPP and RTCP of one sphere centre, tagged alike, agree tag by
// tag; a planted difference shows in its tag only; a tag in one program
// only is reported; the verdicts give the exit codes.
TEST(DiffModes, TaggedDppAndRtcpAgreeTagByTag) {
  TempDir d("pivot-diff-tag");
  const std::string machine = error_free_machine(d).string();
  const fs::path dpp = tagged_copy(d, 0, "dpp.nc");
  const fs::path a = trace_of_program(d, dpp, "dpp.csv", machine);
  const fs::path b = trace_of_program(d, tagged_copy(d, 2, "rtcp.nc"), "rtcp.csv", machine);
  // the trace carries the tags as comment rows "# tag <line> <name>", once
  // per change of tag; the untagged shipped program gets none
  const std::string text = read_file(dpp), trace = read_file(a);
  auto line_of = [&](const std::string& what) {
    return 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(text.find(what)), '\n');
  };
  EXPECT_TRUE(pivot::test::contains(trace, "\n# tag " + std::to_string(line_of("(TAG VISIT)")) + " VISIT\n"));
  EXPECT_TRUE(pivot::test::contains(trace, "\n# tag " + std::to_string(line_of("(TAG TOP)")) + " TOP\n"));
  EXPECT_EQ(pivot::test::lines_of(trace).size() - pivot::test::read_trace(a).size(), 4u);  // comment, header, 2 tags
  EXPECT_FALSE(pivot::test::contains(read_file(trace_of(d, 0, machine)), "# tag"));
  for (auto which : {pivot::sim::DiffWhich::Actual, pivot::sim::DiffWhich::Commanded}) {
    const pivot::sim::DiffResult r = diff(a, b, pivot::sim::DiffAlign::Tag, which);
    EXPECT_EQ(r.compared, 5);  // four visits and the top
    EXPECT_LT(r.max_tip_mm, 1e-6);
    EXPECT_LT(r.max_axis_deg, 1e-6);
    EXPECT_TRUE(r.within_tolerance());
    ASSERT_EQ(r.tags.size(), 2u);
    EXPECT_EQ(r.tags[0].name, "VISIT");
    EXPECT_EQ(r.tags[0].compared, 4);
    EXPECT_EQ(r.tags[1].name, "TOP");
    EXPECT_EQ(r.tags[1].compared, 1);
    for (const pivot::sim::TagDiff& t : r.tags) EXPECT_TRUE(t.same()) << t.name;
  }
  // Untagged programs have nothing to align by tag.
  const pivot::sim::DiffResult none =
      diff(trace_of(d, 0, machine), trace_of(d, 2, machine), pivot::sim::DiffAlign::Tag);
  EXPECT_EQ(none.compared, 0);
  EXPECT_TRUE(none.tags.empty());
  EXPECT_FALSE(none.within_tolerance());
}

TEST(DiffModes, APlantedDifferenceShowsInItsTagOnly) {
  TempDir d("pivot-diff-tag-planted");
  const std::string machine = error_free_machine(d).string();
  const fs::path a = trace_of_program(d, tagged_copy(d, 0, "dpp.nc"), "dpp.csv", machine);
  // RTCP visits 0.5 mm above the centre (workpiece Z): 0.5 mm at every visit
  const fs::path planted = trace_of_program(
      d,
      tagged_copy(d, 2, "rtcp.nc",
                  [](std::string t) { return replaced(t, "G1 X0 Y0 Z100. F2000.", "G1 X0 Y0 Z100.5 F2000."); }),
      "planted.csv", machine);
  const pivot::sim::DiffResult r = diff(a, planted, pivot::sim::DiffAlign::Tag);
  EXPECT_FALSE(r.within_tolerance());
  ASSERT_EQ(r.tags.size(), 2u);
  EXPECT_EQ(r.tags[0].name, "VISIT");
  EXPECT_TRUE(r.tags[0].beyond);
  EXPECT_NEAR(r.tags[0].max_tip_mm, 0.5, 1e-6);
  EXPECT_FALSE(r.tags[0].same());
  EXPECT_EQ(r.tags[1].name, "TOP");
  EXPECT_TRUE(r.tags[1].same());
  EXPECT_LT(r.tags[1].max_tip_mm, 1e-6);
  // A tag only in B: reported, and the traces are not the same.
  const fs::path extra = trace_of_program(
      d,
      tagged_copy(d, 2, "extra.nc",
                  [](std::string t) { return replaced(t, "(TAG TOP)\n", "(TAG TOP)\nG1 X10. (TAG EXTRA)\n"); }),
      "extra.csv", machine);
  const pivot::sim::DiffResult e = diff(a, extra, pivot::sim::DiffAlign::Tag);
  ASSERT_EQ(e.tags.size(), 3u);
  EXPECT_EQ(e.tags[2].name, "EXTRA");
  EXPECT_EQ(e.tags[2].stretches_a, 0);
  EXPECT_EQ(e.tags[2].stretches_b, 1);
  EXPECT_EQ(e.tags[2].only_in_b, 1);
  EXPECT_TRUE(e.tags[0].same());
  EXPECT_TRUE(e.tags[1].same());
  EXPECT_EQ(e.unmatched_stretches, 1);
  EXPECT_FALSE(e.within_tolerance());

  // The CLI: exit 0 when every tag agrees, 3 otherwise, with the tag named.
  auto diff_tag = [&](const fs::path& b) {
    return pivot::test::run_pivot("diff --align tag --tol 1e-6 " + pivot::test::quote(a.string()) + " " +
                                  pivot::test::quote(b.string()));
  };
  const fs::path b = trace_of_program(d, tagged_copy(d, 2, "rtcp.nc"), "rtcp.csv", machine);
  pivot::test::SpawnResult same = diff_tag(b);
  EXPECT_EQ(same.code, 0) << same;
  EXPECT_TRUE(pivot::test::contains(same.out, "tag VISIT: 1 / 1 stretches, 4 compared")) << same;
  EXPECT_TRUE(pivot::test::contains(same.out, "SAME within")) << same;
  pivot::test::SpawnResult differ = diff_tag(planted);
  EXPECT_EQ(differ.code, 3) << differ;
  EXPECT_TRUE(pivot::test::contains(differ.out, "max 0.500000 mm")) << differ;
  EXPECT_TRUE(pivot::test::contains(differ.out, "deg: DIFFERENT\ntag TOP:")) << differ;
  pivot::test::SpawnResult only = diff_tag(extra);
  EXPECT_EQ(only.code, 3) << only;
  EXPECT_TRUE(pivot::test::contains(only.out, "tag EXTRA: 0 / 1 stretches")) << only;
  EXPECT_TRUE(pivot::test::contains(only.out, "only in B\n")) << only;
  pivot::test::SpawnResult untagged =
      pivot::test::run_pivot("diff --align tag " + pivot::test::quote(trace_of(d, 0, machine).string()) + " " +
                             pivot::test::quote(trace_of(d, 2, machine).string()));
  EXPECT_EQ(untagged.code, 3) << untagged;
  EXPECT_TRUE(pivot::test::contains(untagged.out, "no (TAG name) comments")) << untagged;
}

}  // namespace

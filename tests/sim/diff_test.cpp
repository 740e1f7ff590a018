// sim::diff_rows alignments against closed forms (parallel lines, one line
// sampled two ways) and the geometric alignment's closest-point search
// against brute force; sim::TraceReader on good and bad input.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "../support/support.hpp"
#include "pivot/sim/diff.hpp"
#include "pivot/sim/trace_reader.hpp"

namespace {

using pivot::sim::DiffAlign;
using pivot::sim::DiffOptions;
using pivot::sim::DiffResult;
using pivot::sim::TraceRow;

TraceRow row(long sample, const Eigen::Vector3d& tip, long motion = -1, const std::string& kind = "G01", long n = -1,
             const Eigen::Vector3d& axis = Eigen::Vector3d::UnitZ()) {
  TraceRow r;
  r.sample = sample;
  r.source = "p.nc:" + std::to_string(sample + 1);
  r.line = sample + 1;
  r.kind = kind;
  r.motion = motion;
  r.n = n;
  r.act_tip = r.cmd_tip = tip;
  r.act_axis = r.cmd_axis = axis;
  return r;
}

/// Points along x from 0 to `to` every `step` (and `to` itself), at height y.
std::vector<TraceRow> line(double to, double step, double y) {
  std::vector<TraceRow> out;
  long k = 0;
  for (double x = 0; x < to - 1e-12; x += step) out.push_back(row(k++, {x, y, 0}));
  out.push_back(row(k, {to, y, 0}));
  return out;
}

DiffResult run(const std::vector<TraceRow>& a, const std::vector<TraceRow>& b, DiffAlign align, double tol = 1e-9) {
  DiffOptions o;
  o.align = align;
  o.tol_mm = tol;
  return pivot::sim::diff_rows(a, b, o);
}

TEST(SimDiff, PathOfTwoParallelLinesIsTheirSpacing) {
  const DiffResult r = run(line(10, 1.0, 0.0), line(10, 0.7, 0.5), DiffAlign::Path);
  EXPECT_NEAR(r.max_tip_mm, 0.5, 1e-12);  // Hausdorff
  EXPECT_NEAR(r.mean_tip_mm, 0.5, 1e-12);
  EXPECT_NEAR(r.percentile_tip_mm, 0.5, 1e-12);
  EXPECT_EQ(r.compared, 11 + 16);  // every sample of A and of B
  EXPECT_FALSE(r.within_tolerance());
  EXPECT_TRUE(run(line(10, 1.0, 0.0), line(10, 0.7, 0.5), DiffAlign::Path, 0.5 + 1e-9).within_tolerance());
}

TEST(SimDiff, PathIsSymmetricHausdorff) {
  // B stops at x = 6: A's samples beyond are up to 4 from B; B is on A.
  const DiffResult r = run(line(10, 1.0, 0.0), line(6, 1.0, 0.0), DiffAlign::Path);
  EXPECT_NEAR(r.max_tip_mm, 4.0, 1e-12);
  EXPECT_EQ(r.max_tip_source, "p.nc:11");  // A's last sample
  const DiffResult s = run(line(6, 1.0, 0.0), line(10, 1.0, 0.0), DiffAlign::Path);
  EXPECT_NEAR(s.max_tip_mm, 4.0, 1e-12);
  EXPECT_EQ(s.max_tip_source, "B p.nc:11");
}

TEST(SimDiff, ArcLengthAlignsOneLineSampledTwoWays) {
  std::vector<TraceRow> b = {row(0, {0, 0, 0}), row(1, {2, 0, 0}), row(2, {10, 0, 0})};
  const DiffResult r = run(line(10, 1.0, 0.0), b, DiffAlign::ArcLength);
  EXPECT_EQ(r.compared, 11);
  EXPECT_LT(r.max_tip_mm, 1e-12);
  EXPECT_NEAR(r.length_a_mm, 10.0, 1e-12);
  EXPECT_NEAR(r.length_b_mm, 10.0, 1e-12);
  EXPECT_TRUE(r.within_tolerance());
  // row by row the same pair differs and leaves 8 rows of A unmatched
  const DiffResult s = run(line(10, 1.0, 0.0), b, DiffAlign::Sample);
  EXPECT_EQ(s.only_in_a, 8);
  EXPECT_NEAR(s.max_tip_mm, 8.0, 1e-12);  // (2,0,0) against (10,0,0)
}

TEST(SimDiff, EndsComparesTheLastRowOfEachFeedMotion) {
  // A: rapid (motion 0), two feed motions of two samples each.
  std::vector<TraceRow> a = {row(0, {0, 0, 50}, 0, "G00"), row(1, {0, 0, 10}, 1), row(2, {5, 0, 10}, 1),
                             row(3, {5, 5, 10}, 2), row(4, {5, 5, 9}, 2)};
  // B: other rapids, the same feed end points sampled once each.
  std::vector<TraceRow> b = {row(0, {9, 9, 80}, 0, "G00"), row(1, {1, 1, 70}, 1, "G00"), row(2, {5, 0, 10}, 2),
                             row(3, {5, 5, 9}, 3)};
  DiffResult r = run(a, b, DiffAlign::Ends);
  EXPECT_EQ(r.compared, 2);
  EXPECT_EQ(r.only_in_a + r.only_in_b, 0);
  EXPECT_LT(r.max_tip_mm, 1e-12);
  DiffOptions o;
  o.align = DiffAlign::Ends;
  o.rapids = true;
  r = pivot::sim::diff_rows(a, b, o);
  EXPECT_EQ(r.compared, 3);
  EXPECT_EQ(r.only_in_b, 1);
  EXPECT_FALSE(r.within_tolerance());
}

TEST(SimDiff, NAlignsBlockEndsByNumber) {
  std::vector<TraceRow> a = {row(0, {1, 0, 0}, 0, "G01", 10), row(1, {2, 0, 0}, 1, "G01", 20),
                             row(2, {3, 0, 0}, 2, "G01", 30)};
  std::vector<TraceRow> b = {row(0, {3, 0, 0}, 0, "G01", 30), row(1, {1, 0, 0}, 1, "G01", 10),
                             row(2, {2.5, 0, 0}, 2, "G01", 20), row(3, {7, 0, 0}, 3, "G01", -1)};
  const DiffResult r = run(a, b, DiffAlign::N);
  EXPECT_EQ(r.compared, 3);
  EXPECT_EQ(r.only_in_a + r.only_in_b, 0);  // the unnumbered block is not part of it
  EXPECT_NEAR(r.max_tip_mm, 0.5, 1e-12);
}

TEST(SimDiff, AxisAngleAndPercentile) {
  std::vector<TraceRow> a, b;
  for (long k = 0; k < 100; ++k) {
    a.push_back(row(k, {0, 0, 0}, k));
    const double ang = (k + 1) * 0.1 * std::numbers::pi / 180;
    b.push_back(row(k, {static_cast<double>(k + 1), 0, 0}, k, "G01", -1, {std::sin(ang), 0, std::cos(ang)}));
  }
  DiffOptions o;
  o.align = DiffAlign::Sample;
  o.tol_mm = 1000;
  o.tol_deg = 5.05;
  const DiffResult r = pivot::sim::diff_rows(a, b, o);
  EXPECT_NEAR(r.percentile_tip_mm, 95.0, 1e-12);  // nearest rank of 1..100
  EXPECT_NEAR(r.mean_tip_mm, 50.5, 1e-12);
  EXPECT_NEAR(r.max_axis_deg, 10.0, 1e-9);
  EXPECT_EQ(r.first_beyond, 50);  // 5.1 deg > 5.05 deg
}

TEST(SimDiff, ClosestPointSearchMatchesBruteForce) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<TraceRow> a, b;
  Eigen::Vector3d p(0, 0, 0);
  for (long k = 0; k < 400; ++k) {
    p += Eigen::Vector3d(u(rng), u(rng), u(rng)) * (k % 50 == 0 ? 40.0 : 1.0);  // a few long jumps
    b.push_back(row(k, p));
  }
  for (long k = 0; k < 300; ++k) a.push_back(row(k, Eigen::Vector3d(u(rng), u(rng), u(rng)) * 60.0));
  // brute force: A -> B polyline and B -> A polyline
  auto seg = [](const Eigen::Vector3d& x, const Eigen::Vector3d& s0, const Eigen::Vector3d& s1) {
    const Eigen::Vector3d d = s1 - s0;
    const double t = d.squaredNorm() > 0 ? std::clamp((x - s0).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    return (s0 + t * d - x).norm();
  };
  auto to_path = [&](const std::vector<TraceRow>& from, const std::vector<TraceRow>& to) {
    double worst = 0, sum = 0;
    for (const TraceRow& x : from) {
      double best = 1e300;
      for (size_t k = 0; k + 1 < to.size(); ++k)
        best = std::min(best, seg(x.act_tip, to[k].act_tip, to[k + 1].act_tip));
      worst = std::max(worst, best);
      sum += best;
    }
    return std::pair{worst, sum};
  };
  const auto [ab_max, ab_sum] = to_path(a, b);
  const auto [ba_max, ba_sum] = to_path(b, a);
  const DiffResult r = run(a, b, DiffAlign::Path);
  EXPECT_NEAR(r.max_tip_mm, std::max(ab_max, ba_max), 1e-9);
  EXPECT_NEAR(r.mean_tip_mm, (ab_sum + ba_sum) / static_cast<double>(a.size() + b.size()), 1e-9);
}

TEST(SimTraceReader, ReadsByColumnNameAndReportsBadInput) {
  pivot::test::TempDir d("pivot-sim-reader");
  const std::string header =
      "sample,source,n,kind,time_s,X,act_x,act_y,act_z,act_i,act_j,act_k,cmd_x,cmd_y,cmd_z,cmd_i,cmd_j,cmd_k,extra\n";
  pivot::test::write_file(d / "ok.csv", "# comment\n" + header + "0,a.nc:3,7,G01,0.5,1,1,2,3,0,0,1,1,2,3,0,0,1,9\n");
  std::vector<TraceRow> rows;
  std::vector<pivot::Diagnostic> diags;
  ASSERT_TRUE(pivot::sim::read_trace(d / "ok.csv", rows, diags));
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].line, 3);
  EXPECT_EQ(rows[0].n, 7);
  EXPECT_EQ(rows[0].motion, -1);  // no motion column: an older trace
  EXPECT_EQ(rows[0].act_tip, Eigen::Vector3d(1, 2, 3));
  pivot::test::write_file(d / "bad.csv", header + "0,a.nc:3,,G01,0.5,1,1,2,x3,0,0,1,1,2,3,0,0,1,9\n");
  EXPECT_FALSE(pivot::sim::read_trace(d / "bad.csv", rows, diags));
  ASSERT_FALSE(diags.empty());
  EXPECT_EQ(format(diags.back()), (d / "bad.csv").string() + ":2:25: error: 'x3' is not a number");
  pivot::test::write_file(d / "short.csv", header + "0,a.nc:3,,G01\n");
  EXPECT_FALSE(pivot::sim::read_trace(d / "short.csv", rows, diags));
  EXPECT_EQ(format(diags.back()), (d / "short.csv").string() + ":2:1: error: row has 4 fields, the header 19");
  // sample, n and motion are counts (the trace fuzz target found a 113-digit sample cast to long)
  pivot::test::write_file(d / "huge.csv",
                          header + std::string(40, '9') + ",a.nc:3,,G01,0.5,1,1,2,3,0,0,1,1,2,3,0,0,1,9\n");
  EXPECT_FALSE(pivot::sim::read_trace(d / "huge.csv", rows, diags));
  EXPECT_EQ(format(diags.back()), (d / "huge.csv").string() + ":2:1: error: '" + std::string(40, '9') +
                                      "' is not a whole number (column sample)");
  pivot::test::write_file(d / "half.csv", header + "0,a.nc:3,2.5,G01,0.5,1,1,2,3,0,0,1,1,2,3,0,0,1,9\n");
  EXPECT_FALSE(pivot::sim::read_trace(d / "half.csv", rows, diags));
  EXPECT_EQ(format(diags.back()), (d / "half.csv").string() + ":2:10: error: '2.5' is not a whole number (column n)");
  // a line number beyond a long in the source reads as 0, as one that is no number
  pivot::test::write_file(d / "line.csv",
                          header + "0,a.nc:" + std::string(30, '9') + ",,G01,0.5,1,1,2,3,0,0,1,1,2,3,0,0,1,9\n");
  ASSERT_TRUE(pivot::sim::read_trace(d / "line.csv", rows, diags));
  EXPECT_EQ(rows.back().line, 0);
}

TEST(SimTraceReader, TagRowsLabelTheRowsBelowThem) {
  pivot::test::TempDir d("pivot-sim-reader-tag");
  const std::string header =
      "sample,source,n,kind,time_s,X,act_x,act_y,act_z,act_i,act_j,act_k,cmd_x,cmd_y,cmd_z,cmd_i,cmd_j,cmd_k\n";
  auto r = [](int k) { return std::to_string(k) + ",a.nc:3,,G01,0.5,1,1,2,3,0,0,1,1,2,3,0,0,1\n"; };
  pivot::test::write_file(d / "tags.csv", "# comment\n" + header + r(0) + "# tag 5 ROUGH PASS\n" + r(1) + r(2) +
                                              "# a comment\n# tag 9 FINISH\n" + r(3) + "# tag 5 ROUGH PASS\n" + r(4));
  std::vector<TraceRow> rows;
  std::vector<pivot::Diagnostic> diags;
  ASSERT_TRUE(pivot::sim::read_trace(d / "tags.csv", rows, diags));
  ASSERT_EQ(rows.size(), 5u);
  const std::vector<std::string> tags{"", "ROUGH PASS", "ROUGH PASS", "FINISH", "ROUGH PASS"};
  const std::vector<long> stretches{-1, 0, 0, 1, 2};
  for (size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(rows[k].tag, tags[k]) << k;
    EXPECT_EQ(rows[k].tag_stretch, stretches[k]) << k;
  }
  pivot::test::write_file(d / "bad.csv", header + r(0) + "# tag VISIT\n" + r(1));
  EXPECT_FALSE(pivot::sim::read_trace(d / "bad.csv", rows, diags));
  ASSERT_FALSE(diags.empty());
  EXPECT_EQ(format(diags.back()), (d / "bad.csv").string() + ":3:7: error: expected '# tag <line> <name>'");
}

TEST(SimDiff, TagAlignsStretchByStretch) {
  // A: stretch P (ends at x = 1, 2), stretch Q (x = 3); B the same, Q 0.25 off, and a name R only in B
  auto tagged = [](std::vector<TraceRow> rows, const std::vector<std::pair<std::string, long>>& tags) {
    for (size_t k = 0; k < rows.size(); ++k) {
      rows[k].tag = tags[k].first;
      rows[k].tag_stretch = tags[k].second;
    }
    return rows;
  };
  const std::vector<TraceRow> a =
      tagged({row(0, {0, 0, 0}, 0, "G00"), row(1, {1, 0, 0}, 1), row(2, {2, 0, 0}, 2), row(3, {3, 0, 0}, 3)},
             {{"", -1}, {"P", 0}, {"P", 0}, {"Q", 1}});
  const std::vector<TraceRow> b = tagged({row(0, {9, 9, 9}, 0, "G00"), row(1, {1, 0, 0}, 1), row(2, {2, 0, 0}, 2),
                                          row(3, {3, 0.25, 0}, 3), row(4, {5, 0, 0}, 4)},
                                         {{"", -1}, {"P", 0}, {"P", 0}, {"Q", 1}, {"R", 2}});
  const DiffResult r = run(a, b, DiffAlign::Tag, 1e-9);
  ASSERT_EQ(r.tags.size(), 3u);
  EXPECT_EQ(r.tags[0].name, "P");
  EXPECT_EQ(r.tags[0].compared, 2);
  EXPECT_TRUE(r.tags[0].same());
  EXPECT_EQ(r.tags[1].name, "Q");
  EXPECT_NEAR(r.tags[1].max_tip_mm, 0.25, 1e-12);
  EXPECT_TRUE(r.tags[1].beyond);
  EXPECT_EQ(r.tags[2].name, "R");
  EXPECT_EQ(r.tags[2].only_in_b, 1);
  EXPECT_EQ(r.compared, 3);  // the untagged rapid is not compared
  EXPECT_EQ(r.only_in_b, 1);
  EXPECT_EQ(r.unmatched_stretches, 1);
  EXPECT_NEAR(r.max_tip_mm, 0.25, 1e-12);
  EXPECT_FALSE(r.within_tolerance());
  // without R and with Q in place: the same
  std::vector<TraceRow> c(b.begin(), b.end() - 1);
  c[3].act_tip = c[3].cmd_tip = {3, 0, 0};
  EXPECT_TRUE(run(a, c, DiffAlign::Tag, 1e-9).within_tolerance());
}

}  // namespace

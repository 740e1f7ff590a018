// machines: the drives: section, good and bad.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "pivot/machines/config.hpp"

namespace pivot::machines {
namespace {

std::string sencer_text() {
  std::ifstream in(PIVOT_SOURCE_DIR "/machines/sencer-ac.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

// line:col (1-based) of the first occurrence of `needle` in `text`
std::pair<int, int> where(const std::string& text, const std::string& needle) {
  const std::size_t p = text.find(needle);
  EXPECT_NE(p, std::string::npos) << needle;
  if (p == std::string::npos) return {0, 0};
  int line = 1, col = 1;
  for (std::size_t i = 0; i < p; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

TEST(DrivesYaml, SencerAcCarriesTables1And2) {
  const LoadResult r = load(PIVOT_SOURCE_DIR "/machines/sencer-ac.yaml");
  ASSERT_TRUE(r.config) << (r.diagnostics.empty() ? "" : format(r.diagnostics[0]));
  ASSERT_TRUE(r.config->drives);
  const Drives& d = *r.config->drives;
  EXPECT_EQ(d.period_s, 0.001);
  ASSERT_EQ(d.axes.size(), 5u);
  EXPECT_EQ(d.axes[0].m, 0.00162);
  EXPECT_EQ(d.axes[1].c, 0.00863);
  EXPECT_EQ(d.axes[2].wn, 180);
  EXPECT_EQ(d.axes[3].m, 0.00682);
  EXPECT_EQ(d.axes[3].ks, 0.5);
  EXPECT_EQ(d.axes[4].c, 0.00368);
  EXPECT_EQ(d.axes[4].gamma, 3);
  EXPECT_EQ(d.axes[0].coulomb_V, 0.2);
  EXPECT_EQ(d.axes[3].encoder, 8.7e-6);
  // --strict's errors point at the ks value
  const auto [line, col] = where(sencer_text(), "ks: 7,");
  EXPECT_EQ(d.axes[0].where_ks.line, line);
  EXPECT_EQ(d.axes[0].where_ks.column, col + 4);
  ASSERT_TRUE(d.friction_tune_peak_um);
  EXPECT_EQ(*d.friction_tune_peak_um, 300.0);
}

struct Bad {
  std::string from, to, needle, message;
  int shift = 0;  // columns from the needle to the reported value
};

TEST(DrivesYaml, BadDriveDataNamesFileLineColumn) {
  const std::string base = sencer_text();
  const std::vector<Bad> cases = {
      {"X: {m: 0.00162", "X: {m: -0.00162", "-0.00162", "must be positive"},
      {"period_s: 0.001", "period_s: 0", "period_s: 0\n", "period_s", 10},
      {"X: {m: 0.00162", "Q: {m: 0.00162", "Q: {", "unknown axis 'Q'"},
      {"controller: smc", "controller: pid", "controller: pid", "expected smc or ppi", 12},
      {"gamma: 25,", "gamma: fast,", "fast", "expected a finite number"},
      {"ks_clamp_ratio: 0.5", "ks_clamp_rato: 0.5", "ks_clamp_rato", "unknown key 'ks_clamp_rato'"},
      {"C: {m: 0.00054, c: 0.00368,", "C: {c: 0.00368,", "C: {c:", "missing key 'm'"},
  };
  for (const Bad& b : cases) {
    const std::string text = replace(base, b.from, b.to);
    const LoadResult r = load_text(text, "s.yaml");
    EXPECT_FALSE(r.config) << b.to;
    ASSERT_FALSE(r.diagnostics.empty()) << b.to;
    const Diagnostic* hit = &r.diagnostics[0];
    for (const Diagnostic& x : r.diagnostics)
      if (x.message.find(b.message) != std::string::npos) hit = &x;
    const Diagnostic& d = *hit;
    EXPECT_NE(d.message.find(b.message), std::string::npos) << format(d);
    const auto [line, col] = where(text, b.needle);
    EXPECT_EQ(d.where.file, "s.yaml");
    EXPECT_EQ(d.where.line, line) << format(d);
    EXPECT_EQ(d.where.column, col + b.shift) << format(d);
  }
}

TEST(DrivesYaml, MissingAxisAndQuantisationWithoutEncoderAreErrors) {
  const std::string base = sencer_text();
  std::string text = base;
  const std::size_t p = text.find("    C: {m: 0.00054");
  text = text.substr(0, p);  // drop the C drive (last lines)
  LoadResult r = load_text(text, "s.yaml");
  ASSERT_FALSE(r.config);
  EXPECT_NE(r.diagnostics[0].message.find("no drive data for axis 'C'"), std::string::npos);
  text = replace(replace(base, "encoder_quantisation: false", "encoder_quantisation: true"),
                 "encoder: 0.0029, wn: 200, ks: 7", "wn: 200, ks: 7");
  r = load_text(text, "s.yaml");
  ASSERT_FALSE(r.config);
  EXPECT_NE(r.diagnostics[0].message.find("'encoder'"), std::string::npos);
}

}  // namespace
}  // namespace pivot::machines

// Tests for pivot/machines/config.hpp: the shipped machine files, unit
// conversion, the bad-YAML golden cases (tests/golden/bad_yaml) and
// robustness against arbitrary input.

#include "pivot/machines/config.hpp"
#include "pivot/machines/robot.hpp"
#include "pivot/machines/hybrid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>
#include "../support/support.hpp"

namespace pivot::machines {
namespace {

using pivot::test::read_file;

namespace fs = std::filesystem;
using kin::AxisType;
using kin::MachineKind;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTight = 1e-12;

const fs::path kRoot = PIVOT_SOURCE_DIR;
const fs::path kBadDir = kRoot / "tests" / "golden" / "bad_yaml";

std::string all_messages(const LoadResult& r) {
  std::string out;
  for (const Diagnostic& d : r.diagnostics) out += format(d) + "\n";
  return out;
}

MachineConfig load_ok(const std::string& file) {
  const LoadResult r = load(kRoot / "machines" / file);
  EXPECT_TRUE(r.diagnostics.empty()) << all_messages(r);
  EXPECT_TRUE(r.config.has_value());
  return r.config.value_or(MachineConfig{});
}

std::vector<std::string> names_of(const kin::MachineModel& m, const std::vector<int>& chain) {
  std::vector<std::string> out;
  for (int i : chain) out.push_back(m.axes.at(static_cast<size_t>(i)).name);
  return out;
}

void expect_vec(const Eigen::Vector3d& got, const Eigen::Vector3d& want, double tol = kTight) {
  EXPECT_TRUE((got - want).norm() <= tol) << "got " << got.transpose() << ", want " << want.transpose();
}

void expect_no_errors_in_nominal(const MachineConfig& c) {
  for (const kin::Axis& a : c.nominal.axes) EXPECT_TRUE(a.errors.is_zero()) << a.name;
}

// The actual model must equal the nominal one apart from the errors.
void expect_same_geometry(const MachineConfig& c) {
  ASSERT_EQ(c.nominal.axes.size(), c.actual.axes.size());
  EXPECT_EQ(c.nominal.kind, c.actual.kind);
  EXPECT_EQ(c.nominal.tool_chain, c.actual.tool_chain);
  EXPECT_EQ(c.nominal.table_chain, c.actual.table_chain);
  for (size_t i = 0; i < c.nominal.axes.size(); ++i) {
    const kin::Axis& n = c.nominal.axes[i];
    const kin::Axis& a = c.actual.axes[i];
    EXPECT_EQ(n.name, a.name);
    EXPECT_EQ(n.type, a.type);
    expect_vec(n.direction, a.direction, 0.0);
    expect_vec(n.point, a.point, 0.0);
    EXPECT_EQ(n.min, a.min);
    EXPECT_EQ(n.max, a.max);
    EXPECT_EQ(n.sense, a.sense);
    EXPECT_EQ(n.rapid_per_s, a.rapid_per_s);
  }
}

// ---------------------------------------------------------------- shipped

TEST(ShippedMachines, Mill3Axis) {
  const MachineConfig c = load_ok("mill-3axis.yaml");
  EXPECT_EQ(c.name, "mill-3axis");
  EXPECT_EQ(c.nominal.name, "mill-3axis");
  EXPECT_EQ(c.nominal.kind, MachineKind::ThreeAxis);
  ASSERT_EQ(c.nominal.axis_count(), 3);
  EXPECT_EQ(names_of(c.nominal, c.nominal.tool_chain), (std::vector<std::string>{"X", "Y", "Z"}));
  EXPECT_TRUE(c.nominal.table_chain.empty());
  for (const kin::Axis& a : c.nominal.axes) {
    EXPECT_EQ(a.type, AxisType::Linear);
    EXPECT_DOUBLE_EQ(a.rapid_per_s, 500.0);  // 30000 mm/min
  }
  const kin::Axis& z = c.nominal.axes[2];
  EXPECT_EQ(z.min, -500.0);
  EXPECT_EQ(z.max, 0.0);
  EXPECT_EQ(c.nominal.axes[0].min, -400.0);
  EXPECT_EQ(c.nominal.axes[1].max, 250.0);
  expect_vec(c.nominal.tool_direction, Eigen::Vector3d::UnitZ());
  expect_no_errors_in_nominal(c);
  expect_same_geometry(c);
  // Y squareness: ez = 20 urad.
  expect_vec(c.actual.axes[1].errors.epsilon_rad, Eigen::Vector3d(0, 0, 20e-6));
  expect_vec(c.actual.axes[1].errors.delta_mm, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_TRUE(c.actual.axes[0].errors.is_zero());
  EXPECT_TRUE(c.actual.axes[2].errors.is_zero());
}

TEST(ShippedMachines, BcTrunnion) {
  const MachineConfig c = load_ok("bc-trunnion.yaml");
  EXPECT_EQ(c.name, "bc-trunnion");
  EXPECT_EQ(c.source, kRoot / "machines" / "bc-trunnion.yaml");
  const kin::MachineModel& m = c.nominal;
  EXPECT_EQ(m.kind, MachineKind::TableTable);
  ASSERT_EQ(m.axis_count(), 5);
  EXPECT_EQ(names_of(m, m.tool_chain), (std::vector<std::string>{"X", "Y", "Z"}));
  EXPECT_EQ(names_of(m, m.table_chain), (std::vector<std::string>{"B", "C"}));
  const int b = m.find_axis("B");
  const int cc = m.find_axis("C");
  ASSERT_EQ(b, 3);
  ASSERT_EQ(cc, 4);
  const kin::Axis& B = m.axes[3];
  const kin::Axis& C = m.axes[4];
  EXPECT_EQ(B.type, AxisType::Rotary);
  expect_vec(B.direction, Eigen::Vector3d::UnitY());
  expect_vec(B.point, Eigen::Vector3d(-300, -200, -450));
  EXPECT_EQ(B.sense, 1.0);
  EXPECT_NEAR(B.min, -120 * kDeg, kTight);
  EXPECT_NEAR(B.max, 120 * kDeg, kTight);
  EXPECT_FALSE(B.continuous);
  EXPECT_NEAR(B.rapid_per_s, 9000.0 / 60.0 * kDeg, kTight);  // deg/min -> rad/s
  EXPECT_EQ(C.type, AxisType::Rotary);
  expect_vec(C.direction, Eigen::Vector3d::UnitZ());
  expect_vec(C.point, Eigen::Vector3d(-300, -200, 0));
  EXPECT_TRUE(C.continuous);
  EXPECT_EQ(C.min, -1e9);
  EXPECT_EQ(C.max, 1e9);
  EXPECT_NEAR(m.axes[0].rapid_per_s, 40000.0 / 60.0, kTight);
  expect_no_errors_in_nominal(c);
  expect_same_geometry(c);
  // True C line at (-299.996, -200.006): 4 um, -6 um -> mm.
  expect_vec(c.actual.axes[4].errors.delta_mm, Eigen::Vector3d(0.004, -0.006, 0));
  const Eigen::Vector3d true_c = c.actual.axes[4].point + c.actual.axes[4].errors.delta_mm;
  EXPECT_NEAR(true_c.x(), -299.996, 1e-9);
  EXPECT_NEAR(true_c.y(), -200.006, 1e-9);
  EXPECT_TRUE(c.actual.axes[3].errors.is_zero());  // B nominal = true
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(c.actual.axes[static_cast<size_t>(i)].errors.is_zero());
}

TEST(ShippedMachines, AcTrunnion) {
  const MachineConfig c = load_ok("ac-trunnion.yaml");
  const kin::MachineModel& m = c.nominal;
  EXPECT_EQ(c.name, "ac-trunnion");
  EXPECT_EQ(m.kind, MachineKind::TableTable);
  ASSERT_EQ(m.axis_count(), 5);
  EXPECT_EQ(names_of(m, m.tool_chain), (std::vector<std::string>{"X", "Y", "Z"}));
  EXPECT_EQ(names_of(m, m.table_chain), (std::vector<std::string>{"A", "C"}));
  const kin::Axis& A = m.axes[static_cast<size_t>(m.find_axis("A"))];
  const kin::Axis& C = m.axes[static_cast<size_t>(m.find_axis("C"))];
  expect_vec(A.direction, Eigen::Vector3d::UnitX());
  expect_vec(A.point, Eigen::Vector3d(0, 0, -70));  // a2 = 70 mm
  EXPECT_NEAR(A.min, -120 * kDeg, kTight);
  EXPECT_NEAR(A.max, 30 * kDeg, kTight);
  EXPECT_FALSE(A.continuous);
  expect_vec(C.point, Eigen::Vector3d::Zero());
  EXPECT_TRUE(C.continuous);
  EXPECT_EQ(A.sense, 1.0);
  EXPECT_EQ(C.sense, 1.0);
  expect_no_errors_in_nominal(c);
  expect_same_geometry(c);
  const kin::MachineModel& t = c.actual;
  expect_vec(t.axes[static_cast<size_t>(t.find_axis("A"))].errors.delta_mm, Eigen::Vector3d(0, 0.005, -0.003));
  expect_vec(t.axes[static_cast<size_t>(t.find_axis("C"))].errors.delta_mm, Eigen::Vector3d(0.002, 0.003, 0));
}

TEST(ShippedMachines, EveryYamlInMachinesLoads) {
  int count = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(kRoot / "machines")) {
    if (e.path().extension() != ".yaml") continue;
    ++count;
    if (pivot::machines::is_robot_file(e.path())) {  // kind serial-robot: machines/robot.hpp
      EXPECT_TRUE(pivot::machines::load_robot(e.path()).config.has_value()) << e.path();
      continue;
    }
    if (machine_kind(e.path()) == kHybridKind) {  // hybrid machines: their own loader (machines/hybrid.hpp)
      const HybridLoadResult h = load_hybrid(e.path());
      EXPECT_TRUE(h.config.has_value() && h.diagnostics.empty()) << e.path();
      continue;
    }
    const LoadResult r = load(e.path());
    EXPECT_TRUE(r.config.has_value()) << e.path() << "\n" << all_messages(r);
    EXPECT_TRUE(r.diagnostics.empty()) << e.path() << "\n" << all_messages(r);
  }
  EXPECT_GE(count, 3);
}

// ---------------------------------------------------------------- units

TEST(LoadText, DefaultsAndConversions) {
  const std::string text =
      "name: t-1\n"
      "kind: head-table\n"
      "tool_direction: [0, 0, 2]\n"
      "axes:\n"
      "  - {name: X, type: linear, direction: [2, 0, 0]}\n"
      "  - {name: A, type: rotary, direction: [0, 0, -3], point_mm: [1, 2, 3], sense: -1,\n"
      "     home_deg: 90, limits_deg: [-180, 180]}\n"
      "  - {name: C, type: rotary, direction: [0, 0, 1], point_mm: [0, 0, 0],\n"
      "     rapid_deg_per_min: 3600}\n"
      "chains: {tool: [X, A], table: [C]}\n"
      "true_geometry:\n"
      "  A: {epsilon_urad: [10, -20, 30]}\n";
  const LoadResult r = load_text(text, "t.yaml");
  ASSERT_TRUE(r.config) << all_messages(r);
  EXPECT_TRUE(r.diagnostics.empty()) << all_messages(r);
  const kin::MachineModel& m = r.config->actual;
  EXPECT_EQ(m.kind, MachineKind::HeadTable);
  expect_vec(m.tool_direction, Eigen::Vector3d::UnitZ());
  const kin::Axis& x = m.axes[0];
  expect_vec(x.direction, Eigen::Vector3d::UnitX());  // normalised
  EXPECT_EQ(x.min, -1e9);
  EXPECT_EQ(x.max, 1e9);
  EXPECT_EQ(x.home, 0.0);
  EXPECT_EQ(x.sense, 1.0);
  EXPECT_DOUBLE_EQ(x.rapid_per_s, 500.0);  // default 30000 mm/min
  const kin::Axis& a = m.axes[1];
  expect_vec(a.direction, -Eigen::Vector3d::UnitZ());
  expect_vec(a.point, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(a.sense, -1.0);
  EXPECT_NEAR(a.home, std::numbers::pi / 2, kTight);
  EXPECT_NEAR(a.min, -std::numbers::pi, kTight);
  EXPECT_NEAR(a.rapid_per_s, 7200.0 / 60.0 * kDeg, kTight);  // default 7200 deg/min
  expect_vec(a.errors.epsilon_rad, Eigen::Vector3d(10e-6, -20e-6, 30e-6));
  const kin::Axis& c = m.axes[2];
  EXPECT_NEAR(c.rapid_per_s, std::numbers::pi / 3.0, kTight);  // 3600 deg/min = 60 deg/s
  EXPECT_FALSE(c.continuous);
  EXPECT_TRUE(r.config->nominal.axes[1].errors.is_zero());
  EXPECT_EQ(r.config->source, fs::path("t.yaml"));
}

TEST(LoadText, LinearDeltaIsAWarningAndIgnored) {
  const std::string text =
      "name: w\n"
      "kind: three-axis\n"
      "axes: [{name: X, type: linear, direction: [1, 0, 0]}]\n"
      "chains: {tool: [X]}\n"
      "true_geometry: {X: {delta_um: [1, 0, 0], epsilon_urad: [0, 5, 0]}}\n";
  const LoadResult r = load_text(text, "w.yaml");
  ASSERT_TRUE(r.config) << all_messages(r);
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_EQ(r.diagnostics[0].severity, Severity::Warning);
  EXPECT_EQ(r.diagnostics[0].where.line, 5);
  EXPECT_NE(r.diagnostics[0].message.find("delta_um"), std::string::npos);
  EXPECT_TRUE(r.config->actual.axes[0].errors.delta_mm.isZero(0.0));
  EXPECT_NEAR(r.config->actual.axes[0].errors.epsilon_rad.y(), 5e-6, kTight);
}

TEST(LoadText, CollectsSeveralErrorsInFileOrder) {
  const std::string text =
      "name: Bad_Name\n"
      "kind: three-axis\n"
      "axes:\n"
      "  - {name: X, type: linear, direction: [0, 0, 0]}\n"
      "  - {name: Y, type: linear, direction: [0, 1, 0], rapid_mm_per_min: -1}\n"
      "chains: {tool: [X, Y, Q]}\n";
  const LoadResult r = load_text(text, "m.yaml");
  EXPECT_FALSE(r.config);
  ASSERT_EQ(r.diagnostics.size(), 4u) << all_messages(r);
  EXPECT_EQ(r.diagnostics[0].where.line, 1);
  EXPECT_EQ(r.diagnostics[1].where.line, 4);
  EXPECT_EQ(r.diagnostics[2].where.line, 5);
  EXPECT_EQ(r.diagnostics[3].where.line, 6);
  EXPECT_EQ(format(r.diagnostics[3]).rfind("m.yaml:6:", 0), 0u) << format(r.diagnostics[3]);
  for (const Diagnostic& d : r.diagnostics) EXPECT_EQ(d.where.file, "m.yaml");
}

TEST(LoadText, FormatShape) {
  const LoadResult r = load_text(
      "name: x\nkind: nope\naxes: [{name: X, type: linear, direction: [1, 0, 0]}]\n"
      "chains: {tool: [X]}\n",
      "machines/x.yaml");
  ASSERT_EQ(r.diagnostics.size(), 1u) << all_messages(r);
  EXPECT_EQ(format(r.diagnostics[0]),
            "machines/x.yaml:2:7: error: key 'kind' in the machine file: expected one of "
            "three-axis, table-table, head-head, head-table, other, got 'nope'");
}

TEST(Load, MissingFileGivesDiagnostic) {
  const fs::path p = kRoot / "machines" / "no-such-machine.yaml";
  const LoadResult r = load(p);
  EXPECT_FALSE(r.config);
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_EQ(r.diagnostics[0].where.file, p.string());
  EXPECT_NE(r.diagnostics[0].message.find("cannot open"), std::string::npos);
  EXPECT_EQ(r.diagnostics[0].severity, Severity::Error);
}

TEST(Load, DirectoryGivesDiagnostic) {
  const LoadResult r = load(kRoot / "machines");
  EXPECT_FALSE(r.config);
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_NE(r.diagnostics[0].message.find("cannot open"), std::string::npos);
}

// ---------------------------------------------------------------- golden bad

struct BadCase {
  std::string name;
  fs::path path;
};

std::vector<BadCase> discover_bad_cases() {
  std::vector<BadCase> out;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(kBadDir, ec)) {
    const std::string file = e.path().filename().string();
    if (e.path().extension() != ".yaml" || file.starts_with("_")) continue;
    std::string name = e.path().stem().string();
    for (char& ch : name)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    out.push_back({name, e.path()});
  }
  std::sort(out.begin(), out.end(), [](const BadCase& a, const BadCase& b) { return a.name < b.name; });
  return out;
}

class BadYaml : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadYaml, FirstDiagnosticMatchesExpectation) {
  const BadCase& c = GetParam();
  const std::string text = read_file(c.path);
  const std::string first_line = text.substr(0, text.find('\n'));
  // "# expect L:C: substring"
  const std::string prefix = "# expect ";
  ASSERT_EQ(first_line.rfind(prefix, 0), 0u) << c.path << ": first line must be '# expect L:C: ...'";
  const std::string spec = first_line.substr(prefix.size());
  int line = 0, column = 0, used = 0;
  ASSERT_EQ(std::sscanf(spec.c_str(), "%d:%d:%n", &line, &column, &used), 2) << spec;
  std::string substring = spec.substr(static_cast<size_t>(used));
  if (!substring.empty() && substring.front() == ' ') substring.erase(0, 1);
  ASSERT_FALSE(substring.empty()) << spec;

  const LoadResult r = load(c.path);
  EXPECT_FALSE(r.config) << c.path;
  ASSERT_FALSE(r.diagnostics.empty()) << c.path;
  EXPECT_TRUE(has_error(r.diagnostics));
  const Diagnostic& d = r.diagnostics.front();
  EXPECT_EQ(d.where.file, c.path.string());
  EXPECT_EQ(d.where.line, line) << all_messages(r);
  EXPECT_EQ(d.where.column, column) << all_messages(r);
  EXPECT_NE(d.message.find(substring), std::string::npos) << "want substring: " << substring << "\n" << all_messages(r);
  for (const Diagnostic& each : r.diagnostics) {
    EXPECT_GT(each.where.line, 0) << format(each);
    EXPECT_GT(each.where.column, 0) << format(each);
  }
}

INSTANTIATE_TEST_SUITE_P(Golden, BadYaml, ::testing::ValuesIn(discover_bad_cases()),
                         [](const ::testing::TestParamInfo<BadCase>& i) { return i.param.name; });

TEST(BadYamlCorpus, HasAtLeastTwentyCases) { EXPECT_GE(discover_bad_cases().size(), 20u); }

// ---------------------------------------------------------------- robustness

TEST(Robustness, DegenerateInputs) {
  const std::vector<std::string> inputs = {
      "",
      "\n\n",
      "# only a comment\n",
      "~",
      "42",
      "- a\n- b\n",
      "[",
      "{",
      "name: [",
      std::string("\x00\x01\x02\xff\xfe\x7f", 6),
      "\xef\xbb\xbfname: x\n",
      std::string(10000, '['),
      std::string(10000, '{'),
      std::string(5000, '-') + " x",
      "&a [*a]",
      "a: *undefined_alias\n",
      "axes: !!map [1]\n",
      "name: x\nkind: other\naxes: [~, [], 7, {}]\nchains: [tool]\n",
      "name: x\nkind: other\naxes:\n  - name: [X]\n    type: {a: b}\n    direction: 5\nchains: "
      "{tool: 1, table: {}}\ntrue_geometry: [1]\n",
      "name: x\nkind: other\naxes: [{name: X, type: linear, direction: [1e999, 0, 0]}]\nchains: "
      "{tool: [X]}\n",
      "name: x\nkind: other\naxes: [{name: X, type: linear, direction: [nan, 0, 0]}]\nchains: "
      "{tool: [[X]]}\n",
      "name: x\nkind: other\naxes: [{name: X, type: linear, direction: [1, 0, 0]}]\nchains: {tool: "
      "[X]}\ntrue_geometry: {X: ~, X: 1}\n",
  };
  for (const std::string& in : inputs) {
    LoadResult r;
    EXPECT_NO_THROW(r = load_text(in, "d.yaml")) << in.substr(0, 40);
    EXPECT_FALSE(r.config) << in.substr(0, 40);
    EXPECT_TRUE(has_error(r.diagnostics)) << in.substr(0, 40);
    for (const Diagnostic& d : r.diagnostics) {
      EXPECT_EQ(d.where.file, "d.yaml");
      EXPECT_FALSE(d.message.empty());
    }
  }
}

// Seeded random mutations of a real machine file: never throws, and either a
// config or an error comes back.
TEST(Robustness, MutatedMachineFiles) {
  const std::string base = read_file(kRoot / "machines" / "bc-trunnion.yaml");
  ASSERT_FALSE(base.empty());
  const unsigned seed = 20240601u;
  std::printf("MutatedMachineFiles seed %u\n", seed);
  std::mt19937 rng(seed);
  const std::string alphabet = "[]{}:,-#&*!|>'\"\t\n 0123456789.eXYZBCabc~?%@`\x01\xff";
  for (int iter = 0; iter < 3000; ++iter) {
    std::string s = base;
    const int edits = 1 + static_cast<int>(rng() % 6);
    for (int k = 0; k < edits && !s.empty(); ++k) {
      const size_t pos = rng() % s.size();
      switch (rng() % 4) {
        case 0:
          s.erase(pos, 1 + rng() % 8);
          break;
        case 1:
          s.insert(pos, 1, alphabet[rng() % alphabet.size()]);
          break;
        case 2:
          s[pos] = alphabet[rng() % alphabet.size()];
          break;
        default: {
          const size_t from = rng() % s.size();
          s.insert(pos, s.substr(from, rng() % 40));
        }
      }
    }
    LoadResult r;
    ASSERT_NO_THROW(r = load_text(s, "mutant.yaml")) << "seed " << seed << " iter " << iter;
    EXPECT_TRUE(r.config.has_value() || has_error(r.diagnostics)) << "seed " << seed << " iter " << iter;
    if (r.config) {
      EXPECT_FALSE(has_error(r.diagnostics));
    }
  }
}

}  // namespace
}  // namespace pivot::machines

// Setup files (machines/setup.hpp): the shipped experiment loads with its
// numbers, and every file in tests/golden/bad_setup/ fails with the first
// error its line 1 names ("# expect L:C: error: message"), at file:line:col.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "pivot/machines/setup.hpp"

namespace fs = std::filesystem;
using namespace pivot;

TEST(Setup, ShippedExperimentLoadsWithItsNumbers) {
  const machines::SetupLoadResult r =
      machines::load_setup(fs::path(PIVOT_SOURCE_DIR) / "programs" / "errormap" / "setup.yaml");
  ASSERT_TRUE(r.setup) << (r.diagnostics.empty() ? "" : format(r.diagnostics[0]));
  const machines::Setup& s = *r.setup;
  const kin::MachineModel& a = s.machine.actual;
  EXPECT_NEAR(a.axes[static_cast<size_t>(a.find_axis("C"))].point.x(), -299.996, 1e-12);
  EXPECT_TRUE(a.axes[static_cast<size_t>(a.find_axis("C"))].errors.delta_mm.isZero());  // replaced by the true pivot
  ASSERT_TRUE(s.stored_before);
  const std::optional<machines::StoredPivots> t = s.stored_for_test();
  ASSERT_TRUE(t);
  EXPECT_NEAR(t->g54_mm.y(), -200.004 + 0.250 + 0.057, 1e-12);
  EXPECT_NEAR(t->p1970x_mm.at(0).second.z(), -450.003 + 0.250, 1e-12);
  EXPECT_NEAR(s.probe.calibrated_radius_mm, 3.0 - 0.010, 1e-12);
  ASSERT_EQ(s.spheres.size(), 1u);
  EXPECT_EQ(s.programs_dir, fs::path(PIVOT_SOURCE_DIR) / "programs" / "errormap");
}

TEST(Setup, BadFilesFailWithTheExpectedFirstError) {
  const fs::path dir = fs::path(PIVOT_SOURCE_DIR) / "tests" / "golden" / "bad_setup";
  int n = 0;
  const fs::path cwd = fs::current_path();
  fs::current_path(PIVOT_SOURCE_DIR);  // names in messages relative to the source tree
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml" || e.path().filename().string()[0] == '_') continue;
    ++n;
    std::ifstream in(e.path());
    std::string first;
    std::getline(in, first);
    ASSERT_EQ(first.rfind("# expect ", 0), 0u) << e.path();
    const fs::path rel = fs::relative(e.path(), PIVOT_SOURCE_DIR);
    const machines::SetupLoadResult r = machines::load_setup(rel);
    EXPECT_FALSE(r.setup) << rel;
    std::string got;
    for (const Diagnostic& d : r.diagnostics)
      if (d.severity == Severity::Error) {
        got = format(d);
        break;
      }
    EXPECT_EQ(got, rel.string() + ":" + first.substr(9)) << rel;
  }
  fs::current_path(cwd);
  EXPECT_GE(n, 8);
}

// true_geometry.error_motions: units converted once, on load (um -> mm,
// urad -> rad, um/m -> ratio, um/h -> mm/s); the controller's model has none.
TEST(ErrorMotionsYaml, LoadWithTheirUnits) {
  const std::string text = R"(name: em
kind: table-table
axes:
  - {name: X, type: linear, direction: [1, 0, 0]}
  - {name: Y, type: linear, direction: [0, 1, 0]}
  - {name: Z, type: linear, direction: [0, 0, 1]}
  - {name: B, type: rotary, direction: [0, 1, 0], point_mm: [0, 0, 0]}
  - {name: C, type: rotary, direction: [0, 0, 1], point_mm: [0, 0, 0], continuous: true}
chains: {tool: [X, Y, Z], table: [B, C]}
true_geometry:
  error_motions:
    EA0C_urad: 20
    EXX_um_per_m: 5
    ECC_urad: {cos: [10, 0], sin: [0, -4]}
    EXC_um: {cos: [0, 2], sin: [1, 0]}
    reversal_C_urad: 30
    thermal_drift_um_per_h: [3.6, 0, -7.2]
    load_sag_um: 8
)";
  const machines::LoadResult r = machines::load_text(text, "em.yaml");
  ASSERT_TRUE(r.config) << (r.diagnostics.empty() ? "" : format(r.diagnostics[0]));
  const kin::ErrorMotions& e = r.config->error_motions;
  EXPECT_DOUBLE_EQ(e.ea0c_rad, 20e-6);
  EXPECT_DOUBLE_EQ(e.exx, 5e-6);
  EXPECT_DOUBLE_EQ(e.ecc_rad.cos_coef[0], 10e-6);
  EXPECT_DOUBLE_EQ(e.ecc_rad.sin_coef[1], -4e-6);
  EXPECT_DOUBLE_EQ(e.exc_mm.cos_coef[1], 2e-3);
  EXPECT_DOUBLE_EQ(e.exc_mm.sin_coef[0], 1e-3);
  EXPECT_DOUBLE_EQ(e.reversal_c_rad, 30e-6);
  EXPECT_NEAR(e.drift_mm_per_s.x(), 1e-6, 1e-18);
  EXPECT_NEAR(e.drift_mm_per_s.z(), -2e-6, 1e-18);
  EXPECT_DOUBLE_EQ(e.sag_mm, 8e-3);
  EXPECT_FALSE(e.is_zero());
}

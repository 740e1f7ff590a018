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

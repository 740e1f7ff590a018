// Golden-file regression of whole programs: every programs/*.nc, programs/cam/*.nc and every
// tests/golden/programs/<case>/input.nc (with its machine.yaml) is run
// through `pivot run` and its trace and final state compared with the
// reviewed expected files. PIVOT_UPDATE_GOLDEN=1 rewrites them; review the
// git diff before committing. Cases whose name starts with '_' are skipped.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pivot/app/run.hpp"
#include "../support/support.hpp"

namespace fs = std::filesystem;

namespace {

using pivot::test::read_file;

struct Case {
  std::string name;
  fs::path program;     // relative to the source dir
  std::string machine;  // empty: from the program's (MACHINE ..) comment
  fs::path expected_dir;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name << " (" << c.program.string() << ")"; }

std::vector<Case> discover() {
  std::vector<Case> cases;
  fs::path src(PIVOT_SOURCE_DIR);
  for (const char* dir : {"programs", "programs/hybrid"})  // programs/hybrid: the hybrid machine (docs/hybrid.md)
    for (const auto& e : fs::directory_iterator(src / dir)) {
      if (e.path().extension() != ".nc" || e.path().filename().string()[0] == '_') continue;
      cases.push_back({e.path().stem().string(), fs::path(dir) / e.path().filename(), "",
                       src / "tests/golden/programs" / e.path().stem()});
    }
  // programs/cam/: CAM-post style programs; goldens in tests/golden/programs/cam_<name>/;
  // programs/shop/: hand-written shop programs (docs/dialect.md), goldens shop_<name>/
  for (const auto& [dir, prefix] : {std::pair{"programs/cam", "cam_"}, std::pair{"programs/shop", "shop_"}})
    if (fs::is_directory(src / dir))
      for (const auto& e : fs::directory_iterator(src / dir)) {
        if (e.path().extension() != ".nc" || e.path().filename().string()[0] == '_') continue;
        const std::string name = prefix + e.path().stem().string();
        cases.push_back({name, fs::path(dir) / e.path().filename(), "", src / "tests/golden/programs" / name});
      }
  for (const auto& e : fs::directory_iterator(src / "tests/golden/programs")) {
    if (!e.is_directory() || !fs::exists(e.path() / "input.nc") || e.path().filename().string()[0] == '_') continue;
    std::string name = e.path().filename().string();
    fs::path rel = fs::path("tests/golden/programs") / name;
    cases.push_back({name, rel / "input.nc",
                     fs::exists(e.path() / "machine.yaml") ? (rel / "machine.yaml").string() : "", e.path()});
  }
  std::sort(cases.begin(), cases.end(), [](const Case& a, const Case& b) { return a.name < b.name; });
  return cases;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string l;
  while (std::getline(ss, l)) out.push_back(l);
  return out;
}

/// A readable diff: the first differing lines with their numbers.
std::string explain(const std::string& expected, const std::string& actual, const fs::path& file) {
  std::vector<std::string> e = lines(expected), a = lines(actual);
  std::ostringstream o;
  o << file.string() << ": " << e.size() << " expected lines, " << a.size() << " actual lines\n";
  int shown = 0;
  size_t n = std::max(e.size(), a.size());
  size_t differing = 0;
  for (size_t k = 0; k < n; ++k) {
    const std::string& x = k < e.size() ? e[k] : std::string("<missing>");
    const std::string& y = k < a.size() ? a[k] : std::string("<missing>");
    if (x == y) continue;
    ++differing;
    if (shown++ < 8) o << "  line " << k + 1 << "\n    expected: " << x << "\n    actual:   " << y << "\n";
  }
  o << "  " << differing << " lines differ. If the change is intended, rerun with PIVOT_UPDATE_GOLDEN=1 "
    << "and review `git diff " << file.parent_path().string() << "`.\n";
  return o.str();
}

class GoldenProgram : public ::testing::TestWithParam<Case> {};

TEST_P(GoldenProgram, TraceAndStateMatch) {
  const Case& c = GetParam();
  ASSERT_EQ(::chdir(PIVOT_SOURCE_DIR), 0);
  fs::path tmp = fs::temp_directory_path() / ("pivot-golden-" + std::to_string(::getpid()) + "-" + c.name);
  fs::create_directories(tmp);
  pivot::app::RunRequest rq;
  rq.program = c.program;
  rq.machine = c.machine;
  rq.trace = tmp / "trace.csv";
  rq.state_json = tmp / "state.json";
  rq.trace_options.step_mm = 5.0;  // coarse: enough for a regression, small files
  rq.trace_options.step_deg = 5.0;
  rq.quiet = true;
  std::ostringstream out, err;
  ASSERT_EQ(pivot::app::run_program(rq, out, err), 0) << err.str();
  bool update = std::getenv("PIVOT_UPDATE_GOLDEN") && std::string(std::getenv("PIVOT_UPDATE_GOLDEN")) == "1";
  for (const auto& [got, name] :
       {std::pair{tmp / "trace.csv", "expected.trace"}, std::pair{tmp / "state.json", "expected.state.json"}}) {
    fs::path want = c.expected_dir / name;
    std::string actual = read_file(got);
    if (update) {
      fs::create_directories(c.expected_dir);
      std::ofstream(want) << actual;
      continue;
    }
    ASSERT_TRUE(fs::exists(want)) << want << " is missing: run with PIVOT_UPDATE_GOLDEN=1 and review it";
    std::string expected = read_file(want);
    EXPECT_TRUE(expected == actual) << explain(expected, actual, want);
  }
  fs::remove_all(tmp);
}

INSTANTIATE_TEST_SUITE_P(Programs, GoldenProgram, ::testing::ValuesIn(discover()),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           std::string n = i.param.name;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

}  // namespace

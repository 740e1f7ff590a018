// Bad-input corpus runner: every tests/golden/bad/<case>.nc must fail with
// exactly the first diagnostic named on its line 1,
//   ; expect L:C: error: CODE message
// and must leave no partial output behind (no trace, no state JSON, no
// temporary files). Files whose name starts with '_' are skipped: they
// document known bugs (see the test report) and are re-enabled by renaming.
//
// PIVOT_UPDATE_GOLDEN=1 rewrites line 1 of every failing case with what
// pivot printed; a person reviews the diff before committing.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "pivot/app/run.hpp"
#include "pivot/interp/controller.hpp"
#include "../support/support.hpp"

namespace fs = std::filesystem;

namespace {

using pivot::test::lines_of;
using pivot::test::read_file;
using pivot::test::TempDir;

// Paths in diagnostics are relative to the source tree, so that the expected
// lines do not depend on where the build directory is.
const bool kInSourceDir = [] {
  if (::chdir(PIVOT_SOURCE_DIR) != 0) std::abort();
  return true;
}();

constexpr const char* kBadDir = "tests/golden/bad";
constexpr const char* kExpectPrefix = "; expect ";
constexpr long kLoopLimit = 100000;  // runaway cases alarm (PV0002) instead of running on

struct Case {
  std::string name;  // gtest name (the file stem, sanitised)
  std::string path;  // as passed to pivot: tests/golden/bad/<stem>.nc
};

std::vector<Case> discover() {
  std::vector<Case> cases;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(kBadDir, ec)) {
    const fs::path& p = e.path();
    std::string stem = p.stem().string();
    if (p.extension() != ".nc" || stem.empty() || stem[0] == '_') continue;
    std::string name = stem;
    for (char& ch : name)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    cases.push_back({name, (fs::path(kBadDir) / p.filename()).string()});
  }
  std::sort(cases.begin(), cases.end(), [](const Case& a, const Case& b) { return a.name < b.name; });
  return cases;
}

struct Outcome {
  int code = -1;
  std::string out, err;
};

// Runs `program` exactly as `pivot run` does, with every output switched on.
Outcome run_case(const std::string& program, const TempDir& dir) {
  pivot::app::RunRequest rq;
  rq.program = program;
  // The program's (MACHINE name) comment wins; otherwise the corpus default.
  if (pivot::interp::Controller::machine_hint(program).empty()) rq.machine = "mill-3axis";
  rq.offsets = dir.path / "offsets.txt";
  rq.trace = dir.path / "trace.csv";
  rq.state_json = dir.path / "state.json";
  rq.controller.max_loop_iterations = kLoopLimit;
  std::ostringstream out, err;
  Outcome o;
  o.code = pivot::app::run_program(rq, out, err);
  o.out = out.str();
  o.err = err.str();
  return o;
}

std::vector<std::string> error_lines(const std::string& err) {
  std::vector<std::string> out;
  for (const std::string& l : lines_of(err))
    if (l.find(": error: ") != std::string::npos || l.rfind("error: ", 0) == 0) out.push_back(l);
  return out;
}

void update_golden(const std::string& path, const std::string& got_line) {
  std::string prefix = path + ":";
  if (got_line.rfind(prefix, 0) != 0) return;
  std::string text = read_file(path);
  size_t nl = text.find('\n');
  std::string rest = nl == std::string::npos ? std::string() : text.substr(nl);
  std::ofstream(path, std::ios::binary) << kExpectPrefix << got_line.substr(prefix.size()) << rest;
}

class BadProgram : public ::testing::TestWithParam<Case> {};

TEST_P(BadProgram, FailsWithTheExpectedFirstDiagnostic) {
  const Case& c = GetParam();
  std::vector<std::string> src = lines_of(read_file(c.path));
  ASSERT_FALSE(src.empty()) << c.path << " is empty";
  std::string first = src[0];
  if (!first.empty() && first.back() == '\r') first.pop_back();
  ASSERT_EQ(first.rfind(kExpectPrefix, 0), 0u)
      << c.path << ":1: line 1 must be \"; expect L:C: error: CODE message\", got: " << first;
  const std::string expected = c.path + ":" + first.substr(std::string(kExpectPrefix).size());

  TempDir dir;
  Outcome o = run_case(c.path, dir);
  std::vector<std::string> errors = error_lines(o.err);
  if (std::getenv("PIVOT_UPDATE_GOLDEN") && !errors.empty() && errors.front() != expected)
    update_golden(c.path, errors.front());

  EXPECT_EQ(o.code, 1) << "stderr:\n" << o.err;
  ASSERT_FALSE(errors.empty()) << "no error line on stderr:\n" << o.err;
  EXPECT_EQ(errors.front(), expected);
  EXPECT_EQ(errors.size(), 1u) << "stderr:\n" << o.err;

  // All or nothing: an alarm leaves no trace, no state and no temporaries;
  // the offsets file is saved (state changes before the alarm stay).
  EXPECT_FALSE(fs::exists(dir.path / "trace.csv"));
  EXPECT_FALSE(fs::exists(dir.path / "state.json"));
  for (const std::string& e : dir.entries()) EXPECT_EQ(e, "offsets.txt") << "left behind: " << e;
}

INSTANTIATE_TEST_SUITE_P(bad_programs, BadProgram, ::testing::ValuesIn(discover()),
                         [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

TEST(bad_programs, CorpusIsLargeAndWellFormed) {
  std::vector<Case> cases = discover();
  EXPECT_GE(cases.size(), 45u);
  for (const Case& c : cases) {
    std::vector<std::string> src = lines_of(read_file(c.path));
    ASSERT_FALSE(src.empty()) << c.path;
    EXPECT_EQ(src[0].rfind(kExpectPrefix, 0), 0u) << c.path;
    EXPECT_EQ(src[0].find("TODO"), std::string::npos) << c.path;
  }
}

// Cases too big to keep as files are generated here.

// A line longer than the reader's buffer is one alarm, not a crash.
fs::path write_long_line_program(const TempDir& dir) {
  fs::path p = dir.path / "long_line.nc";
  std::ofstream f(p);
  f << "G21 G90\n(" << std::string(pivot::interp::LineReader::kBufferSize + 10, 'A') << ")\nM30\n";
  return p;
}

std::vector<std::string> run_generated(const fs::path& p, const TempDir& dir, int& code) {
  pivot::app::RunRequest rq;
  rq.program = p;
  rq.machine = "mill-3axis";
  rq.trace = dir.path / "trace.csv";
  std::ostringstream out, err;
  code = pivot::app::run_program(rq, out, err);
  return error_lines(err.str());
}

const std::string kTooLong =
    " error: PV0003 line longer than " + std::to_string(pivot::interp::LineReader::kBufferSize) + " bytes";

TEST(bad_programs, LineLongerThanTheBuffer) {
  TempDir dir;
  fs::path p = write_long_line_program(dir);
  int code = -1;
  std::vector<std::string> errors = run_generated(p, dir, code);
  EXPECT_EQ(code, 1);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rfind(p.string() + ":", 0), 0u) << errors[0];
  EXPECT_NE(errors[0].find(kTooLong), std::string::npos) << errors[0];
  EXPECT_FALSE(fs::exists(dir.path / "trace.csv"));
}

// The PV0003 alarm names the long line itself, as `pivot check` does (it
// once named the line before: LineReader::last_position() was not advanced
// on TooLong).
TEST(bad_programs, LineLongerThanTheBufferIsReportedAtItsLine) {
  TempDir dir;
  fs::path p = write_long_line_program(dir);
  int code = -1;
  std::vector<std::string> errors = run_generated(p, dir, code);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0], p.string() + ":2:1:" + kTooLong);
}

// Columns beyond 65535 are reported as they are (they were once stored in
// 16 bits and came out as column % 65536: 4465 instead of 70001).
TEST(bad_programs, ColumnBeyond65535) {
  TempDir dir;
  fs::path p = dir.path / "wide.nc";
  std::ofstream(p) << "G21 G90\n" << std::string(70000, ' ') << "G07 X0\n";
  int code = -1;
  std::vector<std::string> errors = run_generated(p, dir, code);
  EXPECT_EQ(code, 1);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0], p.string() + ":2:70001: error: PS0010 G07 is not a G code of this control");
}

}  // namespace

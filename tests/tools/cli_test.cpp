// End-to-end tests of the `pivot` executable: exit codes (0 ok, 1 input
// diagnostics, 2 usage, 3 diff beyond tolerance), messages, and that
// output files appear whole or not at all.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "../support/support.hpp"

namespace fs = std::filesystem;

namespace {

using pivot::test::contains;
using pivot::test::lines_of;
using pivot::test::quote;
using pivot::test::read_file;
using pivot::test::TempDir;
using pivot::test::write_file;

const bool kInSourceDir = [] {
  if (::chdir(PIVOT_SOURCE_DIR) != 0) std::abort();
  return true;
}();

const std::string kPivot = pivot::test::pivot_binary().string();

std::vector<std::string> error_lines(const std::string& err) {
  std::vector<std::string> out;
  for (const std::string& l : lines_of(err))
    if (l.find("error: ") != std::string::npos) out.push_back(l);
  return out;
}

using Result = pivot::test::SpawnResult;

/// Runs `pivot <args>` (args already shell-quoted where needed) from the
/// source directory.
Result pivot_cli(const std::string& args) { return pivot::test::run_pivot(args); }

// ---- usage errors: exit 2 ------------------------------------------------

TEST(cli, BinaryExists) { ASSERT_TRUE(fs::is_regular_file(kPivot)) << kPivot; }

TEST(cli, NoSubcommandIsUsage) {
  Result r = pivot_cli("");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "subcommand")) << r;
}

TEST(cli, UnknownSubcommandIsUsage) {
  Result r = pivot_cli("frobnicate");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_FALSE(r.err.empty()) << r;
}

TEST(cli, UnknownOptionIsUsage) {
  Result r = pivot_cli("run programs/01_linear.nc --frobnicate");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "--frobnicate")) << r;
}

// The word pivot did not understand is named (it once said only "A
// subcommand is required").
TEST(cli, UnknownSubcommandIsNamed) {
  Result r = pivot_cli("frobnicate");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "frobnicate")) << r;
}

// Range errors are one short sentence (CLI::PositiveNumber once printed its
// upper bound, DBL_MAX, with all 309 digits).
TEST(cli, RangeErrorsAreShort) {
  for (const char* args : {"run programs/01_linear.nc --step-mm -1", "run programs/01_linear.nc --max-loops 0",
                           "check --max-errors 0 programs/01_linear.nc"}) {
    Result r = pivot_cli(args);
    EXPECT_EQ(r.code, 2) << r;
    EXPECT_FALSE(contains(r.err, "17976931348623157")) << r;
    EXPECT_TRUE(contains(r.err, "must be > 0") || contains(r.err, "positive")) << r;
  }
}

TEST(cli, RunWithoutProgramIsUsage) {
  Result r = pivot_cli("run");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "program is required")) << r;
}

TEST(cli, MissingMachineNameIsUsage) {
  Result r = pivot_cli("run programs/01_linear.nc --machine no-such-machine");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "machine 'no-such-machine' not found")) << r;
}

TEST(cli, NoMachineAtAllIsUsage) {
  TempDir d;
  fs::path p = d.path / "bare.nc";
  write_file(p, "G21 G90\nG0 X0\nM30\n");
  Result r = pivot_cli("run " + quote(p.string()));
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "no machine")) << r;
}

TEST(cli, NegativeStepIsUsage) {
  Result r = pivot_cli("run programs/01_linear.nc --step-mm -1");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "--step-mm")) << r;
}

TEST(cli, DecimalsOutOfRangeIsUsage) {
  Result r = pivot_cli("run programs/01_linear.nc --decimals 13");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "--decimals")) << r;
}

TEST(cli, BlockSkipOutOfRangeIsUsage) {
  Result r = pivot_cli("run programs/12_block_skip.nc --block-skip 12");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "--block-skip: '12' is not a switch number 1..9")) << r;
}

TEST(cli, BlockSkipNotANumberIsUsage) {
  Result r = pivot_cli("run programs/12_block_skip.nc --block-skip 1,x");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "'x'")) << r;
}

TEST(cli, DiffBadAlignIsUsage) {
  Result r = pivot_cli("diff a.csv b.csv --align bogus");
  EXPECT_EQ(r.code, 2) << r;
}

TEST(cli, OffsetsWithoutSubcommandIsUsage) {
  Result r = pivot_cli("offsets");
  EXPECT_EQ(r.code, 2) << r;
}

// ---- help and version: exit 0 --------------------------------------------

TEST(cli, HelpOnEverySubcommand) {
  struct H {
    const char* args;
    std::vector<const char*> mentions;
  };
  const H helps[] = {
      {"--help", {"run", "check", "diff", "offsets", "--version"}},
      {"run --help",
       {"--machine", "--offsets", "--no-save", "--trace", "--state-json", "--endpoints", "--step-mm", "--step-deg",
        "--decimals", "--block-skip", "--pocket-calculator", "--max-loops", "--program-path", "--progress", "--quiet"}},
      {"check --help", {"--max-errors"}},
      {"diff --help", {"--tol", "--align", "--which"}},
      {"offsets --help", {"show", "set"}},
      {"offsets show --help", {"--machine", "--offsets"}},
      {"offsets set --help", {"--machine", "--offsets", "records"}},
  };
  for (const H& h : helps) {
    Result r = pivot_cli(h.args);
    EXPECT_EQ(r.code, 0) << h.args << "\n" << r;
    for (const char* m : h.mentions)
      EXPECT_TRUE(contains(r.out, m)) << h.args << " does not mention " << m << "\n" << r;
  }
}

TEST(cli, Version) {
  Result r = pivot_cli("--version");
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "pivot")) << r;
}

// ---- run ------------------------------------------------------------------

TEST(cli, RunOfMissingFile) {
  Result r = pivot_cli("run no/such/file.nc --machine mill-3axis");
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "no/such/file.nc: error: cannot open")) << r;
}

TEST(cli, RunOfBadMachineYamlReportsFileLineColumn) {
  TempDir d;
  fs::path yaml = d.path / "odd.yaml";
  std::string text = read_file("machines/mill-3axis.yaml");
  ASSERT_FALSE(text.empty());
  if (text.back() != '\n') text += '\n';
  size_t line = lines_of(text).size() + 1;
  write_file(yaml, text + "colour: red\n");
  Result r = pivot_cli("run programs/01_linear.nc --machine " + quote(yaml.string()));
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r;
  EXPECT_EQ(errors[0].rfind(yaml.string() + ":" + std::to_string(line) + ":1: error: unknown key 'colour'", 0), 0u)
      << r;
}

TEST(cli, RunOfMachineCommentNamingNoMachine) {
  TempDir d;
  fs::path p = d.path / "ghost.nc";
  write_file(p, "(MACHINE no-such-machine)\nG0 X0\nM30\n");
  Result r = pivot_cli("run " + quote(p.string()));
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "machine 'no-such-machine' not found")) << r;
}

TEST(cli, SuccessfulRunWritesWholeFilesAndPrintsTheSummary) {
  TempDir d;
  fs::path trace = d.path / "t.csv", state = d.path / "s.json", off = d.path / "o.txt";
  Result r = pivot_cli("run programs/01_linear.nc --trace " + quote(trace.string()) + " --state-json " +
                       quote(state.string()) + " --offsets " + quote(off.string()));
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "program  programs/01_linear.nc")) << r;
  EXPECT_TRUE(contains(r.out, "machine  mill-3axis")) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("blocks +[0-9]+ +motions [0-9]+ +time [0-9.]+ s"))) << r;
  EXPECT_TRUE(contains(r.out, "trace    " + trace.string() + " (")) << r;
  // Nothing but the three outputs: no .tmp leftovers of the atomic writes.
  EXPECT_EQ(d.entries(), (std::vector<std::string>{"o.txt", "s.json", "t.csv"}));
  std::vector<std::string> t = lines_of(read_file(trace));
  ASSERT_GE(t.size(), 3u);
  EXPECT_EQ(t[0].rfind("# pivot trace v1", 0), 0u) << t[0];
  EXPECT_EQ(t[1].rfind("sample,source,n,kind,time_s,X,Y,Z,cmd_x", 0), 0u) << t[1];
  std::string js = read_file(state);
  EXPECT_TRUE(contains(js, "\"machine\": \"mill-3axis\"")) << js;
  EXPECT_TRUE(contains(js, "\"ended_by_m30\": true")) << js;
  EXPECT_TRUE(contains(read_file(off), "work G54 X=-100")) << read_file(off);
}

TEST(cli, QuietRunPrintsNothing) {
  Result r = pivot_cli("run programs/02_arcs.nc --quiet");
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_EQ(r.out, "") << r;
}

TEST(cli, FailedRunLeavesNoTrace) {
  TempDir d;
  fs::path trace = d.path / "t.csv", state = d.path / "s.json";
  Result r = pivot_cli("run tests/golden/bad/overtravel_plus.nc --machine mill-3axis --trace " + quote(trace.string()) +
                       " --state-json " + quote(state.string()));
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r;
  EXPECT_EQ(errors[0].rfind("tests/golden/bad/overtravel_plus.nc:4:1: error: OT0500", 0), 0u) << r;
  EXPECT_TRUE(d.entries().empty()) << "left behind: " << d.entries().front();
}

TEST(cli, MaxLoopsOption) {
  Result r = pivot_cli("run tests/golden/bad/runaway_goto.nc --machine mill-3axis --max-loops 1000");
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "PV0002 loop-iteration limit of 1000 reached")) << r;
}

TEST(cli, BlockSkipSwitchesChangeTheRun) {
  Result off = pivot_cli("run programs/12_block_skip.nc");
  Result on = pivot_cli("run programs/12_block_skip.nc --block-skip 1,2");
  ASSERT_EQ(off.code, 0) << off;
  ASSERT_EQ(on.code, 0) << on;
  std::regex motions("motions ([0-9]+)");
  std::smatch a, b;
  ASSERT_TRUE(std::regex_search(off.out, a, motions)) << off;
  ASSERT_TRUE(std::regex_search(on.out, b, motions)) << on;
  EXPECT_EQ(std::stoi(a[1]), std::stoi(b[1]) + 2) << off << on;
}

// ---- check ----------------------------------------------------------------

TEST(cli, CheckReportsEverySyntaxError) {
  TempDir d;
  fs::path p = d.path / "three.nc";
  write_file(p,
             "G21 G90\n"
             "G00 X\n"          // 2:5 address without value
             "G00 X1. (OPEN\n"  // 3:9 unclosed comment
             "G01 X1. Y2. F100.\n"
             "#1 = [1 + 2\n"  // 5:12 missing ']'
             "M30\n");
  Result r = pivot_cli("check " + quote(p.string()));
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 3u) << r;
  EXPECT_EQ(errors[0], p.string() + ":2:5: error: PS0005 address X has no value");
  EXPECT_EQ(errors[1], p.string() + ":3:9: error: PV0005 comment '(' is not closed by ')' on this line");
  EXPECT_EQ(errors[2], p.string() + ":5:12: error: PS0114 expected ']'");
  EXPECT_TRUE(contains(r.out, "6 lines, 3 blocks")) << r;
  EXPECT_TRUE(contains(r.out, "3 errors")) << r;
}

TEST(cli, CheckStopsAtMaxErrors) {
  TempDir d;
  fs::path p = d.path / "many.nc";
  write_file(p, "G00 X\nG00 Y\nG00 Z\nG00 X\n");
  Result r = pivot_cli("check --max-errors 2 " + quote(p.string()));
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(error_lines(r.err).size(), 2u) << r;
}

TEST(cli, CheckOfCleanProgram) {
  Result r = pivot_cli("check programs/06_macro_b.nc");
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "0 errors")) << r;
  EXPECT_EQ(r.err, "") << r;
}

TEST(cli, CheckOfMissingFile) {
  Result r = pivot_cli("check no/such/file.nc");
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "no/such/file.nc: error: cannot open")) << r;
}

// ---- diff -----------------------------------------------------------------

struct Traces {
  TempDir d;
  fs::path a = d.path / "a.csv";
  Traces() {
    Result r = pivot_cli("run programs/02_arcs.nc --quiet --trace " + quote(a.string()));
    if (r.code != 0) ADD_FAILURE() << r;
  }
  /// A copy of a.csv with `delta` added to act_x of data row `row` (0-based),
  /// or that field replaced by `text` when given.
  fs::path modified(const std::string& name, int row, double delta, const std::string& text = "") {
    std::vector<std::string> ls = lines_of(read_file(a));
    int header = -1, col = -1, data = -1;
    std::ostringstream o;
    for (size_t k = 0; k < ls.size(); ++k) {
      std::string l = ls[k];
      if (!l.empty() && l[0] != '#') {
        std::vector<std::string> f;
        std::stringstream ss(l);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        if (header < 0) {
          header = static_cast<int>(k);
          col = static_cast<int>(std::find(f.begin(), f.end(), "act_x") - f.begin());
        } else if (++data == row) {
          f[static_cast<size_t>(col)] =
              text.empty() ? std::to_string(std::stod(f[static_cast<size_t>(col)]) + delta) : text;
          l.clear();
          for (size_t i = 0; i < f.size(); ++i) l += (i ? "," : "") + f[i];
          line_of_row = static_cast<int>(k) + 1;
          column_of_field = 1;
          for (int i = 0; i < col; ++i) column_of_field += static_cast<int>(f[static_cast<size_t>(i)].size()) + 1;
        }
      }
      o << l << '\n';
    }
    fs::path p = d.path / name;
    write_file(p, o.str());
    return p;
  }
  int line_of_row = 0, column_of_field = 0;
};

TEST(cli, DiffOfNonTraceReportsFileLineColumn) {
  Traces t;
  Result r = pivot_cli("diff programs/01_linear.nc " + quote(t.a.string()));
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r;
  EXPECT_EQ(errors[0], "programs/01_linear.nc:1:1: error: header has no column act_x (not a pivot trace?)");
}

TEST(cli, DiffOfTraceWithBadNumberReportsFileLineColumn) {
  Traces t;
  fs::path b = t.modified("b.csv", 5, 0.0, "abc");
  Result r = pivot_cli("diff " + quote(t.a.string()) + " " + quote(b.string()));
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r;
  EXPECT_EQ(errors[0], b.string() + ":" + std::to_string(t.line_of_row) + ":" + std::to_string(t.column_of_field) +
                           ": error: 'abc' is not a number");
}

TEST(cli, DiffOfEqualTraces) {
  Traces t;
  Result r = pivot_cli("diff " + quote(t.a.string()) + " " + quote(t.a.string()));
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "SAME within 0.001 mm")) << r;
  EXPECT_TRUE(contains(r.out, "(0 only in A, 0 only in B)")) << r;
}

TEST(cli, DiffBeyondToleranceExits3AndNamesTheFirstSample) {
  Traces t;
  fs::path b = t.modified("b.csv", 7, 0.5);
  Result r = pivot_cli("diff " + quote(t.a.string()) + " " + quote(b.string()));
  EXPECT_EQ(r.code, 3) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("first beyond 0\\.001 mm: sample 7 \\(.*02_arcs\\.nc:[0-9]+\\), "
                                                  "0\\.5000[0-9]* mm")))
      << r;
  EXPECT_TRUE(contains(r.out, "DIFFERENT")) << r;
  // The same pair is within a looser tolerance.
  Result loose = pivot_cli("diff --tol 1 " + quote(t.a.string()) + " " + quote(b.string()));
  EXPECT_EQ(loose.code, 0) << loose;
}

TEST(cli, DiffOfTracesOfDifferentLength) {
  Traces t;
  std::string text = read_file(t.a);
  text.erase(text.rfind('\n', text.size() - 2) + 1);  // drop the last sample
  fs::path b = t.d.path / "short.csv";
  write_file(b, text);
  Result r = pivot_cli("diff " + quote(t.a.string()) + " " + quote(b.string()));
  EXPECT_EQ(r.code, 3) << r;
  EXPECT_TRUE(contains(r.out, "(1 only in A, 0 only in B)")) << r;
}

// ---- offsets --------------------------------------------------------------

TEST(cli, OffsetsSetAndShow) {
  TempDir d;
  fs::path off = d.path / "o.txt";
  Result set = pivot_cli("offsets set --machine mill-3axis --offsets " + quote(off.string()) +
                         " 'work G54 X=-300 Y=-200' 'var 500 1.5'");
  ASSERT_EQ(set.code, 0) << set;
  Result show = pivot_cli("offsets show --machine mill-3axis --offsets " + quote(off.string()));
  EXPECT_EQ(show.code, 0) << show;
  EXPECT_TRUE(contains(show.out, "work G54 X=-300 Y=-200")) << show;
  EXPECT_EQ(d.entries(), std::vector<std::string>{"o.txt"});
}

TEST(cli, OffsetsSetWithBadRecordLeavesTheFileUnchanged) {
  TempDir d;
  fs::path off = d.path / "o.txt";
  ASSERT_EQ(pivot_cli("offsets set --machine mill-3axis --offsets " + quote(off.string()) + " 'work G54 X=-300'").code,
            0);
  const std::string before = read_file(off);
  for (const char* bad : {"'work G99 X=1'", "'bogus'", "'tool 1 hg=abc'", "'work G55 X=1' 'work G54 Q=5'"}) {
    Result r = pivot_cli("offsets set --machine mill-3axis --offsets " + quote(off.string()) + " " + bad);
    EXPECT_EQ(r.code, 1) << bad << "\n" << r;
    std::vector<std::string> errors = error_lines(r.err);
    ASSERT_EQ(errors.size(), 1u) << bad << "\n" << r;
    EXPECT_EQ(errors[0].rfind("<command line>:", 0), 0u) << r;
    EXPECT_EQ(read_file(off), before) << bad;
    EXPECT_EQ(d.entries(), std::vector<std::string>{"o.txt"}) << bad;
  }
}

// A bad record is located by its position on the command line (record 1,
// column 6), not by its line in a merged scratch file (once line 5).
TEST(cli, OffsetsSetBadRecordLocationIsTheRecord) {
  TempDir d;
  fs::path off = d.path / "o.txt";
  Result r = pivot_cli("offsets set --machine mill-3axis --offsets " + quote(off.string()) + " 'work G99 X=1'");
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r;
  EXPECT_EQ(errors[0].rfind("<command line>:1:6: error: unknown work offset 'G99'", 0), 0u) << r;
}

TEST(cli, OffsetsWithMissingMachine) {
  TempDir d;
  Result r = pivot_cli("offsets show --machine no-such-machine --offsets " + quote((d.path / "o.txt").string()));
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "machine 'no-such-machine' not found")) << r;
}

TEST(cli, OffsetsFileThatIsBrokenReportsFileLineColumn) {
  TempDir d;
  fs::path off = d.path / "o.txt";
  write_file(off, "pivot-offsets 1\naxes X Y Z\nwork G54 X=abc\nend\n");
  Result r = pivot_cli("run programs/01_linear.nc --offsets " + quote(off.string()));
  EXPECT_EQ(r.code, 1) << r;
  std::vector<std::string> errors = error_lines(r.err);
  ASSERT_EQ(errors.size(), 1u) << r;
  EXPECT_TRUE(std::regex_search(
      errors[0], std::regex("^" + std::regex_replace(off.string(), std::regex("[.^$|()\\[\\]{}*+?\\\\]"), "\\$&") +
                            ":3:[0-9]+: error: ")))
      << r;
}

}  // namespace

// ---- probing, error maps, calibration from the command line ----------------

TEST(cli, ErrormapWritesJsonPlotsAndProbeSphereData) {
  TempDir t;
  Result r = pivot_cli("errormap programs/errormap/setup.yaml --mode rtcp --json " +
                       quote((t.path / "r.json").string()) + " --plots " + quote((t.path / "plots").string()) +
                       " --probe-sphere " + quote((t.path / "ps").string()));
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "354.267")) << r;  // map 1 radius of the P1970x modes, um
  EXPECT_TRUE(contains(read_file(t.path / "r.json"), "\"schema\": \"pivot errormap v1\""));
  EXPECT_TRUE(contains(read_file(t.path / "plots" / "figure4_distance_from_mean.svg"), "<svg"));
  EXPECT_TRUE(contains(read_file(t.path / "plots" / "figure5_lse_circles.svg"), "<svg"));
  EXPECT_TRUE(contains(read_file(t.path / "ps" / "probe_sphere_rtcp.csv"), "seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm"));
}

TEST(cli, ErrormapOfAMissingSetupIsAnInputError) {
  Result r = pivot_cli("errormap programs/errormap/nothere.yaml");
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "nothere.yaml: error: cannot open setup file")) << r;
}

TEST(cli, RunWithASetupProbesAndPrints) {
  TempDir t;
  // the stored pivots come from the machine file here (no offsets: G54 = 0),
  // so probe map 4 in RTCP with H1 from an offsets file
  Result s = pivot_cli("offsets set --machine bc-trunnion --offsets " + quote((t.path / "o").string()) +
                       " 'work G54 X=-300 Y=-200 Z=-450' 'tool 1 hg=150'");
  ASSERT_EQ(s.code, 0) << s;
  Result r = pivot_cli("run programs/errormap/map4_rtcp.nc --setup programs/errormap/setup.yaml --offsets " +
                       quote((t.path / "o").string()) + " --no-save --dprnt " + quote((t.path / "log").string()));
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "126 G31 skips, 14 DPRNT lines")) << r;
  const std::string log = read_file(t.path / "log");
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 14) << log;
}

TEST(cli, CalibrateAxisTrackOnTheRealTrackerData) {
  const fs::path data = fs::path(PIVOT_SHARED_DIR) / "data" / "fanuc-lt-cpa" / "N1N2N3Jval.csv";
  if (!fs::exists(data)) GTEST_SKIP() << "shared data not found: " << data;
  TempDir t;
  Result r = pivot_cli("calibrate --axis-track " + quote(data.string()) + " --json " +
                       quote((t.path / "at.json").string()) + " --plots " + quote((t.path / "at").string()));
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "J6")) << r;
  EXPECT_TRUE(fs::exists(t.path / "at" / "axis_track_J5.svg"));
  EXPECT_TRUE(contains(read_file(t.path / "at.json"), "\"joint\": 5"));
}

// Tests of `pivot params ...` through the same CLI11 wiring main() uses
// (add_params_commands / params_command_parsed / run_params_command), in
// process: exit codes, messages, refused writes leaving the file unchanged,
// the audit log with its time stamps, diff and check-pivots.

#include "pivot/app/params_cli.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/params/store.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>
#include "../support/machines.hpp"
#include "../support/support.hpp"

namespace pivot::app {
namespace {

using pivot::test::TempDir;

namespace fs = std::filesystem;

std::string read_text(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void write_text(const std::string& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream ss(text);
  for (std::string l; std::getline(ss, l);) out.push_back(l);
  return out;
}

struct Result {
  int code = -1;
  std::string out, err;
};

std::ostream& operator<<(std::ostream& os, const Result& r) {
  return os << "exit " << r.code << "\n--- stdout\n" << r.out << "--- stderr\n" << r.err;
}

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

// `pivot params <args>` as main() runs it: parse errors exit 2 (0 for --help).
Result params(std::vector<std::string> args) {
  CLI::App app{"pivot"};
  app.require_subcommand(1);
  add_params_commands(app);
  args.insert(args.begin(), "params");
  std::vector<std::string> rev(args.rbegin(), args.rend());
  std::ostringstream out, err;
  Result r;
  try {
    app.parse(rev);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e, out, err);
    r.code = code == 0 ? 0 : 2;
    r.out = out.str();
    r.err = err.str();
    return r;
  }
  r.code = params_command_parsed() ? run_params_command(out, err) : -1;
  r.out = out.str();
  r.err = err.str();
  return r;
}

const std::regex kStamp("^\\d{4}-\\d{2}-\\d{2}T\\d{2}:\\d{2}:\\d{2}Z ");

TEST(ParamsCli, ShowCreatesTheFileFromTheMachine) {
  TempDir d;
  const std::string f = d / "bc.params";
  Result r = params({"show", "--params", f, "--machine", "bc-trunnion"});
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(fs::is_regular_file(f));
  EXPECT_TRUE(contains(r.err, "created from machine 'bc-trunnion'")) << r;
  EXPECT_TRUE(contains(r.out, "PWE 0")) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\n 19700  -300 +mm +yes +ROTARY TABLE POSITION X\\n"))) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\n 19680  12 +yes +MECHANISM TYPE"))) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\n  1401  01000000 +#1 LRP"))) << r;
  const std::vector<std::string> log = lines_of(read_text(f + ".log"));
  ASSERT_FALSE(log.empty());
  EXPECT_TRUE(std::regex_search(log[0], kStamp)) << log[0];
  EXPECT_TRUE(contains(log[0], " machine file No.19680 0 -> 12")) << log[0];

  // The second time the file is read, not re-created.
  r = params({"show", "--params", f, "--page", "19700"});
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(r.err.empty()) << r;
  const std::vector<std::string> lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 3u + 15u) << r;
  EXPECT_TRUE(contains(lines[3], "19700"));
  EXPECT_TRUE(contains(lines.back(), "19714"));
}

TEST(ParamsCli, LockedWriteIsRefusedAndChangesNothing) {
  TempDir d;
  const std::string f = d / "bc.params";
  ASSERT_EQ(params({"show", "--params", f, "--machine", "bc-trunnion"}).code, 0);
  const std::string file_before = read_text(f), log_before = read_text(f + ".log");
  Result r = params({"set", "--params", f, "--machine", "bc-trunnion", "19700=-299.998"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(r.err, "error: No. 19700 is protected: turn parameter write enable on (pivot params unlock) first\n");
  EXPECT_EQ(read_text(f), file_before);
  // The log gains the refused attempt, nothing else.
  const std::string log_after = read_text(f + ".log");
  ASSERT_EQ(log_after.rfind(log_before, 0), 0u);
  EXPECT_TRUE(contains(log_after.substr(log_before.size()),
                       " CLI params set No.19700 -300 -> -299.998 refused: parameter write enable is off\n"))
      << log_after;

  // An unprotected parameter needs no PWE.
  r = params({"set", "--params", f, "3401#0=1"});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_EQ(r.out, "No. 3401: 00000000 -> 10000000\n");
}

TEST(ParamsCli, UnlockSetLockIsLogged) {
  TempDir d;
  const std::string f = d / "bc.params";
  Result r = params({"unlock", "--params", f, "--machine", "bc-trunnion"});
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "PWE on")) << r;
  r = params({"set", "--params", f, "19700=-299.998", "19702=-450.003", "19696#5=1"});
  ASSERT_EQ(r.code, 0) << r;
  EXPECT_EQ(r.out, "No. 19696: 00000000 -> 00000100\nNo. 19700: -300 -> -299.998\nNo. 19702: -450 -> -450.003\n");
  r = params({"lock", "--params", f});
  ASSERT_EQ(r.code, 0) << r;
  r = params({"lock", "--params", f});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_EQ(r.out, "PWE already off\n");

  r = params({"log", "--params", f});
  ASSERT_EQ(r.code, 0) << r;
  std::vector<std::string> log = lines_of(r.out);
  ASSERT_GE(log.size(), 5u);
  for (const std::string& l : log) EXPECT_TRUE(std::regex_search(l, kStamp)) << l;
  const size_t n = log.size();
  EXPECT_TRUE(contains(log[n - 5], " CLI PWE 0 -> 1")) << log[n - 5];
  // The log keeps the order of the writes; stdout lists them by number.
  EXPECT_TRUE(contains(log[n - 4], " CLI params set No.19700 -300 -> -299.998")) << log[n - 4];
  EXPECT_TRUE(contains(log[n - 3], " CLI params set No.19702 -450 -> -450.003")) << log[n - 3];
  EXPECT_TRUE(contains(log[n - 2], " CLI params set No.19696 00000000 -> 00000100")) << log[n - 2];
  EXPECT_TRUE(contains(log[n - 1], " CLI PWE 1 -> 0")) << log[n - 1];
  EXPECT_EQ(read_text(f + ".log"), r.out);
  EXPECT_TRUE(contains(read_text(f), "pwe 0\n"));
}

TEST(ParamsCli, SetIsAllOrNothing) {
  TempDir d;
  const std::string f = d / "bc.params";
  ASSERT_EQ(params({"unlock", "--params", f, "--machine", "bc-trunnion"}).code, 0);
  const std::string before = read_text(f);
  Result r = params({"set", "--params", f, "19700=1", "19680=5"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(r.err, "error: No. 19680: value out of range (0, 2, 12 or 21)\n");
  EXPECT_EQ(read_text(f), before);
  r = params({"set", "--params", f, "12345=1"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(r.err, "error: No. 12345 is not a parameter pivot knows\n");
  r = params({"set", "--params", f, "1422#0=1"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(r.err, "error: No. 1422 is not a bit parameter: write it whole, without #bit\n");
  r = params({"set", "--params", f, "19700=abc"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(r.err, "error: No. 19700: bad value 'abc' (expected -999999.999..999999.999)\n");
  r = params({"set", "--params", f, "1401=2"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "8 binary digits")) << r;
  r = params({"set", "--params", f, "1401=11000000"});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(read_text(f), "\nN19700 P-300 ")) << "19700=1 was not written";
  r = params({"set", "--params", f, "19700"});
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "expected N=VALUE or N#BIT=0|1")) << r;
  r = params({"set", "--params", f, "3401#x=1"});
  EXPECT_EQ(r.code, 2) << r;
  // No. 8000#0 is PWE: switched by params unlock / lock only, never by set.
  r = params({"set", "--params", f, "8000#0=0"});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "is switched only by an operator, as its own step")) << r;
  EXPECT_TRUE(contains(read_text(f), "pwe 1\n"));
  ASSERT_EQ(params({"lock", "--params", f}).code, 0);
  r = params({"set", "--params", f, "3410=0.02"});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_EQ(r.out, "no change\n");
}

TEST(ParamsCli, InputAndUsageErrors) {
  TempDir d;
  const std::string f = d / "x.params";
  Result r = params({"show", "--params", f});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "no such parameter file; give --machine M")) << r;
  r = params({"show", "--params", f, "--machine", "no-such-machine"});
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "machine 'no-such-machine' not found")) << r;
  EXPECT_FALSE(fs::exists(f));
  write_text(f, "pivot-params 1\npwe 0\nN19680 P5\nend\n");
  r = params({"show", "--params", f});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_EQ(r.err, f + ":3:9: error: No. 19680: 5 is out of range (0, 2, 12 or 21)\n");
  r = params({"log", "--params", f});
  EXPECT_EQ(r.code, 1) << r;
  r = params({});
  EXPECT_EQ(r.code, 2) << r;
  r = params({"set", "--params", f});
  EXPECT_EQ(r.code, 2) << r;
  r = params({"show"});
  EXPECT_EQ(r.code, 2) << r;
  r = params({"frobnicate"});
  EXPECT_EQ(r.code, 2) << r;
  r = params({"show", "--help"});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "--page")) << r;
}

TEST(ParamsCli, MismatchedMachineWarns) {
  TempDir d;
  const std::string f = d / "bc.params";
  ASSERT_EQ(params({"show", "--params", f, "--machine", "bc-trunnion"}).code, 0);
  Result r = params({"show", "--params", f, "--machine", "ac-trunnion"});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.err, "warning: No. 19682 (1st rotary direction) is 2, the machine 'ac-trunnion' gives 1 (A)"))
      << r;
}

TEST(ParamsCli, DiffListsBothValues) {
  TempDir d;
  const std::string a = d / "a.params", b = d / "b.params";
  ASSERT_EQ(params({"show", "--params", a, "--machine", "bc-trunnion"}).code, 0);
  ASSERT_EQ(params({"unlock", "--params", b, "--machine", "bc-trunnion"}).code, 0);
  ASSERT_EQ(params({"set", "--params", b, "19700=-299.998"}).code, 0);
  Result r = params({"diff", a, b});
  ASSERT_EQ(r.code, 0) << r;
  const std::vector<std::string> lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 3u) << r;
  EXPECT_EQ(lines[0], "PWE     A 0  B 1");
  EXPECT_TRUE(std::regex_search(lines[1], std::regex("^No. 19700 A -300 +B -299.998 +mm +ROTARY TABLE POSITION X$")))
      << lines[1];
  EXPECT_EQ(lines[2], "2 difference(s)");
  r = params({"diff", a, a});
  EXPECT_EQ(r.out, "no differences\n");
  r = params({"diff", a, d / "missing.params"});
  EXPECT_EQ(r.code, 1) << r;
}

// SCIENCE.md §1's "before the test" state: P1970x B pivot = true + (0.002,
// 0, -0.003), C pivot = true + (-0.001, 0.002, 0), G54 = (P1970x C x +
// 0.009, P1970x C y, P1970x B z): the 9 um X discrepancy.
TEST(ParamsCli, CheckPivotsFindsTheNineMicronX) {
  TempDir d;
  const std::string f = d / "bc.params", off = d / "bc.offsets";
  ASSERT_EQ(params({"unlock", "--params", f, "--machine", "bc-trunnion"}).code, 0);
  ASSERT_EQ(params({"set", "--params", f, "19700=-299.998", "19702=-450.003", "19703=0.001", "19704=-0.004"}).code, 0);
  ASSERT_EQ(params({"lock", "--params", f}).code, 0);
  write_text(off, "pivot-offsets 1\naxes X Y Z B C\nwork G54 X=-299.988 Y=-200.004 Z=-450.003\nend\n");
  Result r = params({"check-pivots", "--params", f, "--machine", "bc-trunnion", "--offsets", off});
  EXPECT_EQ(r.code, 3) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\nX +-299.988000 +-299.997000 +9.0  BEYOND\\n"))) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\nY +-200.004000 +-200.004000 +0.0\\n"))) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\nZ +-450.003000 +-450.003000 +0.0\\n"))) << r;
  EXPECT_TRUE(contains(r.out, "miss each other by 1.0 um")) << r;
  EXPECT_TRUE(contains(r.out, "disagree beyond 5.0 um on X")) << r;

  r = params({"check-pivots", "--params", f, "--machine", "bc-trunnion", "--offsets", off, "--tol", "0.01"});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(contains(r.out, "agrees with the P1970x page within 10.0 um")) << r;

  // G55 is empty (zeros): far off.
  r = params({"check-pivots", "--params", f, "--machine", "bc-trunnion", "--offsets", off, "--work", "G55"});
  EXPECT_EQ(r.code, 3) << r;
  r = params({"check-pivots", "--params", f, "--machine", "bc-trunnion", "--offsets", off, "--work", "G60"});
  EXPECT_EQ(r.code, 2) << r;
  r = params({"check-pivots", "--params", f, "--machine", "bc-trunnion", "--offsets", d / "none.offsets"});
  EXPECT_EQ(r.code, 1) << r;
  r = params({"check-pivots", "--params", f, "--machine", "bc-trunnion"});
  EXPECT_EQ(r.code, 2) << r << "--offsets is required";
}

TEST(ParamsCli, CheckPivotsFreshFromTheMachine) {
  TempDir d;
  const std::string f = d / "ac.params", off = d / "ac.offsets";
  write_text(off, "pivot-offsets 1\naxes X Y Z A C\nwork G54 X=0 Y=0 Z=-70.002\nend\n");
  Result r = params({"check-pivots", "--params", f, "--machine", "ac-trunnion", "--offsets", off});
  EXPECT_EQ(r.code, 0) << r;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\nZ +-70.002000 +-70.000000 +-2.0\\n"))) << r;
  r = params({"check-pivots", "--params", d / "m.params", "--machine", "mill-3axis", "--offsets", off});
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, "is three-axis")) << r;
}

// machines/bc-trunnion.params is what from_machine makes of the shipped
// machine; `show` on it reads it without creating anything.
TEST(ParamsCli, ShippedSampleMatchesTheMachine) {
  const std::string root = PIVOT_SOURCE_DIR;
  machines::LoadResult lr = machines::load(root + "/machines/bc-trunnion.yaml");
  ASSERT_TRUE(lr.config.has_value());
  params::Store sample;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(sample.load(root + "/machines/bc-trunnion.params", diags));
  const params::Store expect = params::Store::from_machine(lr.config->nominal);
  EXPECT_TRUE(params::Store::differences(sample, expect).empty());
  EXPECT_EQ(sample.pwe(), expect.pwe());
  EXPECT_TRUE(params::machine_mismatches(sample, lr.config->nominal).empty());
}

}  // namespace
}  // namespace pivot::app

// `pivot regress` end to end: the shipped goldens' manifest lists exactly
// the golden cases and passes; a planted regression fails with exit 3 and a
// JUnit <failure> naming it; the shard recipe (--shard i/n, then --merge of
// the shards' JUnit files) covers the manifest once; bad input is exit 1/2
// with file:line:column.

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>

#include "../support/support.hpp"

namespace {

namespace fs = std::filesystem;
using pivot::test::contains;
using pivot::test::quote;
using pivot::test::read_file;
using pivot::test::run_pivot;
using pivot::test::TempDir;
using pivot::test::write_file;

const fs::path kSrc = PIVOT_SOURCE_DIR;
const std::string kManifest = "tests/regress/goldens.manifest";

/// The golden cases as tests/golden/golden_programs_test.cpp discovers them.
std::set<std::string> golden_cases() {
  std::set<std::string> out;
  for (const auto& [dir, prefix] :
       {std::pair{"programs", ""}, {"programs/hybrid", ""}, {"programs/cam", "cam_"}, {"programs/shop", "shop_"}})
    for (const auto& e : fs::directory_iterator(kSrc / dir))
      if (e.path().extension() == ".nc" && e.path().filename().string()[0] != '_')
        out.insert(prefix + e.path().stem().string());
  for (const auto& e : fs::directory_iterator(kSrc / "tests/golden/programs"))
    if (e.is_directory() && fs::exists(e.path() / "input.nc") && e.path().filename().string()[0] != '_')
      out.insert(e.path().filename().string());
  return out;
}

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(RegressCli, GoldensManifestListsEveryGoldenCase) {
  const auto r = run_pivot("regress " + kManifest + " --list");
  ASSERT_EQ(r.code, 0) << r;
  const std::vector<std::string> listed = pivot::test::lines_of(r.out);
  const std::set<std::string> names(listed.begin(), listed.end());
  EXPECT_EQ(names.size(), listed.size());
  EXPECT_EQ(names, golden_cases()) << "add or remove the case in " << kManifest;
}

TEST(RegressCli, ShippedGoldensPassWithJUnitAndJson) {
  TempDir t("pivot-regress-cli");
  const auto r = run_pivot("regress " + kManifest + " --jobs 2 --junit " + quote((t / "g.xml").string()) + " --json " +
                           quote((t / "g.json").string()));
  ASSERT_EQ(r.code, 0) << r;
  const size_t n = golden_cases().size();
  EXPECT_TRUE(contains(r.out, "regress: " + std::to_string(n) + " entries (shard 1/1), " + std::to_string(n) +
                                  " pass, 0 fail, 0 error (2 jobs"))
      << r;
  const std::string xml = read_file(t / "g.xml");
  EXPECT_TRUE(contains(xml, "tests=\"" + std::to_string(n) + "\" failures=\"0\" errors=\"0\"")) << xml;
  EXPECT_EQ(count(xml, "<testcase "), static_cast<int>(n));
  EXPECT_TRUE(contains(xml, "<testcase classname=\"goldens.manifest\" name=\"01_linear\"")) << xml;
  const std::string json = read_file(t / "g.json");
  EXPECT_TRUE(contains(json, "\"passed\": " + std::to_string(n) + ",")) << json;
  EXPECT_TRUE(contains(json, "{\"suite\": \"goldens.manifest\", \"name\": \"post_bc_tw\", \"status\": \"pass\""))
      << json;
}

TEST(RegressCli, PlantedRegressionIsFoundAndNamed) {
  TempDir t("pivot-regress-cli");
  // A copy of two goldens, one with a single trace value changed by 1 um.
  for (const char* c : {"01_linear", "02_arcs"}) {
    fs::create_directories(t / "golden" / c);
    fs::copy(kSrc / "tests/golden/programs" / c, t / "golden" / c, fs::copy_options::recursive);
  }
  const fs::path trace = t / "golden/02_arcs/expected.trace";
  std::vector<std::string> lines = pivot::test::lines_of(read_file(trace));
  ASSERT_GT(lines.size(), 10u);
  std::string& row = lines[10];
  const size_t comma = row.find(',', row.find(',') + 1);  // after the second column
  const size_t dot = row.find('.', comma);
  ASSERT_NE(dot, std::string::npos) << row;
  row[dot + 3] = row[dot + 3] == '9' ? '8' : static_cast<char>(row[dot + 3] + 1);
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  write_file(trace, text);
  write_file(t / "m.manifest", "root " + kSrc.string() +
                                   "\ndefault step=5\n"
                                   "01_linear program=programs/01_linear.nc golden=" +
                                   (t / "golden/01_linear").string() + "\n02_arcs program=programs/02_arcs.nc golden=" +
                                   (t / "golden/02_arcs").string() + "\n");
  const auto r =
      run_pivot("regress " + quote((t / "m.manifest").string()) + " --junit " + quote((t / "r.xml").string()));
  EXPECT_EQ(r.code, 3) << r;
  EXPECT_TRUE(contains(r.out, "2 entries (shard 1/1), 1 pass, 1 fail, 0 error")) << r;
  EXPECT_TRUE(contains(r.err, "FAIL: 02_arcs: " + trace.string() + " differs")) << r;
  EXPECT_TRUE(contains(r.err, "line 11\n  expected: " + lines[10] + "\n")) << r;
  const std::string xml = read_file(t / "r.xml");
  EXPECT_TRUE(contains(xml, "failures=\"1\"")) << xml;
  EXPECT_TRUE(contains(xml, "name=\"02_arcs\"")) << xml;
  EXPECT_EQ(count(xml, "<failure "), 1) << xml;
}

TEST(RegressCli, ShardsThenMergeCoverTheManifestOnce) {
  TempDir t("pivot-regress-cli");
  std::string files;
  int listed = 0;
  for (int i = 1; i <= 3; ++i) {
    const std::string f = (t / ("shard" + std::to_string(i) + ".xml")).string();
    const auto l = run_pivot("regress " + kManifest + " --list --shard " + std::to_string(i) + "/3");
    ASSERT_EQ(l.code, 0) << l;
    listed += static_cast<int>(pivot::test::lines_of(l.out).size());
    const auto r =
        run_pivot("regress " + kManifest + " --jobs 1 --shard " + std::to_string(i) + "/3 --junit " + quote(f));
    ASSERT_EQ(r.code, 0) << r;
    files += " " + quote(f);
  }
  const int n = static_cast<int>(golden_cases().size());
  EXPECT_EQ(listed, n);
  const auto m = run_pivot("regress --merge" + files + " --junit " + quote((t / "all.xml").string()) + " --json " +
                           quote((t / "all.json").string()));
  ASSERT_EQ(m.code, 0) << m;
  EXPECT_TRUE(contains(m.out, "regress: " + std::to_string(n) + " entries, " + std::to_string(n) + " pass")) << m;
  const std::string xml = read_file(t / "all.xml");
  EXPECT_EQ(count(xml, "<testcase "), n) << xml;
  EXPECT_TRUE(contains(read_file(t / "all.json"), "\"total\": " + std::to_string(n) + ","))
      << read_file(t / "all.json");
  // A shard given twice is refused: it would count its cases twice.
  const auto twice = run_pivot("regress --merge" + files + " " + quote((t / "shard1.xml").string()));
  EXPECT_EQ(twice.code, 1) << twice;
  EXPECT_TRUE(contains(twice.err, "shard1.xml: error: test case")) << twice;
  // A merged failure keeps the exit status non-zero.
  std::string one = read_file(t / "shard2.xml");
  const size_t p = one.find("/>\n", one.find("<testcase "));
  ASSERT_NE(p, std::string::npos);
  one.replace(p, 3, "><failure message=\"planted\">x</failure></testcase>\n");
  write_file(t / "shard2.xml", one);
  const auto failed = run_pivot("regress --merge" + files);
  EXPECT_EQ(failed.code, 3) << failed;
}

// The local form of the documented sharding recipe (docs/performance.md):
// a shell starts the shards in parallel, the same command merges them.
TEST(RegressCli, ShardRecipeWithXargs) {
  TempDir t("pivot-regress-cli");
  const std::string pivot = quote(pivot::test::pivot_binary().string());
  const std::string m = quote((kSrc / kManifest).string());
  const std::string script = "cd " + quote(t.path.string()) + " && seq 1 4 | xargs -P 2 -I{} " + pivot + " regress " +
                             m + " --jobs 1 --shard {}/4 --junit shard{}.xml >/dev/null && " + pivot +
                             " regress --merge shard*.xml --junit all.xml > merge.txt";
  ASSERT_EQ(std::system(script.c_str()), 0) << script << "\n" << read_file(t / "merge.txt");
  const int n = static_cast<int>(golden_cases().size());
  EXPECT_EQ(count(read_file(t / "all.xml"), "<testcase "), n);
  EXPECT_TRUE(contains(read_file(t / "merge.txt"), std::to_string(n) + " pass, 0 fail, 0 error"))
      << read_file(t / "merge.txt");
}

TEST(RegressCli, BadInputIsAClearError) {
  TempDir t("pivot-regress-cli");
  write_file(t / "bad.manifest", "a program=x.nc\n");
  auto r = run_pivot("regress " + quote((t / "bad.manifest").string()));
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, (t / "bad.manifest").string() + ":1:1: error: entry 'a' has no golden=")) << r;
  r = run_pivot("regress " + kManifest + " --shard 4/3");
  EXPECT_EQ(r.code, 2) << r;
  EXPECT_TRUE(contains(r.err, "--shard 4/3: expected i/n")) << r;
  r = run_pivot("regress " + quote((t / "missing.manifest").string()));
  EXPECT_EQ(r.code, 1) << r;
  write_file(t / "bad.xml", "<testsuites>\n<testsuite name=\"x\">\n");
  r = run_pivot("regress --merge " + quote((t / "bad.xml").string()));
  EXPECT_EQ(r.code, 1) << r;
  EXPECT_TRUE(contains(r.err, (t / "bad.xml").string() + ":3:1: error: JUnit XML")) << r;
  // An entry whose program alarms is an error of that entry, not of the command.
  write_file(t / "alarm.nc", "(MACHINE mill-3axis)\nG1 X1 Q\nM30\n");
  fs::create_directories(t / "g");
  write_file(t / "g/expected.trace", "x\n");
  write_file(t / "a.manifest", "alarm program=alarm.nc golden=g\n");
  r = run_pivot("regress " + quote((t / "a.manifest").string()));
  EXPECT_EQ(r.code, 3) << r;
  EXPECT_TRUE(contains(r.err, "ERROR: alarm: pivot run exited with 1")) << r;
  EXPECT_TRUE(contains(r.err, "alarm.nc:2:")) << r;
}

}  // namespace

// `pivot run --trace-format binary` (docs/trace.md "Binary trace"). Oracles
// independent of the binary writer: the CSV trace of the same run at 12
// decimals (a number read back from both agrees to half a unit of the 12th
// decimal), kin::tool_pose of the machine at the row's axes, the byte layout
// the doc gives (decoded here by hand), and `pivot diff`.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <numbers>
#include <sstream>

#include "../support/support.hpp"
#include "pivot/app/run.hpp"
#include "pivot/kinematics/kinematics.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/sim/binary_trace.hpp"
#include "pivot/sim/trace_reader.hpp"

namespace pivot {
namespace {

namespace fs = std::filesystem;
using test::contains;
using test::TempDir;
using test::write_file;

const fs::path kSource = PIVOT_SOURCE_DIR;
// By path: a machine name is looked up from the working folder too (ctest runs in the build tree).
const std::string kBcTrunnion = (kSource / "machines/bc-trunnion.yaml").string();

/// A row record of the 5-axis machines here (binary_trace.hpp).
size_t binary_trace_row_bytes() { return sim::binary_trace::row_bytes(1 + 5 + 12, false); }

/// app::run_program to `trace` (CSV at 12 decimals, or binary); the exit code, stderr in `err`.
int run(const fs::path& program, const std::string& machine, const fs::path& trace, sim::TraceFormat format,
        std::string& err, const std::function<void(app::RunRequest&)>& tune = {}) {
  app::RunRequest rq;
  rq.program = program;
  rq.machine = machine;
  rq.trace = trace;
  rq.trace_options.decimals = 12;
  rq.trace_options.format = format;
  rq.quiet = true;
  if (tune) tune(rq);
  std::ostringstream out, e;
  const int code = app::run_program(rq, out, e);
  err = e.str();
  return code;
}

struct Read {
  bool ok = false;
  bool binary = false;
  std::vector<std::string> columns;
  std::vector<sim::TraceRow> rows;
  std::vector<Diagnostic> diags;
};

Read read(const fs::path& trace) {
  Read r;
  sim::TraceReader reader;
  if (!reader.open(trace, r.diags)) return r;
  r.binary = reader.binary();
  r.columns = reader.columns();
  sim::TraceRow row;
  int k;
  while ((k = reader.next(row, r.diags)) == 1) r.rows.push_back(row);
  r.ok = k == 0;
  return r;
}

/// The CSV (12 decimals, axis components too) and the binary trace of one run read alike.
void expect_same_trace(const fs::path& csv, const fs::path& bin) {
  const Read a = read(csv), b = read(bin);
  ASSERT_TRUE(a.ok) << (a.diags.empty() ? "" : format(a.diags[0]));
  ASSERT_TRUE(b.ok) << (b.diags.empty() ? "" : format(b.diags[0]));
  EXPECT_FALSE(a.binary);
  EXPECT_TRUE(b.binary);
  ASSERT_EQ(a.columns, b.columns);
  ASSERT_EQ(a.rows.size(), b.rows.size());
  ASSERT_GT(a.rows.size(), 0u);
  for (size_t i = 0; i < a.rows.size(); ++i) {
    const sim::TraceRow &x = a.rows[i], &y = b.rows[i];
    ASSERT_EQ(x.sample, y.sample);
    ASSERT_EQ(x.source, y.source) << "row " << i;
    ASSERT_EQ(x.line, y.line);
    ASSERT_EQ(x.n, y.n) << x.source;
    ASSERT_EQ(x.kind, y.kind) << x.source;
    ASSERT_EQ(x.motion, y.motion) << x.source;
    ASSERT_EQ(x.tag, y.tag) << x.source;
    ASSERT_EQ(x.tag_stretch, y.tag_stretch) << x.source;
    ASSERT_EQ(x.values.size(), y.values.size());
    for (size_t k = 0; k < x.values.size(); ++k) {
      if (std::isnan(x.values[k])) {
        ASSERT_TRUE(std::isnan(y.values[k])) << a.columns[k] << " at " << x.source;
        continue;
      }
      // The CSV rounds to 12 decimals (half a unit: 0.5e-12); its scaling
      // by 10^12 and the parse add a few ulps of the value.
      const double bound = 0.5e-12 + 8 * std::numeric_limits<double>::epsilon() * std::abs(x.values[k]);
      ASSERT_LE(std::abs(x.values[k] - y.values[k]), bound) << a.columns[k] << " at " << x.source << " row " << i;
    }
  }
}

/// Runs `program` to a CSV and a binary trace in `dir` and compares them.
void round_trip(const TempDir& dir, const fs::path& program, const std::string& machine,
                const std::function<void(app::RunRequest&)>& tune = {}) {
  std::string err;
  ASSERT_EQ(run(program, machine, dir / "t.csv", sim::TraceFormat::Csv, err, tune), 0) << err;
  ASSERT_EQ(run(program, machine, dir / "t.bin", sim::TraceFormat::Binary, err, tune), 0) << err;
  expect_same_trace(dir / "t.csv", dir / "t.bin");
}

TEST(BinaryTrace, FiveAxisDppInterpolatedReadsAsItsCsv) {
  TempDir dir;
  round_trip(dir, kSource / "programs/10_five_axis_dpp.nc", kBcTrunnion);
}

// N numbers, tags (a change, a repeat of the same name on another line),
// exact-stop kinds, a dwell and a subprogram (a second file name).
TEST(BinaryTrace, TagsNumbersKindsAndSubprogramsReadAsTheCsv) {
  TempDir dir;
  write_file(dir / "O0100.nc", "%\nO0100\nN500 G91 G01 X5. F800.\nG90\nM99\n%\n");
  const fs::path prog = dir / "main.nc";
  write_file(prog,
             "%\nO0001\nG21 G90 G17 G40 G49 G80\nG10 L2 P1 X-300. Y-200. Z-450. B0 C0\nG54\n"
             "N10 G0 X0 Y0 Z50. (TAG START)\nN20 G1 X10. F1000.\n(TAG CORNER)\nN30 G61 G1 Y10. B10.\n"
             "N40 G64 G09 G1 X0 C20.\nG04 P100\nM98 P100 L2 (TAG SUB)\nN50 G1 Y0 (TAG START)\nG2 X20. Y0 R5.\n"
             "M30\n%\n");
  round_trip(dir, prog, kBcTrunnion,
             [&](app::RunRequest& rq) { rq.controller.program_path.push_back(dir.path.string()); });
  const Read b = read(dir / "t.bin");
  bool g61 = false, g09 = false, dwell = false, sub = false, n500 = false;
  for (const sim::TraceRow& r : b.rows) {
    g61 = g61 || r.kind == "G01/G61";
    g09 = g09 || r.kind == "G01/G09";
    dwell = dwell || r.kind == "G04";
    sub = sub || contains(r.source, "O0100.nc:3");
    n500 = n500 || (r.n == 500 && r.tag == "SUB");
  }
  EXPECT_TRUE(g61 && g09 && dwell && sub && n500);
  EXPECT_EQ(b.rows.back().tag, "START");
  EXPECT_EQ(b.rows.back().tag_stretch, 3);
}

TEST(BinaryTrace, EndPointsOfAHybridMachineReadAsTheCsv) {
  TempDir dir;
  round_trip(dir, kSource / "programs/hybrid/exechon_tcp.nc", (kSource / "machines/exechon.yaml").string(),
             [](app::RunRequest& rq) { rq.trace_options.endpoints_only = true; });
}

TEST(BinaryTrace, ServoColumnReadsAsTheCsv) {
  TempDir dir;
  const fs::path prog = dir / "servo.nc";
  write_file(prog,
             "G21 G90 G94 G17 G49 G54 G64\nG10 L2 P1 X0 Y0 Z0 A0 C0\nG0 X-20. Y0 Z-70. A0 C0\n"
             "G1 X20. F1200.\nG1 A5. C10. F2000.\nM30\n");
  round_trip(dir, prog, (kSource / "machines/sencer-ac.yaml").string(), [](app::RunRequest& rq) {
    rq.servo = app::ServoDriveArgs{};
    rq.servo->rotary_friction = 0.082575;  // docs/servo.md's tuned value (no root search here)
  });
  const Read b = read(dir / "t.bin");
  ASSERT_EQ(b.columns.back(), "servo_t_s");
}

// The doubles are the machine's forward kinematics at the row's axes: on
// programs/10 (tool 80 mm, DPP) commanded = FK of the nominal model and
// actual = FK of the true geometry, both shifted by one work origin.
TEST(BinaryTrace, TipsAreTheForwardKinematicsAtTheRowsAxes) {
  TempDir dir;
  const fs::path machine = kSource / "machines/bc-trunnion.yaml";
  std::string err;
  ASSERT_EQ(
      run(kSource / "programs/10_five_axis_dpp.nc", machine.string(), dir / "t.bin", sim::TraceFormat::Binary, err), 0)
      << err;
  const machines::LoadResult m = machines::load(machine);
  ASSERT_TRUE(m.config);
  const Read b = read(dir / "t.bin");
  ASSERT_TRUE(b.ok);
  const int x = static_cast<int>(std::find(b.columns.begin(), b.columns.end(), "X") - b.columns.begin());
  ASSERT_EQ(b.columns[static_cast<size_t>(x) + 3], "B");
  auto joints = [&](const sim::TraceRow& r) {
    kin::Joints q(5);
    for (int i = 0; i < 5; ++i) q(i) = r.values[static_cast<size_t>(x + i)] * (i >= 3 ? std::numbers::pi / 180 : 1.0);
    return q;
  };
  Eigen::Vector3d cmd_origin = Eigen::Vector3d::Zero(), act_origin = Eigen::Vector3d::Zero();
  int checked = 0;
  for (size_t i = 0; i < b.rows.size(); i += 7) {
    const sim::TraceRow& r = b.rows[i];
    const kin::ToolPose c = kin::tool_pose(m.config->nominal, joints(r), 80.0);
    const kin::ToolPose a = kin::tool_pose(m.config->actual, joints(r), 80.0);
    if (i == 0) {
      cmd_origin = c.tip - r.cmd_tip;
      act_origin = a.tip - r.act_tip;
      EXPECT_LT((cmd_origin - act_origin).norm(), 1e-12);
    }
    ASSERT_LT((c.tip - cmd_origin - r.cmd_tip).norm(), 1e-9) << r.source;
    ASSERT_LT((c.axis - r.cmd_axis).norm(), 1e-12) << r.source;
    ASSERT_LT((a.tip - act_origin - r.act_tip).norm(), 1e-9) << r.source;
    ASSERT_LT((a.axis - r.act_axis).norm(), 1e-12) << r.source;
    ++checked;
  }
  EXPECT_GT(checked, 50);
  // The origin is G54 (X-300 Y-200 Z-450 in machine coordinates, docs/trace.md).
  EXPECT_LT((cmd_origin - Eigen::Vector3d(-300, -200, -450)).norm(), 1e-9);
}

// The bytes are the layout docs/trace.md gives, decoded here by hand.
TEST(BinaryTrace, BytesAreTheDocumentedLayout) {
  TempDir dir;
  const fs::path prog = dir / "one.nc";
  write_file(prog, "%\nO0001\nG21 G90 G54 G10 L2 P1 X0 Y0 Z0 B0 C0\nN7 G1 X1.5 F100. (TAG T)\nM30\n%\n");
  std::string err;
  ASSERT_EQ(run(prog, kBcTrunnion, dir / "t.bin", sim::TraceFormat::Binary, err,
                [](app::RunRequest& rq) { rq.trace_options.endpoints_only = true; }),
            0)
      << err;
  const std::string s = test::read_file(dir / "t.bin");
  size_t at = 0;
  auto u32 = [&] {
    uint32_t v;
    std::memcpy(&v, s.data() + at, 4);
    at += 4;
    return v;
  };
  auto i64 = [&] {
    int64_t v;
    std::memcpy(&v, s.data() + at, 8);
    at += 8;
    return v;
  };
  auto f64 = [&] {
    double v;
    std::memcpy(&v, s.data() + at, 8);
    at += 8;
    return v;
  };
  auto text = [&](size_t n) {
    std::string t = s.substr(at, n);
    at += n;
    return t;
  };
  ASSERT_EQ(text(8), "PIVOTBIN");
  EXPECT_EQ(u32(), 1u);
  const std::string header = text(u32());
  EXPECT_TRUE(header.starts_with("# pivot trace v1; program "));
  EXPECT_TRUE(header.ends_with(
      "\nsample,source,n,kind,time_s,X,Y,Z,B,C,cmd_x,cmd_y,cmd_z,cmd_i,cmd_j,cmd_k,act_x,act_y,act_z,act_i,act_j,"
      "act_k,motion\n"));
  std::vector<std::string> strings;
  int tags = 0, rows = 0;
  while (at < s.size()) {
    const auto type = static_cast<uint8_t>(s[at++]);
    if (type == 1) {
      EXPECT_EQ(u32(), strings.size());
      strings.push_back(text(u32()));
    } else if (type == 2) {
      EXPECT_EQ(u32(), 4u);  // the line of the TAG
      EXPECT_EQ(strings.at(u32()), "T");
      ++tags;
    } else {
      ASSERT_EQ(type, 3) << "byte " << at - 1;
      EXPECT_EQ(i64(), rows);  // sample
      EXPECT_EQ(strings.at(u32()), prog.string());
      EXPECT_EQ(u32(), 4u);  // line
      EXPECT_EQ(i64(), 7);   // N7
      EXPECT_EQ(strings.at(u32()), "G01");
      EXPECT_GT(f64(), 0.0);  // time_s
      EXPECT_EQ(f64(), 1.5);  // X (G54 is the machine zero)
      at += 4 * 8 + 12 * 8;   // Y Z B C, the tip and axis components
      EXPECT_EQ(i64(), 0);    // motion
      ++rows;
    }
  }
  EXPECT_EQ(at, s.size());
  EXPECT_EQ(tags, 1);
  EXPECT_EQ(rows, 1);
}

// A small binary trace: three motions, a tag, two kinds, an N number.
std::string small_trace(const TempDir& dir) {
  const fs::path prog = dir / "small.nc";
  write_file(prog,
             "%\nO0001\nG21 G90 G54 G10 L2 P1 X0 Y0 Z0 B0 C0\nG0 X5.\nN7 G1 X1.5 F100. (TAG T)\nG1 Y2. B5.\nM30\n%\n");
  std::string err;
  EXPECT_EQ(run(prog, kBcTrunnion, dir / "small.bin", sim::TraceFormat::Binary, err,
                [](app::RunRequest& rq) { rq.trace_options.endpoints_only = true; }),
            0)
      << err;
  return test::read_file(dir / "small.bin");
}

// Cut at every byte: a clean diagnostic (file and byte offset), or a clean
// end at a record boundary with the rows before it; never a crash.
TEST(BinaryTrace, TruncatedAtEveryByteIsACleanErrorOrACleanEnd) {
  TempDir dir;
  const std::string full = small_trace(dir);
  ASSERT_GT(full.size(), 16u);
  const Read whole = read(dir / "small.bin");
  ASSERT_TRUE(whole.ok);
  ASSERT_EQ(whole.rows.size(), 3u);
  uint32_t header = 0;
  std::memcpy(&header, full.data() + 12, 4);
  const fs::path cut = dir / "cut.bin";
  int clean_ends = 0;
  for (size_t n = 0; n < full.size(); ++n) {
    write_file(cut, full.substr(0, n));
    const Read r = read(cut);
    if (r.ok) {
      // only at a record boundary after the header: the rows are a prefix
      ASSERT_GE(n, 16 + header) << n;
      ASSERT_LT(r.rows.size(), whole.rows.size());
      for (size_t i = 0; i < r.rows.size(); ++i) ASSERT_EQ(r.rows[i].source, whole.rows[i].source);
      ++clean_ends;
      continue;
    }
    ASSERT_FALSE(r.diags.empty()) << n;
    const std::string msg = format(r.diags[0]);
    ASSERT_TRUE(contains(msg, cut.string())) << msg;
    if (n >= 8) {
      ASSERT_TRUE(contains(msg, "byte offset")) << n << ": " << msg;
    }
  }
  // The boundaries: the header's end and each record's end but the last
  // (strings: file, G00, G01, T; the tag; three rows).
  EXPECT_EQ(clean_ends, 8);
}

/// What reading `bytes` gives: the first diagnostic, or "" when it reads to its end.
std::string first_error(const TempDir& dir, const std::string& bytes) {
  write_file(dir / "bad.bin", bytes);
  const Read r = read(dir / "bad.bin");
  return r.ok ? "" : (r.diags.empty() ? "no diagnostic" : format(r.diags[0]));
}

std::string with_u32(std::string s, size_t at, uint32_t v) {
  std::memcpy(s.data() + at, &v, 4);
  return s;
}

TEST(BinaryTrace, CorruptLengthsIdsAndTypesAreCleanErrors) {
  TempDir dir;
  const std::string full = small_trace(dir);
  ASSERT_GT(full.size(), 16u);
  uint32_t header = 0;
  std::memcpy(&header, full.data() + 12, 4);
  const size_t first = 16 + header;  // the first record: the file name's string entry
  ASSERT_LT(first + binary_trace_row_bytes(), full.size());
  ASSERT_EQ(full[first], 1);
  EXPECT_TRUE(contains(first_error(dir, with_u32(full, 8, 2)), "version 2"));
  EXPECT_TRUE(contains(first_error(dir, with_u32(full, 12, 0xfffffff0u)), "bad.bin:12: error:"));
  EXPECT_TRUE(contains(first_error(dir, with_u32(full, 12, header - 1)), "bad.bin:16: error:"));
  EXPECT_TRUE(contains(first_error(dir, with_u32(full, first + 1, 1)), "string id 1, expected 0"));
  EXPECT_TRUE(contains(first_error(dir, with_u32(full, first + 5, 0x7fffffffu)), "beyond the file"));
  std::string type = full;
  type[first] = 9;
  EXPECT_TRUE(contains(first_error(dir, type), "bad.bin:" + std::to_string(first) + ": error:"));
  EXPECT_TRUE(contains(first_error(dir, type), "unknown record type 9"));
  // A row that names a string not defined before it: the last row's file id.
  const size_t last_row = full.size() - binary_trace_row_bytes();
  ASSERT_EQ(full[last_row], 3);
  EXPECT_TRUE(contains(first_error(dir, with_u32(full, last_row + 9, 40)), "string id 40"));
  // A sample number beyond 2^53: no double holds it, and its cast to long overflowed.
  std::string big = full;
  const int64_t huge = INT64_MAX;
  std::memcpy(big.data() + last_row + 1, &huge, sizeof huge);
  EXPECT_TRUE(contains(first_error(dir, big), "column sample is beyond 2^53")) << first_error(dir, big);
  // Every byte set to each of a few values: an error or a read, never a crash.
  for (size_t k = 0; k < full.size(); ++k)
    for (const char v : {'\0', '\x01', '\x7f', '\xff'}) {
      std::string s = full;
      s[k] = v;
      const std::string e = first_error(dir, s);
      ASSERT_NE(e, "no diagnostic") << k;
    }
}

// pivot diff reads any mix of CSV and binary; the CLI's refusals.
TEST(BinaryTrace, DiffReadsAnyMixAndTheCliRefusesWhatItCannot) {
  TempDir dir;
  const std::string run_args = "run programs/10_five_axis_dpp.nc --machine machines/bc-trunnion.yaml -q --trace ";
  const std::string csv = test::quote((dir / "a.csv").string()), bin = test::quote((dir / "b.bin").string());
  ASSERT_EQ(test::run_pivot(run_args + csv).code, 0);
  const test::SpawnResult b = test::run_pivot(run_args + bin + " --trace-format binary");
  ASSERT_EQ(b.code, 0) << b;
  ASSERT_EQ(test::read_file(dir / "b.bin").substr(0, 8), "PIVOTBIN");
  for (const std::string& pair : {csv + " " + bin, bin + " " + bin, bin + " " + csv}) {
    const test::SpawnResult d = test::run_pivot("diff " + pair);
    EXPECT_EQ(d.code, 0) << d;
  }
  const test::SpawnResult no_trace = test::run_pivot("run programs/10_five_axis_dpp.nc --trace-format binary -q");
  EXPECT_EQ(no_trace.code, 2) << no_trace;
  const test::SpawnResult bad = test::run_pivot(run_args + bin + " --trace-format arrow");
  EXPECT_EQ(bad.code, 2) << bad;
}

// --max-trace-mb stops a binary trace as it stops a CSV: PV0017, no file.
TEST(BinaryTrace, SizeLimitIsPv0017) {
  TempDir dir;
  const fs::path prog = dir / "runaway.nc";
  write_file(prog,
             "%\nO0001\nG21 G90 G54 G10 L2 P1 X0 Y0 Z0 B0 C0\n#1 = 0\nWHILE [#1 LT 20000] DO1\nG1 X100. F5000.\n"
             "G1 X0\n#1 = #1 + 1\nEND1\nM30\n%\n");
  std::string err;
  EXPECT_EQ(run(prog, kBcTrunnion, dir / "r.bin", sim::TraceFormat::Binary, err,
                [](app::RunRequest& rq) { rq.trace_options.max_bytes = 3'000'000; }),
            1);
  EXPECT_TRUE(contains(err, "PV0017")) << err;
  EXPECT_FALSE(fs::exists(dir / "r.bin"));
}

// A trace that only its last rows (flushed after the last block) take past
// the limit is refused too, never committed short: CSV and binary, serial
// and hybrid (programs/10's CSV is 733,884 bytes, exechon_tcp's 197,420).
TEST(BinaryTrace, ALimitReachedByTheLastRowsIsPv0017) {
  TempDir dir;
  struct Case {
    fs::path program;
    std::string machine;
    int64_t limit;
  };
  const Case cases[] = {
      {kSource / "programs/10_five_axis_dpp.nc", kBcTrunnion, 300'000},
      {kSource / "programs/hybrid/exechon_tcp.nc", (kSource / "machines/exechon.yaml").string(), 60'000}};
  for (const Case& c : cases)
    for (const sim::TraceFormat f : {sim::TraceFormat::Csv, sim::TraceFormat::Binary}) {
      const fs::path trace = dir / "limited";
      fs::remove(trace);  // the last case's complete trace
      std::string err;
      EXPECT_EQ(run(c.program, c.machine, trace, f, err,
                    [&](app::RunRequest& rq) {
                      rq.trace_options.decimals = 4;
                      rq.trace_options.max_bytes = c.limit;
                    }),
                1)
          << c.program;
      EXPECT_TRUE(contains(err, "PV0017")) << err;
      EXPECT_FALSE(fs::exists(trace)) << c.program;
      EXPECT_EQ(run(c.program, c.machine, trace, f, err,
                    [&](app::RunRequest& rq) { rq.trace_options.max_bytes = 10 * c.limit; }),
                0)
          << err;
    }
}

}  // namespace
}  // namespace pivot

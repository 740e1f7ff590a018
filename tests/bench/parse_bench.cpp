// Micro-benchmark of the block parser (interp::parse_block) on the shared
// CAM-like five-axis program held in memory.
//
// The program comes from $PIVOT_BENCH_PROGRAM (an .ngc file) if set, else it
// is generated with `python3 <shared>/bench/gen_program.py --blocks 100000
// --seed 1` (PIVOT_BENCH_BLOCKS overrides the count). Items are lines, bytes
// are line bytes without the terminator.
//
//   build/tests/bench/pivot_bench --benchmark_min_time=2

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "pivot/interp/block.hpp"

namespace {

#ifndef PIVOT_SHARED_DIR
#define PIVOT_SHARED_DIR "../shared"
#endif

struct Program {
  std::string text;
  std::vector<std::string_view> lines;
  size_t line_bytes = 0;
  std::string error;
};

std::string read_command(const std::string& cmd, bool& ok) {
  std::string out;
  ok = false;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[1 << 16];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  ok = pclose(p) == 0;
  return out;
}

const Program& program() {
  static const Program prog = [] {
    Program p;
    if (const char* path = std::getenv("PIVOT_BENCH_PROGRAM")) {
      std::ifstream f(path, std::ios::binary);
      std::ostringstream ss;
      ss << f.rdbuf();
      if (!f) p.error = std::string("cannot read PIVOT_BENCH_PROGRAM=") + path;
      p.text = ss.str();
    } else {
      const char* blocks = std::getenv("PIVOT_BENCH_BLOCKS");
      std::string cmd = std::string("python3 '") + PIVOT_SHARED_DIR + "/bench/gen_program.py' --seed 1 --blocks " +
                        (blocks ? blocks : "100000") + " 2>/dev/null";
      bool ok = false;
      p.text = read_command(cmd, ok);
      if (!ok || p.text.empty()) p.error = "generator failed: " + cmd;
    }
    std::string_view t = p.text;
    size_t pos = 0;
    while (pos < t.size()) {
      size_t nl = t.find('\n', pos);
      if (nl == std::string_view::npos) nl = t.size();
      p.lines.push_back(t.substr(pos, nl - pos));
      p.line_bytes += nl - pos;
      pos = nl + 1;
    }
    if (p.error.empty() && p.lines.empty()) p.error = "empty program";
    return p;
  }();
  return prog;
}

// One iteration = one line of the program, cycling through it; the Block and
// diagnostics vector are reused as on the streaming path.
void BM_parse_block(benchmark::State& state) {
  const Program& p = program();
  if (!p.error.empty()) {
    state.SkipWithError(p.error.c_str());
    return;
  }
  const std::string file = "bench.ngc";
  pivot::interp::Block block;
  std::vector<pivot::Diagnostic> diags;
  size_t i = 0, bytes = 0, failed = 0;
  const size_t n = p.lines.size();
  for (auto _ : state) {
    std::string_view line = p.lines[i];
    bool ok = pivot::interp::parse_block(line, static_cast<int>(i + 1), file, block, diags);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(block.words.data());
    failed += !ok;
    bytes += line.size();
    if (++i == n) i = 0;
  }
  if (failed) state.SkipWithError("parse_block reported errors on the benchmark program");
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetBytesProcessed(static_cast<int64_t>(bytes));
  state.counters["lines"] = static_cast<double>(n);
}
BENCHMARK(BM_parse_block);

// The dominant line shape of the program: a five-axis G1 with six words.
void BM_parse_block_g1_5axis(benchmark::State& state) {
  const std::string file = "bench.ngc";
  const std::string_view line = "G1 X-132.4871 Y-140.0935 Z21.6183 B17.2296 C-84.2811 F2400.0000";
  pivot::interp::Block block;
  std::vector<pivot::Diagnostic> diags;
  for (auto _ : state) {
    bool ok = pivot::interp::parse_block(line, 1, file, block, diags);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(block.words.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * line.size()));
}
BENCHMARK(BM_parse_block_g1_5axis);

}  // namespace

BENCHMARK_MAIN();

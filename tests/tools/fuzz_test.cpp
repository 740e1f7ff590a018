// Deterministic mutation fuzzing of the parser and the controller.
//
// Every program in programs/ and every case of the bad corpus is mutated
// (bit flips, inserted NC characters, truncation, duplicated and deleted
// lines) and run the way `pivot run` runs it. Each run happens in a forked
// child so that a crash or a hang is caught, reported and saved instead of
// taking the test binary down: the contract is that every input ends in
// exit code 0 or 1 within the time limit, never a signal, an exception or a
// hang. An input that breaks it is written to tests/fuzz_regressions/ (and
// the test fails); every file kept there is replayed by this test too.
//
// The seed is printed; PIVOT_FUZZ_SEED=<n> and PIVOT_FUZZ_RUNS=<n> change
// the seed and the number of mutated runs.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pivot/app/check.hpp"
#include "pivot/app/run.hpp"
#include "pivot/interp/block.hpp"
#include "pivot/interp/controller.hpp"

namespace fs = std::filesystem;

namespace {

const bool kInSourceDir = [] {
  if (::chdir(PIVOT_SOURCE_DIR) != 0) std::abort();
  return true;
}();

constexpr const char* kRegressionDir = "tests/fuzz_regressions";
constexpr uint64_t kDefaultSeed = 20240611;
constexpr long kDefaultRuns = 2000;
constexpr long kLoopLimit = 20000;
constexpr double kRunTimeoutS = 5.0;   // per input; typical runs take about a millisecond
constexpr double kTotalBudgetS = 60.0; // the whole mutation loop (Release, 2 cores)
constexpr char kAlphabet[] = "GXYZIJKRF#[]()=-.0123456789/;%OPNLMHDWHILEDOENDGOTOIF ";

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct TempDir {
  fs::path path;
  TempDir() {
    // tmpfs when there is one: every run fsyncs its offsets, trace and state.
    std::error_code ec;
    fs::path base = fs::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0 ? fs::path("/dev/shm")
                                                                                         : fs::temp_directory_path();
    std::string templ = (base / "pivot-fuzz-XXXXXX").string();
    if (::mkdtemp(templ.data()) == nullptr) std::abort();
    path = templ;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  void clear() const {
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(path, ec)) fs::remove_all(e.path(), ec);
  }
};

struct Seed {
  std::string path;
  std::string text;
  std::string machine;
};

std::string machine_of(const std::string& path) {
  std::string m = pivot::interp::Controller::machine_hint(path);
  return m.empty() ? "mill-3axis" : m;
}

std::vector<std::string> nc_files(const fs::path& dir, bool any_extension) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    std::string name = e.path().filename().string();
    if (!e.is_regular_file() || name.empty() || name[0] == '_' || name[0] == '.' || name == "README.md") continue;
    if (!any_extension && e.path().extension() != ".nc") continue;
    out.push_back((dir / name).string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Seed> corpus() {
  std::vector<Seed> seeds;
  for (const char* dir : {"programs", "tests/golden/bad"})
    for (const std::string& p : nc_files(dir, false)) seeds.push_back({p, read_file(p), machine_of(p)});
  return seeds;
}

// ---- mutations ---------------------------------------------------------

class Mutator {
 public:
  explicit Mutator(uint64_t seed) : rng_(seed) {}
  uint64_t below(uint64_t n) { return n == 0 ? 0 : rng_() % n; }

  /// Applies 1..4 mutations; `log` names them (for the failure report).
  std::string mutate(std::string s, std::string& log) {
    int count = 1 + static_cast<int>(below(4));
    for (int k = 0; k < count; ++k) {
      uint64_t op = below(100);
      if (op < 30) flip(s, log);
      else if (op < 65) insert(s, log);
      else if (op < 85) duplicate_line(s, log);
      else if (op < 92) delete_line(s, log);
      else truncate(s, log);
    }
    return s;
  }

 private:
  void flip(std::string& s, std::string& log) {
    if (s.empty()) return;
    size_t at = below(s.size());
    s[at] = static_cast<char>(s[at] ^ (1 << below(8)));
    log += " flip@" + std::to_string(at);
  }
  void insert(std::string& s, std::string& log) {
    size_t at = below(s.size() + 1);
    size_t n = 1 + below(8);
    std::string ins;
    for (size_t k = 0; k < n; ++k) ins += kAlphabet[below(sizeof kAlphabet - 1)];
    s.insert(at, ins);
    log += " insert@" + std::to_string(at) + "\"" + ins + "\"";
  }
  // [begin, end) of the line containing `at`, end including its '\n'.
  static std::pair<size_t, size_t> line_at(const std::string& s, size_t at) {
    size_t b = s.rfind('\n', at == 0 ? 0 : at - 1);
    b = (b == std::string::npos || at == 0) ? 0 : b + 1;
    size_t e = s.find('\n', at);
    e = e == std::string::npos ? s.size() : e + 1;
    return {b, e};
  }
  void duplicate_line(std::string& s, std::string& log) {
    if (s.empty()) return;
    auto [b, e] = line_at(s, below(s.size()));
    std::string line = s.substr(b, e - b);
    if (line.empty() || line.back() != '\n') line += '\n';
    auto [to, unused] = line_at(s, below(s.size()));
    (void)unused;
    s.insert(to, line);
    log += " dup-line@" + std::to_string(b) + "->" + std::to_string(to);
  }
  void delete_line(std::string& s, std::string& log) {
    if (s.empty()) return;
    auto [b, e] = line_at(s, below(s.size()));
    s.erase(b, e - b);
    log += " del-line@" + std::to_string(b);
  }
  void truncate(std::string& s, std::string& log) {
    size_t n = below(s.size() + 1);
    s.resize(n);
    log += " truncate@" + std::to_string(n);
  }

  std::mt19937_64 rng_;
};

// ---- one isolated run -----------------------------------------------------

enum class Verdict { Ok, Crashed, Hung, BadExit };

struct RunResult {
  Verdict verdict = Verdict::Ok;
  int detail = 0;  // exit code or signal
  double seconds = 0;
};

const char* name_of(Verdict v) {
  switch (v) {
    case Verdict::Ok: return "ok";
    case Verdict::Crashed: return "crashed (signal)";
    case Verdict::Hung: return "hung";
    case Verdict::BadExit: return "exit code not 0/1 (or an exception)";
  }
  return "?";
}

/// Parses, checks and runs `program` (written in `dir`) in a child process,
/// with a trace, a state file and an offsets file, as `pivot run` would.
RunResult run_isolated(const fs::path& program, const std::string& machine, const TempDir& dir, bool sampled) {
  auto t0 = std::chrono::steady_clock::now();
  std::fflush(nullptr);
  pid_t pid = ::fork();
  if (pid < 0) return {Verdict::BadExit, -1, 0};
  if (pid == 0) {
    int code = 70;
    try {
      std::string text = read_file(program);
      pivot::interp::ParseResult pr = pivot::interp::parse(text, program.string());
      (void)pr;
      pivot::app::CheckResult cr;
      std::vector<pivot::Diagnostic> cd;
      (void)pivot::app::check_program(program.string(), 1000, cr, cd);
      pivot::app::RunRequest rq;
      rq.program = program;
      rq.machine = machine;
      rq.offsets = dir.path / "offsets.txt";
      rq.trace = dir.path / "trace.csv";
      rq.state_json = dir.path / "state.json";
      rq.trace_options.endpoints_only = !sampled;
      rq.trace_options.step_mm = 5.0;
      rq.trace_options.step_deg = 5.0;
      rq.controller.max_loop_iterations = kLoopLimit;
      rq.quiet = true;
      std::ostringstream out, err;
      code = pivot::app::run_program(rq, out, err);
    } catch (...) {
      code = 71;
    }
    ::_exit(code);
  }
  RunResult r;
  int status = 0;
  long sleep_ns = 20'000;
  for (;;) {
    pid_t w = ::waitpid(pid, &status, WNOHANG);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (w == pid) break;
    if (r.seconds > kRunTimeoutS) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      r.verdict = Verdict::Hung;
      return r;
    }
    timespec ts{0, sleep_ns};
    ::nanosleep(&ts, nullptr);
    sleep_ns = std::min(sleep_ns * 2, 5'000'000L);
  }
  if (WIFSIGNALED(status)) {
    r.verdict = Verdict::Crashed;
    r.detail = WTERMSIG(status);
  } else if (WIFEXITED(status) && WEXITSTATUS(status) != 0 && WEXITSTATUS(status) != 1) {
    r.verdict = Verdict::BadExit;
    r.detail = WEXITSTATUS(status);
  }
  return r;
}

fs::path save_regression(const std::string& text, uint64_t seed, long run, Verdict v) {
  fs::create_directories(kRegressionDir);
  fs::path p = fs::path(kRegressionDir) /
               ((v == Verdict::Hung ? "hang-" : "crash-") + std::to_string(seed) + "-" + std::to_string(run) + ".nc");
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

uint64_t env_number(const char* name, uint64_t fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  return std::strtoull(v, nullptr, 10);
}

TEST(fuzz, MutatedProgramsEndInExitCode0Or1) {
  const uint64_t seed = env_number("PIVOT_FUZZ_SEED", kDefaultSeed);
  const long runs = static_cast<long>(env_number("PIVOT_FUZZ_RUNS", kDefaultRuns));
  std::printf("fuzz seed %llu, %ld runs (PIVOT_FUZZ_SEED / PIVOT_FUZZ_RUNS change them)\n",
              static_cast<unsigned long long>(seed), runs);
  RecordProperty("seed", std::to_string(seed));

  std::vector<Seed> seeds = corpus();
  ASSERT_GE(seeds.size(), 20u) << "programs/ and tests/golden/bad/ should hold the corpus";
  Mutator mut(seed);
  TempDir dir;
  auto t0 = std::chrono::steady_clock::now();
  long failures = 0;
  double slowest = 0;
  std::string slowest_log;
  for (long i = 0; i < runs; ++i) {
    const Seed& s = seeds[static_cast<size_t>(i) % seeds.size()];
    std::string log;
    std::string text = mut.mutate(s.text, log);
    dir.clear();
    fs::path program = dir.path / "fuzz.nc";
    std::ofstream(program, std::ios::binary) << text;
    RunResult r = run_isolated(program, s.machine, dir, i % 4 == 0);
    if (r.seconds > slowest) {
      slowest = r.seconds;
      slowest_log = s.path + log;
    }
    if (r.verdict == Verdict::Ok) continue;
    ++failures;
    fs::path saved = save_regression(text, seed, i, r.verdict);
    ADD_FAILURE() << "run " << i << " (seed " << seed << "): " << name_of(r.verdict) << " " << r.detail
                  << " after " << r.seconds << " s\n  from " << s.path << " mutated by" << log
                  << "\n  saved as " << saved.string();
    if (failures >= 10) break;
  }
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("fuzz: %ld runs in %.1f s, %ld failures; slowest %.3f s (%s)\n", runs, total, failures, slowest,
              slowest_log.c_str());
  EXPECT_LT(total, kTotalBudgetS);
}

TEST(fuzz, RegressionsReplay) {
  std::vector<std::string> files = nc_files(kRegressionDir, true);
  std::printf("replaying %zu inputs from %s\n", files.size(), kRegressionDir);
  TempDir dir;
  for (const std::string& f : files) {
    dir.clear();
    // Run a copy so that outputs and M98 look-ups stay in the scratch folder.
    fs::path program = dir.path / fs::path(f).filename();
    fs::copy_file(f, program);
    RunResult r = run_isolated(program, machine_of(f), dir, true);
    EXPECT_EQ(r.verdict, Verdict::Ok) << f << ": " << name_of(r.verdict) << " " << r.detail << " after "
                                      << r.seconds << " s";
  }
}

TEST(fuzz, MutatorIsDeterministic) {
  Mutator a(7), b(7);
  std::string la, lb;
  const std::string text = "G21 G90\nG0 X1. Y2.\nM30\n";
  for (int k = 0; k < 50; ++k) EXPECT_EQ(a.mutate(text, la), b.mutate(text, lb));
  EXPECT_EQ(la, lb);
}

}  // namespace

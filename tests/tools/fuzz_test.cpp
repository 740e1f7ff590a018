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
// The seed is printed; PIVOT_FUZZ_SEED=<n>, PIVOT_FUZZ_RUNS=<n> and
// PIVOT_FUZZ_MUTATIONS=<n> change the seed, the number of mutated runs and
// the largest number of mutations per input (default 4) for longer local
// campaigns; the time budget applies to the default run count only.

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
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
#include "../support/support.hpp"

namespace fs = std::filesystem;

namespace {

using pivot::test::read_file;
using pivot::test::TempDir;

const bool kInSourceDir = [] {
  if (::chdir(PIVOT_SOURCE_DIR) != 0) std::abort();
  return true;
}();

constexpr const char* kRegressionDir = "tests/fuzz_regressions";
constexpr uint64_t kDefaultSeed = 20240611;
constexpr long kDefaultRuns = 2000;
constexpr long kLoopLimit = 20000;
constexpr double kRunTimeoutS = 5.0;    // per input; typical runs take about a millisecond
constexpr double kTotalBudgetS = 60.0;  // the whole mutation loop (Release, 2 cores)
constexpr char kAlphabet[] = "GXYZIJKRF#[]()=-.0123456789/;%OPNLMHDWHILEDOENDGOTOIF ";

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
  explicit Mutator(uint64_t seed, int max_mutations = 4) : rng_(seed), max_(max_mutations < 1 ? 1 : max_mutations) {}
  uint64_t below(uint64_t n) { return n == 0 ? 0 : rng_() % n; }

  /// Applies 1..max mutations; `log` names them (for the failure report).
  std::string mutate(std::string s, std::string& log) {
    int count = 1 + static_cast<int>(below(static_cast<uint64_t>(max_)));
    for (int k = 0; k < count; ++k) {
      uint64_t op = below(100);
      if (op < 30)
        flip(s, log);
      else if (op < 65)
        insert(s, log);
      else if (op < 85)
        duplicate_line(s, log);
      else if (op < 92)
        delete_line(s, log);
      else
        truncate(s, log);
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
  int max_;
};

// ---- isolated runs ---------------------------------------------------------
//
// Inputs run in forked children, a batch per child (forking per input costs
// more than most runs), each child reporting one status byte per finished
// input through a pipe. A child that dies or stops reporting marks the input
// it was on; the next child continues after it. A failure is re-run alone in
// a fresh child before it is reported, so that a crash caused by an earlier
// input of the batch is not pinned on an innocent one.

enum class Verdict { Ok, Crashed, Hung, BadExit };

struct Job {
  std::string text;
  std::string machine;
  std::string file_name = "fuzz.nc";
  bool sampled = false;                                           // interpolated trace (else end points only)
  enum class Inject { None, Abort, Hang } inject = Inject::None;  // tests of the harness itself
};

struct RunResult {
  Verdict verdict = Verdict::Ok;
  int detail = 0;  // exit code or signal
};

const char* name_of(Verdict v) {
  switch (v) {
    case Verdict::Ok:
      return "ok";
    case Verdict::Crashed:
      return "crashed with signal";
    case Verdict::Hung:
      return "hung (killed after the time limit)";
    case Verdict::BadExit:
      return "ended with exit code";
  }
  return "?";
}

constexpr size_t kBatch = 50;

/// Parses, checks and runs `job` (written into `dir`) with a trace, a state
/// file and an offsets file, as `pivot run` would. Returns the exit code.
int run_one(const Job& job, const TempDir& dir) {
  if (job.inject == Job::Inject::Abort) std::abort();
  if (job.inject == Job::Inject::Hang)
    for (;;) ::pause();
  try {
    dir.clear();
    fs::path program = dir.path / job.file_name;
    std::ofstream(program, std::ios::binary) << job.text;
    pivot::interp::ParseResult pr = pivot::interp::parse(job.text, program.string());
    (void)pr;
    pivot::app::CheckResult cr;
    std::vector<pivot::Diagnostic> cd;
    (void)pivot::app::check_program(program.string(), 1000, cr, cd);
    pivot::app::RunRequest rq;
    rq.program = program;
    rq.machine = job.machine;
    rq.offsets = dir.path / "offsets.txt";
    rq.trace = dir.path / "trace.csv";
    rq.state_json = dir.path / "state.json";
    rq.trace_options.endpoints_only = !job.sampled;
    rq.trace_options.step_mm = 5.0;
    rq.trace_options.step_deg = 5.0;
    rq.controller.max_loop_iterations = kLoopLimit;
    rq.quiet = true;
    std::ostringstream out, err;
    return pivot::app::run_program(rq, out, err);
  } catch (...) {
    return 71;  // an exception escaped a public function
  }
}

/// Runs jobs [first, last) in one child; returns how many finished (their
/// results appended to `results`) and, if the child failed on the next one,
/// that failure.
size_t run_batch(const std::vector<Job>& jobs, size_t first, size_t last, std::vector<RunResult>& results,
                 RunResult& failure, double timeout_s) {
  int fds[2];
  if (::pipe(fds) != 0) std::abort();
  TempDir dir("pivot-fuzz",
              true);  // tmpfs: every run fsyncs its files; the parent's: removed even when the child is killed
  std::fflush(nullptr);
  pid_t pid = ::fork();
  if (pid < 0) std::abort();
  if (pid == 0) {
    ::close(fds[0]);
    for (size_t k = first; k < last; ++k) {
      unsigned char code = static_cast<unsigned char>(run_one(jobs[k], dir));
      if (::write(fds[1], &code, 1) != 1) ::_exit(99);
    }
    ::_exit(0);  // no destructors: `dir` belongs to the parent
  }
  ::close(fds[1]);
  size_t done = 0;
  failure = RunResult{};
  for (size_t k = first; k < last; ++k) {
    pollfd pfd{fds[0], POLLIN, 0};
    int ready = ::poll(&pfd, 1, static_cast<int>(timeout_s * 1000));
    unsigned char code = 0;
    ssize_t n = ready > 0 ? ::read(fds[0], &code, 1) : 0;
    if (ready == 0) {  // no answer in time: hung
      ::kill(pid, SIGKILL);
      failure = {Verdict::Hung, 0};
      break;
    }
    if (n != 1) {  // the child died on job k
      failure = {Verdict::Crashed, 0};
      break;
    }
    results.push_back(code <= 1 ? RunResult{} : RunResult{Verdict::BadExit, code});
    ++done;
  }
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (failure.verdict == Verdict::Crashed) {
    if (WIFSIGNALED(status))
      failure.detail = WTERMSIG(status);
    else
      failure = {Verdict::BadExit, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
  }
  return done;
}

std::vector<RunResult> run_jobs(const std::vector<Job>& jobs, double timeout_s = kRunTimeoutS) {
  std::vector<RunResult> results;
  results.reserve(jobs.size());
  size_t next = 0;
  while (next < jobs.size()) {
    RunResult failure;
    size_t last = std::min(jobs.size(), next + kBatch);
    next += run_batch(jobs, next, last, results, failure, timeout_s);
    if (next == last) continue;
    // Job `next` failed: confirm alone (a batch of one).
    std::vector<RunResult> alone;
    RunResult again;
    if (run_batch(jobs, next, next + 1, alone, again, timeout_s) == 1)
      failure = alone[0];
    else
      failure = again;
    results.push_back(failure);
    ++next;
  }
  return results;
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
  Mutator mut(seed, static_cast<int>(env_number("PIVOT_FUZZ_MUTATIONS", 4)));
  std::vector<Job> jobs;
  std::vector<std::string> logs;
  for (long i = 0; i < runs; ++i) {
    const Seed& s = seeds[static_cast<size_t>(i) % seeds.size()];
    std::string log;
    Job j;
    j.text = mut.mutate(s.text, log);
    j.machine = s.machine;
    j.sampled = i % 4 == 0;
    jobs.push_back(std::move(j));
    logs.push_back(s.path + " mutated by" + log);
  }
  auto t0 = std::chrono::steady_clock::now();
  std::vector<RunResult> results = run_jobs(jobs);
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(results.size(), jobs.size());
  long failures = 0;
  for (size_t i = 0; i < results.size(); ++i) {
    if (results[i].verdict == Verdict::Ok) continue;
    fs::path saved = save_regression(jobs[i].text, seed, static_cast<long>(i), results[i].verdict);
    ADD_FAILURE() << "run " << i << " (seed " << seed << "): " << name_of(results[i].verdict) << " "
                  << results[i].detail << "\n  from " << logs[i] << "\n  saved as " << saved.string();
    if (++failures >= 20) break;
  }
  std::printf("fuzz: %ld runs in %.1f s, %ld failures\n", runs, total, failures);
  if (runs <= kDefaultRuns) {
    EXPECT_LT(total, kTotalBudgetS);
  }
}

TEST(fuzz, RegressionsReplay) {
  std::vector<std::string> files = nc_files(kRegressionDir, true);
  std::printf("replaying %zu inputs from %s\n", files.size(), kRegressionDir);
  std::vector<Job> jobs;
  for (const std::string& f : files) {
    Job j;
    j.text = read_file(f);
    j.machine = machine_of(f);
    j.file_name = fs::path(f).filename().string();
    j.sampled = true;
    jobs.push_back(std::move(j));
  }
  std::vector<RunResult> results = run_jobs(jobs);
  ASSERT_EQ(results.size(), files.size());
  for (size_t i = 0; i < files.size(); ++i)
    EXPECT_EQ(results[i].verdict, Verdict::Ok)
        << files[i] << ": " << name_of(results[i].verdict) << " " << results[i].detail;
}

// The harness itself must see a crash, a hang and a bad exit code, pin each
// on its own input, and go on with the next one.
TEST(fuzz, HarnessSeesCrashesHangsAndBadExits) {
  Job ok;
  ok.text = "G21\nG0 X1.\nM30\n";
  ok.machine = "mill-3axis";
  std::vector<Job> jobs(6, ok);
  jobs[1].inject = Job::Inject::Abort;
  jobs[3].machine = "no-such-machine";  // run_program answers 2 (usage)
  jobs[4].inject = Job::Inject::Hang;
  std::vector<RunResult> r = run_jobs(jobs, 0.5);
  ASSERT_EQ(r.size(), jobs.size());
  EXPECT_EQ(r[0].verdict, Verdict::Ok);
  EXPECT_EQ(r[1].verdict, Verdict::Crashed);
  EXPECT_EQ(r[1].detail, SIGABRT);
  EXPECT_EQ(r[2].verdict, Verdict::Ok);
  EXPECT_EQ(r[3].verdict, Verdict::BadExit);
  EXPECT_EQ(r[3].detail, 2);
  EXPECT_EQ(r[4].verdict, Verdict::Hung);
  EXPECT_EQ(r[5].verdict, Verdict::Ok);
}

TEST(fuzz, MutatorIsDeterministic) {
  Mutator a(7), b(7);
  std::string la, lb;
  const std::string text = "G21 G90\nG0 X1. Y2.\nM30\n";
  for (int k = 0; k < 50; ++k) EXPECT_EQ(a.mutate(text, la), b.mutate(text, lb));
  EXPECT_EQ(la, lb);
}

}  // namespace

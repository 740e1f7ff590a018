// `pivot regress MANIFEST [--jobs N] [--shard i/n] [--junit F.xml] [--json F.json] [--keep DIR] [--update]`
// and `pivot regress --merge A.xml B.xml ... [--junit F.xml] [--json F.json]`: glue around pivot::regress
// (manifest, thread pool, golden comparison, JUnit); each entry runs through app::run_program, like `pivot run`.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli.hpp"
#include "pivot/app/output.hpp"
#include "pivot/app/run.hpp"
#include "pivot/offsets/text_file.hpp"
#include "pivot/regress/engine.hpp"
#include "pivot/regress/junit.hpp"

namespace pivot::cli {
namespace {

namespace fs = std::filesystem;

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string report_json(const regress::Report& r, const std::string& source, const std::string& shard, int jobs,
                        double wall_s) {
  std::string o = "{\n";
  o += fmt::format("  \"source\": {},\n  \"shard\": {},\n  \"jobs\": {},\n  \"wall_s\": {},\n",
                   app::json_string(source), app::json_string(shard), jobs, app::json_fixed(wall_s, 3));
  o += fmt::format("  \"total\": {},\n  \"passed\": {},\n  \"failed\": {},\n  \"errors\": {},\n", r.cases.size(),
                   r.count(regress::Status::Pass), r.count(regress::Status::Fail), r.count(regress::Status::Error));
  o += "  \"results\": [";
  for (size_t k = 0; k < r.cases.size(); ++k) {
    const regress::TestCase& c = r.cases[k];
    o += fmt::format("{}\n    {{\"suite\": {}, \"name\": {}, \"status\": \"{}\", \"seconds\": {}, \"message\": {}}}",
                     k ? "," : "", app::json_string(c.suite), app::json_string(c.name), regress::status_name(c.status),
                     app::json_fixed(c.seconds, 3), app::json_string(c.message));
  }
  o += r.cases.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return o;
}

/// Writes the reports asked for and prints the summary; the exit code.
int finish(const regress::Report& r, const std::string& source, const std::string& shard, int jobs, double wall_s,
           const std::string& junit, const std::string& json) {
  const int fail = r.count(regress::Status::Fail), error = r.count(regress::Status::Error);
  std::cout << fmt::format("regress: {} entries{}, {} pass, {} fail, {} error ({} jobs, {:.2f} s)\n", r.cases.size(),
                           shard.empty() ? "" : " (shard " + shard + ")", r.count(regress::Status::Pass), fail, error,
                           jobs, wall_s);
  bool written = true;
  if (!junit.empty()) written = app::write_output_file(junit, regress::to_junit(r), std::cerr) && written;
  if (!json.empty())
    written = app::write_output_file(json, report_json(r, source, shard, jobs, wall_s), std::cerr) && written;
  if (!written) return kInputError;
  return fail + error > 0 ? kBeyondTolerance : kOk;
}

struct State {
  std::vector<std::string> inputs;
  bool merge = false;
  int jobs = 0;
  std::string shard = "1/1";
  std::string junit, json, keep;
  bool update = false, list = false;
};

int merge(const State& st) {
  regress::Report all;
  std::vector<Diagnostic> diags;
  bool ok = true;
  for (const std::string& f : st.inputs) {
    std::string text;
    regress::Report one;
    if (!offsets::read_file(f, text, diags) || !regress::parse_junit(text, f, one, diags)) {
      ok = false;
      continue;
    }
    ok = regress::merge_into(all, one, f, diags) && ok;
  }
  print(std::cerr, diags);
  if (!ok) return kInputError;
  return finish(all, fmt::format("{} merged JUnit files", st.inputs.size()), "", 0, all.seconds(), st.junit, st.json);
}

/// The runs' folder: --keep, else a fresh one on tmpfs (`remove`: delete it
/// afterwards); false with the message.
bool scratch_folder(const State& st, fs::path& scratch, bool& remove) {
  std::error_code ec;
  remove = false;
  if (!st.keep.empty()) {
    scratch = fs::absolute(st.keep, ec);
    fs::create_directories(scratch, ec);
    if (ec) {
      std::cerr << "error: --keep " << st.keep << ": " << ec.message() << '\n';
      return false;
    }
    return true;
  }
  // The runs' files are scratch: on tmpfs (/dev/shm) their fsyncs cost
  // nothing, on a shared disk they dominate the run time.
  const fs::path base = fs::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0
                            ? fs::path("/dev/shm")
                            : fs::temp_directory_path(ec);
  std::string templ = (base / "pivot-regress-XXXXXX").string();
  if (::mkdtemp(templ.data()) == nullptr) {
    std::cerr << "error: cannot create a scratch folder in " << base.string() << '\n';
    return false;
  }
  scratch = templ;
  remove = true;
  return true;
}

/// One entry of the manifest through `pivot run` (in-process); its exit code.
int run_entry(const regress::RunSpec& spec, std::string& log) {
  app::RunRequest rq;
  rq.program = spec.program;
  rq.machine = spec.entry->machine;
  rq.offsets = spec.offsets;
  rq.params = spec.params;
  rq.setup = spec.setup;
  rq.trace = spec.trace;
  rq.state_json = spec.state_json;
  rq.trace_options.step_mm = spec.entry->step_mm;
  rq.trace_options.step_deg = spec.entry->step_deg;
  rq.trace_options.endpoints_only = spec.entry->endpoints;
  rq.quiet = true;
  rq.summary_thread = false;  // the pool already runs an entry on every core
  std::ostringstream out, err;
  const int code = app::run_program(rq, out, err);
  log += err.str();
  return code;
}

int run(const State& st) {
  if (st.inputs.size() != 1) {
    std::cerr << "error: pivot regress takes one MANIFEST (or --merge A.xml B.xml ...)\n";
    return kUsage;
  }
  const std::optional<regress::Shard> shard = regress::parse_shard(st.shard);
  if (!shard) {
    std::cerr << "error: --shard " << st.shard << ": expected i/n with 1 <= i <= n (e.g. --shard 2/4)\n";
    return kUsage;
  }
  regress::Manifest m;
  std::vector<Diagnostic> diags;
  if (!regress::load_manifest(st.inputs[0], m, diags)) {
    print(std::cerr, diags);
    return kInputError;
  }
  const std::vector<size_t> selected = regress::shard_indices(m.entries.size(), *shard);
  if (st.list) {
    for (size_t k : selected) std::cout << m.entries[k].name << '\n';
    return kOk;
  }
  // Outputs are named relative to where the command was given; the runs
  // work in the manifest's root (program paths as the goldens record them).
  std::error_code ec;
  const fs::path junit = st.junit.empty() ? fs::path() : fs::absolute(st.junit, ec);
  const fs::path json = st.json.empty() ? fs::path() : fs::absolute(st.json, ec);
  fs::path scratch;
  bool remove_scratch = false;
  if (!scratch_folder(st, scratch, remove_scratch)) return kInputError;
  const fs::path root = fs::absolute(m.root, ec);
  fs::current_path(root, ec);
  if (ec) {
    std::cerr << m.file.string() << ": error: root " << root.string() << ": " << ec.message() << '\n';
    return kInputError;
  }
  regress::Options o;
  o.jobs = st.jobs > 0 ? st.jobs : static_cast<int>(app::usable_cores());
  o.scratch = scratch;
  o.keep = !st.keep.empty();
  o.update = st.update;
  o.clock = now_s;
  const regress::Runner runner = run_entry;
  const double t0 = now_s();
  const std::vector<regress::Result> results = regress::run_entries(m, selected, runner, o);
  const double wall = now_s() - t0;
  if (remove_scratch) fs::remove_all(scratch, ec);
  for (const regress::Result& r : results) {
    if (r.status == regress::Status::Pass) continue;
    std::cerr << fmt::format("{}: {}: {}\n", r.status == regress::Status::Fail ? "FAIL" : "ERROR", r.name, r.message);
    if (!r.detail.empty()) std::cerr << r.detail << (r.detail.back() == '\n' ? "" : "\n");
  }
  const std::string suite = m.file.filename().string();
  return finish(regress::make_report(suite, results), m.file.string(), st.shard, o.jobs, wall, junit.string(),
                json.string());
}

}  // namespace

void add_regress(CLI::App& app, int& exit_code) {
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "regress", "run a manifest of programs against their goldens on every core (JUnit/JSON); --merge shard reports");
  cmd->add_option("input", st->inputs, "MANIFEST, or with --merge the JUnit files to merge")->required();
  cmd->add_flag("--merge", st->merge, "merge the JUnit XML files of shards into one report");
  cmd->add_option("-j,--jobs", st->jobs, "threads (default: the cores this process may use, its affinity mask)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--shard", st->shard, "run only shard i of n (1-based): every n-th entry from the i-th")
      ->capture_default_str();
  cmd->add_option("--junit", st->junit, "write the JUnit XML report here");
  cmd->add_option("--json", st->json, "write the JSON report here");
  cmd->add_option("--keep", st->keep,
                  "run in this folder and keep every run's files (default: a temp folder in /dev/shm or $TMPDIR)");
  cmd->add_flag("--update", st->update,
                "write the produced files as the goldens instead of comparing (review the diff)");
  cmd->add_flag("--list", st->list, "print the names of the selected entries and exit");
  cmd->callback([st, &exit_code] {
    if (st->merge && (st->update || st->list || st->jobs > 0 || !st->keep.empty() || st->shard != "1/1")) {
      std::cerr << "error: --merge takes only JUnit files, --junit and --json\n";
      exit_code = kUsage;
      return;
    }
    exit_code = st->merge ? merge(*st) : run(*st);
  });
}

}  // namespace pivot::cli

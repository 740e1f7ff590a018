// `pivot run PROGRAM [...]`: execute an NC program on a virtual machine
// (pivot::app::run_program); summary on stdout, alarms on stderr.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "pivot/app/run.hpp"

namespace pivot::cli {
namespace {

struct RunCli {
  app::RunRequest rq;
  std::string program, offsets, params, trace, programmed, state, skip_list, program_path, setup, dprnt;
  std::string date;
  std::string trace_format = "csv";  // --trace-format
  bool endpoints = false, no_save = false, pocket = false, progress = false, quiet = false, resume_3006 = false;
  bool servo = false, servo_ideal = false, one_thread = false;
  app::ServoDriveArgs servo_args;  // the options pivot servo shares
  double max_trace_mb = 2000;      // --max-trace-mb (docs/robustness.md)
};

void add_options(CLI::App* run, RunCli& c) {
  run->add_option("program", c.program, "NC file")->required();
  run->add_option("--machine,-m", c.rq.machine,
                  "machine YAML file or name (default: the program's (MACHINE name) comment; search order in "
                  "docs/tools.md)");
  run->add_option("--offsets", c.offsets,
                  "offsets file: loaded first (created if missing) and saved back after the run");
  run->add_option("--params", c.params,
                  "parameter file (P1970x page): loaded (created from the machine if missing) and saved back");
  run->add_flag("--no-save", c.no_save, "do not write the offsets or parameter file back");
  CLI::Option* trace =
      run->add_option("--trace,-t", c.trace, "write the tool-tip trace here (CSV; binary with --trace-format binary)");
  run->add_option("--trace-format", c.trace_format,
                  "the trace's form: csv (text, --decimals) or binary (every number as its double, --decimals does "
                  "not apply; docs/trace.md)")
      ->check(CLI::IsMember({"csv", "binary"}))
      ->needs(trace)
      ->capture_default_str();
  run->add_option("--programmed", c.programmed,
                  "write the programmed contour beside the compensated tool-centre path (CSV, G41/G42) here");
  run->add_option("--state-json", c.state, "write the controller's final state (JSON) here");
  run->add_option(
      "--setup", c.setup,
      "probing work cell (YAML): machine with true pivots, touch probe (G31), artefacts; replaces --machine");
  run->add_option("--dprnt", c.dprnt, "write POPEN/DPRNT output here (default: discarded)");
  run->add_flag("--endpoints", c.endpoints, "trace block end points only (default: interpolated samples)");
  sim::TraceOptions& t = c.rq.trace_options;
  run->add_option("--step-mm", t.step_mm, "largest linear step between samples (mm)")
      ->check(kPositive)
      ->capture_default_str();
  run->add_option("--step-deg", t.step_deg, "largest rotary step between samples (deg)")
      ->check(kPositive)
      ->capture_default_str();
  run->add_option("--decimals", t.decimals, "decimals of mm/deg values in the trace")
      ->check(CLI::Range(0, 12))
      ->capture_default_str();
  run->add_option("--block-skip", c.skip_list, "block-skip switches that are ON, e.g. 1 or 1,3 (default all off)");
  run->add_flag("--pocket-calculator", c.pocket,
                "No. 3401#0 DPI: values without decimal point are mm/deg, not increments");
  run->add_option("--max-loops", c.rq.controller.max_loop_iterations, "loop-iteration limit before alarm PV0002")
      ->check(kPositive)
      ->capture_default_str();
  run->add_option("--max-seconds", c.rq.controller.max_run_seconds, "run-time limit before alarm PV0013 (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  run->add_option("--max-motions", c.rq.controller.max_motions, "motion limit before alarm PV0014 (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  run->add_option("--max-trace-mb", c.max_trace_mb,
                  "largest trace (MB) before alarm PV0017 stops the run (0: none); a runaway program does not fill "
                  "the disk")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  run->add_option("--program-path", c.program_path, "extra folders (':'-separated) searched for M98/G65 programs");
  run->add_option("--date", c.date,
                  "fixed date and time for #3011 / #3012 as YYYYMMDD-HHMMSS (default: the local clock)");
  run->add_flag("--resume-3006", c.resume_3006,
                "a #3006 message stop warns and goes on (default: the run stops there, exit 1, PV0016)");
  run->add_flag("--progress", c.progress, "show progress on stderr (default: only when stderr is a terminal)");
  run->add_flag("--quiet,-q", c.quiet, "no summary");
  run->add_flag("--one-thread", c.one_thread,
                "evaluate the summary on the interpreter's thread (default: a run without a trace evaluates it on "
                "a second thread when it may run on two or more cores; the same figures)");
  CLI::Option* servo = run->add_flag(
      "--servo", c.servo,
      "act_* through the machine's drives (its drives: section): servo lag on top of the true geometry, as pivot "
      "servo simulates it (docs/servo.md)");
  run->add_flag("--servo-ideal", c.servo_ideal, "with --servo: the drives follow the reference exactly (no lag)")
      ->needs(servo);
  for (CLI::Option* o : app::add_servo_drive_options(run, c.servo_args)) o->needs(servo);
}

int execute(RunCli& c) {
  app::RunRequest& rq = c.rq;
  rq.program = c.program;
  if (!c.offsets.empty()) rq.offsets = c.offsets;
  if (!c.params.empty()) rq.params = c.params;
  if (!c.trace.empty()) rq.trace = c.trace;
  if (!c.programmed.empty()) rq.programmed = c.programmed;
  if (!c.state.empty()) rq.state_json = c.state;
  if (!c.setup.empty()) rq.setup = c.setup;
  if (!c.dprnt.empty()) rq.dprnt = c.dprnt;
  rq.save_offsets = !c.no_save;
  rq.trace_options.endpoints_only = c.endpoints;
  rq.trace_options.format = c.trace_format == "binary" ? sim::TraceFormat::Binary : sim::TraceFormat::Csv;
  rq.trace_options.max_bytes = static_cast<int64_t>(c.max_trace_mb * 1e6);
  rq.controller.pocket_calculator = c.pocket;
  rq.quiet = c.quiet;
  rq.summary_thread = !c.one_thread;
  rq.controller.resume_after_message_stop = c.resume_3006;
  if (c.servo) rq.servo = c.servo_args;
  rq.servo_ideal = c.servo_ideal;
  if (!c.date.empty()) {
    long d = 0, t = 0;
    char tail = 0;
    if (std::sscanf(c.date.c_str(), "%8ld-%6ld%c", &d, &t, &tail) != 2 || c.date.size() != 15 || d < 10000101 ||
        d % 100 < 1 || d % 100 > 31 || d / 100 % 100 < 1 || d / 100 % 100 > 12 || t / 10000 > 23 ||
        t / 100 % 100 > 59 || t % 100 > 59) {
      std::cerr << "error: --date: '" << c.date << "' is not YYYYMMDD-HHMMSS\n";
      return kUsage;
    }
    rq.controller.date_time = [d, t] { return interp::DateTime{d, t}; };
  }
  for (const std::string& s : split_list(c.skip_list)) {
    int n = 0;
    try {
      n = std::stoi(s);
    } catch (...) {
      n = -1;
    }
    if (n < 1 || n > 9) {
      std::cerr << "error: --block-skip: '" << s << "' is not a switch number 1..9\n";
      return kUsage;
    }
    rq.controller.block_skip[static_cast<size_t>(n)] = true;
  }
  for (const std::string& list : split_list(c.program_path))  // ',' or ':' separated
    for (const std::string& d : split_list(list, ':'))
      if (!d.empty()) rq.controller.program_path.push_back(d);
  if (c.progress || ::isatty(2)) {
    rq.controller.progress = [](int64_t done, int64_t total) {
      if (total > 0) std::fprintf(stderr, "\r%5.1f%%", 100.0 * static_cast<double>(done) / static_cast<double>(total));
      if (done >= total) std::fprintf(stderr, "\r      \r");
    };
  }
  return app::run_program(rq, std::cout, std::cerr);
}

}  // namespace

void add_run(CLI::App& app, int& exit_code) {
  auto c = std::make_shared<RunCli>();
  CLI::App* run = app.add_subcommand("run", "execute an NC program on a virtual machine and write its tool-tip trace");
  add_options(run, *c);
  run->callback([c, &exit_code] { exit_code = execute(*c); });
}

}  // namespace pivot::cli

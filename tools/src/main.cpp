// pivot: command-line front end. CLI11 wiring, printing and exit codes only;
// the work is done by the libraries (see README, Architecture).

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <sstream>
#include <fstream>

#include <fmt/format.h>

#include "pivot/app/calibrate.hpp"
#include "pivot/app/check.hpp"
#include "pivot/app/diff.hpp"
#include "pivot/app/output.hpp"
#include "pivot/app/params_cli.hpp"
#include "pivot/app/post.hpp"
#include "pivot/app/errormap.hpp"
#include "pivot/app/run.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/offsets/store.hpp"

namespace {

constexpr int kUsage = 2;

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

int offsets_command(const std::string& machine_arg, const std::string& file, const std::vector<std::string>& sets,
                    bool show) {
  using namespace pivot;
  auto print = [](const std::vector<Diagnostic>& ds) {
    for (const Diagnostic& d : ds) std::cerr << format(d) << '\n';
  };
  std::filesystem::path mp = app::resolve_machine(machine_arg, ".");
  if (mp.empty()) {
    std::cerr << "error: machine '" << machine_arg << "' not found\n";
    return kUsage;
  }
  machines::LoadResult lr = machines::load(mp);
  if (!lr.config) {
    print(lr.diagnostics);
    return 1;
  }
  offsets::Store store = pivot::app::offsets_for(lr.config->nominal);
  std::vector<Diagnostic> diags;
  std::error_code ec;
  if (std::filesystem::exists(file, ec) && !store.load(file, diags)) {
    print(diags);
    return 1;
  }
  if (!sets.empty()) {
    // Each argument is one record; all are checked before anything is saved.
    for (size_t k = 0; k < sets.size(); ++k)
      if (!store.apply_record(sets[k], "<command line>", static_cast<int>(k + 1), diags)) {
        print(diags);
        return 1;
      }
    if (!store.save(file, diags)) {
      print(diags);
      return 1;
    }
  }
  if (show || sets.empty()) {
    std::string text;
    if (!store.to_text(text, file, diags)) {
      print(diags);
      return 1;
    }
    std::cout << text;
  }
  return 0;
}

}  // namespace

// CLI::PositiveNumber prints its upper bound (DBL_MAX) in full; say it short.
const CLI::Validator kPositive(
    [](std::string& in) -> std::string {
      double v = 0;
      try {
        size_t used = 0;
        v = std::stod(in, &used);
        if (used != in.size()) return "'" + in + "' is not a number";
      } catch (...) {
        return "'" + in + "' is not a number";
      }
      return v > 0 ? std::string() : "value must be > 0, got " + in;
    },
    "> 0", "positive");

int main(int argc, char** argv) {
  pivot::app::install_interrupt_cleanup();
  CLI::App app{"pivot: a virtual Fanuc-style five-axis CNC controller"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "pivot 0.1.0");

  // ---- run ----
  pivot::app::RunRequest rq;
  std::string params_file;
  std::string program, offsets_file, trace_file, state_file, skip_list, program_path, setup_file, dprnt_file;
  bool endpoints = false, no_save = false, pocket = false, progress = false, quiet = false;
  CLI::App* run = app.add_subcommand("run", "execute an NC program on a virtual machine and write its tool-tip trace");
  run->add_option("program", program, "NC file")->required();
  run->add_option("--machine,-m", rq.machine, "machine YAML file or name in machines/ (default: the program's (MACHINE name) comment)");
  run->add_option("--offsets", offsets_file, "offsets file: loaded first (created if missing) and saved back after the run");
  run->add_option("--params", params_file, "parameter file (P1970x page): loaded (created from the machine if missing) and saved back");
  run->add_flag("--no-save", no_save, "do not write the offsets or parameter file back");
  run->add_option("--trace,-t", trace_file, "write the tool-tip trace (CSV) here");
  run->add_option("--state-json", state_file, "write the controller's final state (JSON) here");
  run->add_option("--setup", setup_file, "probing work cell (YAML): machine with true pivots, touch probe (G31), artefacts; replaces --machine");
  run->add_option("--dprnt", dprnt_file, "write POPEN/DPRNT output here (default: discarded)");
  run->add_flag("--endpoints", endpoints, "trace block end points only (default: interpolated samples)");
  run->add_option("--step-mm", rq.trace_options.step_mm, "largest linear step between samples (mm)")->check(kPositive)->capture_default_str();
  run->add_option("--step-deg", rq.trace_options.step_deg, "largest rotary step between samples (deg)")->check(kPositive)->capture_default_str();
  run->add_option("--decimals", rq.trace_options.decimals, "decimals of mm/deg values in the trace")->check(CLI::Range(0, 12))->capture_default_str();
  run->add_option("--block-skip", skip_list, "block-skip switches that are ON, e.g. 1 or 1,3 (default all off)");
  run->add_flag("--pocket-calculator", pocket, "No. 3401#0 DPI: values without decimal point are mm/deg, not increments");
  run->add_option("--max-loops", rq.controller.max_loop_iterations, "loop-iteration limit before alarm PV0002")->check(kPositive)->capture_default_str();
  run->add_option("--max-seconds", rq.controller.max_run_seconds, "run-time limit before alarm PV0013 (0: none)")->check(CLI::NonNegativeNumber)->capture_default_str();
  run->add_option("--max-motions", rq.controller.max_motions, "motion limit before alarm PV0014 (0: none)")->check(CLI::NonNegativeNumber)->capture_default_str();
  run->add_option("--program-path", program_path, "extra folders (':'-separated) searched for M98/G65 programs");
  run->add_flag("--progress", progress, "show progress on stderr (default: only when stderr is a terminal)");
  run->add_flag("--quiet,-q", quiet, "no summary");

  // ---- check ----
  std::string check_file;
  int max_errors = 50;
  CLI::App* check = app.add_subcommand("check", "parse an NC file without executing it; report every syntax error");
  check->add_option("program", check_file, "NC file")->required();
  check->add_option("--max-errors", max_errors, "stop after this many errors")->check(kPositive)->capture_default_str();

  // ---- diff ----
  std::string diff_a, diff_b, align = "sample", which = "actual";
  double tol = 0.001;
  CLI::App* diff = app.add_subcommand("diff", "compare two traces; exit 3 when they differ beyond --tol");
  diff->add_option("a", diff_a, "first trace")->required();
  diff->add_option("b", diff_b, "second trace")->required();
  diff->add_option("--tol", tol, "tolerance on the tool-tip distance (mm)")->check(CLI::NonNegativeNumber)->capture_default_str();
  diff->add_option("--align", align, "sample: row by row; line: k-th sample of each source line")->check(CLI::IsMember({"sample", "line"}))->capture_default_str();
  diff->add_option("--which", which, "actual or commanded tool tip")->check(CLI::IsMember({"actual", "commanded"}))->capture_default_str();

  // ---- offsets ----
  std::string off_machine, off_file;
  std::vector<std::string> off_sets;
  CLI::App* off = app.add_subcommand("offsets", "show or set work/tool offsets and macro variables of an offsets file");
  off->require_subcommand(1);
  CLI::App* off_show = off->add_subcommand("show", "print the offsets file (normalised)");
  CLI::App* off_set = off->add_subcommand("set", "set records, e.g. 'work G54 X=-300 Y=-200' 'tool 1 hg=50' 'var 500 1.5'");
  for (CLI::App* s : {off_show, off_set}) {
    s->add_option("--machine,-m", off_machine, "machine YAML file or name")->required();
    s->add_option("--offsets", off_file, "offsets file")->required();
  }
  off_set->add_option("records", off_sets, "records in the offsets file format")->required();

  pivot::app::add_params_commands(app);
  pivot::app::add_post_command(app);
  pivot::app::add_calibrate_commands(app);
  pivot::app::add_errormap_command(app);
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
      if (sub->get_name() == argv[1]) known = true;
    if (!known) {
      std::cerr << "error: unknown command '" << argv[1] << "'; commands:";
      for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
        std::cerr << ' ' << sub->get_name();
      std::cerr << " (pivot --help)\n";
      return kUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : kUsage;
  }

  if (*run) {
    rq.program = program;
    if (!offsets_file.empty()) rq.offsets = offsets_file;
    if (!params_file.empty()) rq.params = params_file;
    if (!trace_file.empty()) rq.trace = trace_file;
    if (!state_file.empty()) rq.state_json = state_file;
    if (!setup_file.empty()) rq.setup = setup_file;
    if (!dprnt_file.empty()) rq.dprnt = dprnt_file;
    rq.save_offsets = !no_save;
    rq.trace_options.endpoints_only = endpoints;
    rq.controller.pocket_calculator = pocket;
    rq.quiet = quiet;
    for (const std::string& s : split_list(skip_list)) {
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
    for (const std::string& d : split_list(program_path))
      for (size_t a = 0, b; a <= d.size(); a = b + 1) {
        b = d.find(':', a);
        if (b == std::string::npos) b = d.size();
        if (b > a) rq.controller.program_path.push_back(d.substr(a, b - a));
      }
    if (progress || ::isatty(2)) {
      rq.controller.progress = [](int64_t done, int64_t total) {
        if (total > 0) std::fprintf(stderr, "\r%5.1f%%", 100.0 * static_cast<double>(done) / static_cast<double>(total));
        if (done >= total) std::fprintf(stderr, "\r      \r");
      };
    }
    return pivot::app::run_program(rq, std::cout, std::cerr);
  }
  if (*check) {
    pivot::app::CheckResult r;
    std::vector<pivot::Diagnostic> diags;
    bool ok = pivot::app::check_program(check_file, max_errors, r, diags);
    for (const auto& d : diags) std::cerr << pivot::format(d) << '\n';
    std::cout << fmt::format("{}: {} lines, {} blocks, {} bytes, {} errors\n", check_file, r.lines, r.blocks,
                             r.bytes, r.errors);
    return ok ? 0 : 1;
  }
  if (*diff) {
    pivot::app::DiffOptions o;
    o.tol_mm = tol;
    o.align = align == "line" ? pivot::app::DiffAlign::Line : pivot::app::DiffAlign::Sample;
    o.which = which == "commanded" ? pivot::app::DiffWhich::Commanded : pivot::app::DiffWhich::Actual;
    pivot::app::DiffResult r;
    std::vector<pivot::Diagnostic> diags;
    if (!pivot::app::diff_traces(diff_a, diff_b, o, r, diags)) {
      for (const auto& d : diags) std::cerr << pivot::format(d) << '\n';
      return 1;
    }
    std::cout << fmt::format("compared {} samples ({} only in A, {} only in B), {} tool tip\n", r.compared,
                             r.only_in_a, r.only_in_b, which);
    std::cout << fmt::format("tool tip  max {:.6f} mm (sample {})  rms {:.6f} mm\n", r.max_tip_mm, r.max_tip_sample,
                             r.rms_tip_mm);
    std::cout << fmt::format("tool axis max {:.6f} deg  rms {:.6f} deg\n", r.max_axis_deg, r.rms_axis_deg);
    if (r.first_beyond >= 0)
      std::cout << fmt::format("first beyond {} mm: sample {} ({}), {:.6f} mm\n", tol, r.first_beyond,
                               r.first_beyond_source, r.first_beyond_mm);
    if (!r.within_tolerance()) {
      std::cout << "DIFFERENT\n";
      return 3;
    }
    std::cout << "SAME within " << tol << " mm\n";
    return 0;
  }
  if (pivot::app::errormap_command_parsed()) return pivot::app::run_errormap_command(std::cout, std::cerr);
  if (pivot::app::calibrate_command_parsed()) return pivot::app::run_calibrate_command(std::cout, std::cerr);
  if (app.got_subcommand("post"))
    return pivot::app::run_post_command(std::cout, std::cerr);
  if (pivot::app::params_command_parsed()) return pivot::app::run_params_command(std::cout, std::cerr);
  if (*off) return offsets_command(off_machine, off_file, off_sets, off_show->parsed());
  return kUsage;
}

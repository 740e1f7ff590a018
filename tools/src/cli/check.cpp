// `pivot check PROGRAM [--max-errors N]`: parse only, every syntax error.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "cli.hpp"
#include "pivot/app/check.hpp"

namespace pivot::cli {

void add_check(CLI::App& app, int& exit_code) {
  struct State {
    std::string file;
    int max_errors = 50;
  };
  auto st = std::make_shared<State>();
  CLI::App* check = app.add_subcommand("check", "parse an NC file without executing it; report every syntax error");
  check->add_option("program", st->file, "NC file")->required();
  check->add_option("--max-errors", st->max_errors, "stop after this many errors")
      ->check(kPositive)
      ->capture_default_str();
  check->callback([st, &exit_code] {
    app::CheckResult r;
    std::vector<Diagnostic> diags;
    const bool ok = app::check_program(st->file, st->max_errors, r, diags);
    print(std::cerr, diags);
    std::cout << fmt::format("{}: {} lines, {} blocks, {} bytes, {} errors\n", st->file, r.lines, r.blocks, r.bytes,
                             r.errors);
    exit_code = ok ? kOk : kInputError;
  });
}

}  // namespace pivot::cli

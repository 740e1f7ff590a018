// `pivot params show|set|unlock|lock|diff|log|check-pivots` (pivot::app::run_params).
#include <iostream>

#include "cli.hpp"
#include "pivot/app/params_cli.hpp"

namespace pivot::cli {

void add_params(CLI::App& app, int& exit_code) {
  app::add_params_commands(app);
  app.get_subcommand("params")->callback([&exit_code] {
    if (app::params_command_parsed()) exit_code = app::run_params_command(std::cout, std::cerr);
  });
}

}  // namespace pivot::cli

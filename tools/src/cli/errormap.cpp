// `pivot errormap SETUP [--mode ...]` (pivot::app errormap).
#include <iostream>

#include "cli.hpp"
#include "pivot/app/errormap.hpp"

namespace pivot::cli {

void add_errormap(CLI::App& app, int& exit_code) {
  app::add_errormap_command(app);
  app.get_subcommand("errormap")->callback([&exit_code] {
    if (app::errormap_command_parsed()) exit_code = app::run_errormap_command(std::cout, std::cerr);
  });
}

}  // namespace pivot::cli

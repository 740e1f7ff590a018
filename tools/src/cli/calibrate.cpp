// `pivot calibrate DATA.csv ...` (also --axis-track, --aacmm, robot data) and
// `pivot probe-synth` / `pivot aacmm-synth`.
#include <iostream>

#include "cli.hpp"
#include "pivot/app/calibrate.hpp"

namespace pivot::cli {

void add_calibrate(CLI::App& app, int& exit_code) {
  app::add_calibrate_commands(app);
  for (const char* name : {"calibrate", "probe-synth", "aacmm-synth"})
    app.get_subcommand(name)->callback([&exit_code] {
      if (app::calibrate_command_parsed()) exit_code = app::run_calibrate_command(std::cout, std::cerr);
    });
}

}  // namespace pivot::cli

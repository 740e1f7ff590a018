// `pivot import abb-lt ...` and `pivot predict ...`: serial-robot data and
// saved models (issue 13); the commands are tools/src/robot_cli.cpp over the
// calibration library (`pivot calibrate DATA --machine abb-irb120` is an
// option set of calibrate, registered there).
#include <iostream>

#include "cli.hpp"
#include "pivot/app/robot_cli.hpp"

namespace pivot::cli {

void add_robot(CLI::App& app, int& exit_code) {
  app::add_robot_commands(app);
  for (const char* name : {"import", "predict"})
    app.get_subcommand(name)->final_callback(
        [&exit_code] { exit_code = app::run_robot_command(std::cout, std::cerr); });
}

}  // namespace pivot::cli

// `pivot servo ...`: servo dynamics and five-axis contour errors (issue 11);
// the command itself is tools/src/servo_cli.cpp over the servo/ library.
#include "cli.hpp"

namespace pivot::app {
void add_servo_command(CLI::App& app, int& exit_code);  // servo_cli.cpp
}

namespace pivot::cli {

void add_servo(CLI::App& app, int& exit_code) { app::add_servo_command(app, exit_code); }

}  // namespace pivot::cli

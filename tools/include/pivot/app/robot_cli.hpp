#pragma once
// Serial-robot commands (docs/robot.md):
//   pivot import abb-lt DIR -o DATA.csv [--first-row N]
//   pivot calibrate DATA.csv --machine abb-irb120 --save-model M.json [--json R.json]
//       [--fit-rows A-B] [--validation-rows C-D] [--joints measured|commanded] [--candidates a,b]
//   pivot predict M.json DATA.csv --json R.json
// R.json of predict: {"model", "data", "n", "rms_mm", "p95_mm", "max_mm",
//   "points": [{"seq", "reflector", "predicted_mm": [x,y,z], "measured_mm": [x,y,z], "error_mm"}]}
// (3-D distance, pooled over the tool reflectors).

#include <CLI/CLI.hpp>
#include <ostream>
#include <string>

namespace pivot::app {

/// Registers `import` (with `abb-lt`) and `predict`.
void add_robot_commands(CLI::App& app);
bool robot_command_parsed();
int run_robot_command(std::ostream& out, std::ostream& err);

/// Adds the robot-only options to the `calibrate` subcommand.
void add_robot_calibrate_options(CLI::App* calibrate);
/// True when `machine` (a name or path) is a serial-robot file, or the data
/// file is robot-lt v1: then calibrate dispatches to run_robot_calibrate.
bool is_robot_calibration(const std::string& data, const std::string& machine);
/// The first robot-only calibrate option given ("--save-model", ...), or "":
/// on other data it is a usage error, never silently ignored.
std::string robot_only_option_given();
int run_robot_calibrate(const std::string& data, const std::string& machine, const std::string& json, std::ostream& out,
                        std::ostream& err);

}  // namespace pivot::app

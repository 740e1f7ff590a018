#pragma once
// What `pivot servo` and `pivot run --servo` share (one implementation):
// the drive options (controller, friction, quantisation, --strict, the NC
// joins) and the preparation of a machine's drives: the override of the
// controller, the checks of the sampled loop, the rotary friction root
// search. The commands themselves: servo_cli.cpp, run.cpp.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "pivot/machines/drives.hpp"
#include "pivot/servo/experiment.hpp"
#include "pivot/servo/joint_path.hpp"

namespace pivot::app {

struct ServoDriveArgs {
  std::string controller;  // override of drives.controller: smc | ppi
  bool strict = false, quantise = false, no_tune = false, friction_ff = false;
  double rotary_friction = -1.0;    // >= 0: skips the tuning
  std::string join = "continuous";  // what G64 means: continuous | look-ahead; exact: every join stops
  double corner_tol_mm = 0.01;      // look-ahead corner tolerance
};

/// Adds the shared options to `c`; returns them (so that `run` can make
/// them need --servo).
std::vector<CLI::Option*> add_servo_drive_options(CLI::App* c, ServoDriveArgs& a);

/// --join as a JoinMode (the value is validated by the option).
servo::JoinMode join_mode_named(const std::string& join);

/// The machine file's drives section `yaml` prepared for a run: the
/// controller override, --quantise (needs encoder resolutions), --strict and
/// the stability of the gains used. false: an error naming the YAML file
/// (line:col where known) is on `err` (exit 1).
bool prepare_drives(const ServoDriveArgs& a, const machines::Drives& yaml, const std::filesystem::path& machine_file,
                    machines::Drives& d, std::ostream& err);

/// The rotary Coulomb friction into opt.rotary_coulomb_V: --rotary-friction,
/// else the root search when the YAML asks for it (friction_tune_peak_um)
/// and --no-tune is not given (a line on `log` says what it found), else
/// the YAML's. false: the search failed (error on `err`).
bool resolve_friction(const ServoDriveArgs& a, const machines::Drives& d, const std::filesystem::path& machine_file,
                      servo::RunOptions& opt, std::ostream& log, std::ostream& err);

}  // namespace pivot::app

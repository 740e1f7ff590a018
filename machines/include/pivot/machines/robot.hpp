#pragma once
// machines/<name>.yaml of kind serial-robot -> kin::SerialRobot.
//
//   name: abb-irb120              # required, [a-z0-9-]+
//   kind: serial-robot            # required
//   source: "..."                 # optional, free text (where the numbers come from)
//   dh:                           # required: 6 distal DH links, base -> flange
//     - {d_mm: 290, a_mm: 0, alpha_deg: -90, theta_offset_deg: 0}
//     ...
//   gravity_base: [0, 0, -1]      # optional (default [0, 0, -1]), non-zero; normalised
//   limits_deg: [[-165, 165], ...] # optional: 6 [min, max] pairs, min < max
//
// Unknown or duplicate keys, wrong types, non-finite numbers: errors at
// file:line:column (1-based). Never throws.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/kinematics/serial_robot.hpp"

namespace pivot::machines {

struct RobotConfig {
  kin::SerialRobot robot;
  std::string source;
  std::array<std::pair<double, double>, 6> limits_deg{};  ///< default +-1e9
  std::filesystem::path file;
};

struct RobotLoadResult {
  std::optional<RobotConfig> config;
  std::vector<Diagnostic> diagnostics;
};

RobotLoadResult load_robot(const std::filesystem::path& yaml);
RobotLoadResult load_robot_text(const std::string& text, const std::string& file);
/// True when the file parses as YAML with `kind: serial-robot` (a cheap peek
/// for dispatching; errors are left to load_robot / load).
bool is_robot_file(const std::filesystem::path& yaml);

}  // namespace pivot::machines

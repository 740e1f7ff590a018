#pragma once
// Internal: the `drives:` reader used by config.cpp (yaml-cpp stays private
// to pivot_machines).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "pivot/machines/drives.hpp"

namespace pivot::machines::detail {

using DriveErrorFn = std::function<void(const YAML::Mark&, const std::string&)>;

/// Read and validate `drives:` (value `node`, key at `key_mark`) against the
/// machine's axis names and types (is_rotary[i] for axis_names[i]). Every
/// problem goes to `error`; returns nothing when any was found.
std::optional<Drives> read_drives(const YAML::Node& node, const YAML::Mark& key_mark, const std::string& file,
                                  const std::vector<std::string>& axis_names, const std::vector<bool>& is_rotary,
                                  const DriveErrorFn& error);

}  // namespace pivot::machines::detail

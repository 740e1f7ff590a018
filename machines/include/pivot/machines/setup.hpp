#pragma once
// A probing work cell: the machine (optionally with its true rotary pivots
// given explicitly), the touch probe, the artefacts on the table and, for an
// error-map experiment, what the controller stored before the test and how
// the test changes it. Loaded from YAML with file:line:column diagnostics;
// the schema is at the top of machines/src/config.cpp ("Setup files").

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pivot/machines/config.hpp"

namespace pivot::machines {

struct SphereSpec {
  std::string name;
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  // table frame (= machine frame, all axes 0)
  double radius_mm = 0.0;
};

struct ProbeSpec {
  int tool = 1;              // tool (and H) number of the probe
  double length_mm = 100.0;  // gauge point -> stylus ball centre
  double ball_radius_mm = 3.0;
  double pretravel_mm = 0.0;  // ball travel past contact before the trigger
  double sigma_mm = 0.0;      // 1-sigma repeatability of the trigger
  double lobing_mm = 0.0;     // trigger-direction effect (probing/probe.hpp)
  std::uint64_t seed = 1;
  double feed_mm_per_min = 200.0;  // G31 feed the programs use
  /// Stylus radius the probe calibration found (ball radius - pretravel when
  /// not given): what probing macros use.
  double calibrated_radius_mm = 3.0;
};

/// The controller's stored pivots: per rotary axis (P1970x page) and the G54 point.
struct StoredPivots {
  std::vector<std::pair<std::string, Eigen::Vector3d>> p1970x_mm;  // axis name -> point on its line
  Eigen::Vector3d g54_mm = Eigen::Vector3d::Zero();
};

struct Setup {
  std::filesystem::path source;
  std::filesystem::path machine_file;
  /// Folder of the error-map programs map<N>_<mode>.nc (key `programs`,
  /// relative to the setup file; default: the setup file's folder).
  std::filesystem::path programs_dir;
  /// The machine; `actual` has the setup's true pivots when they are given.
  MachineConfig machine;
  std::vector<std::pair<std::string, Eigen::Vector3d>> true_pivots_mm;
  std::optional<StoredPivots> stored_before;
  double inflate_mm = 0.0;                                 // added to every stored pivot coordinate
  Eigen::Vector3d g54_extra_mm = Eigen::Vector3d::Zero();  // added to G54 only
  ProbeSpec probe;
  std::vector<SphereSpec> spheres;

  /// The stored pivots after the test change (inflation + G54 extra); empty
  /// without stored_before.
  std::optional<StoredPivots> stored_for_test() const;
};

struct SetupLoadResult {
  std::optional<Setup> setup;
  std::vector<Diagnostic> diagnostics;
};

/// Load a setup file; `machine:` is resolved relative to the file. Never throws.
SetupLoadResult load_setup(const std::filesystem::path& yaml);

}  // namespace pivot::machines

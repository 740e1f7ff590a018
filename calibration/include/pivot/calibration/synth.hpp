#pragma once
// Synthetic probe-sphere data (issue 5 §3): the virtual machine (actual
// model with its ISO 230-7 location errors, plus kin::ErrorMotions) probed
// at a realistic schedule, with seeded Gaussian noise, written as
// probe-sphere v1 by write_probe_csv. Deterministic for a given seed
// (std::mt19937_64 and the standard library's normal distribution).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pivot/calibration/probe_csv.hpp"
#include "pivot/kinematics/error_motions.hpp"
#include "pivot/kinematics/model.hpp"

namespace pivot::calib {

/// Measurement order. Each C sweep runs c_start..c_start+345 step c_step at
/// one B (then back down when both_directions), each B sweep b_min..b_max
/// step b_step at one C (then back); a home point (B = C = 0) starts the
/// schedule, ends it, and separates the sweeps when home_between.
struct Schedule {
  std::vector<double> c_sweep_b_deg{0.0, 90.0, -90.0, 45.0, -45.0};
  double c_step_deg = 15.0;
  std::vector<double> b_sweep_c_deg{0.0, 90.0, 180.0, 270.0};
  double b_min_deg = -90.0, b_max_deg = 90.0, b_step_deg = 15.0;
  bool both_directions = true;
  bool home_between = true;
  double seconds_per_point = 20.0;  // nine touches and the move
};

/// An effect outside every candidate family, for testing `unexplained`:
/// a displacement (machine frame) of amplitude_um * cos(order * c) along
/// x and * sin(order * c) along y, and amplitude z_um * cos(order * c) in z.
struct Unmodelled {
  int order = 0;  // 0: none
  double amplitude_um = 0.0, z_um = 0.0;
};

struct SynthSpec {
  std::string machine_name;
  Eigen::Vector3d sphere_table_mm{-180.0, -200.0, -350.0};
  kin::ErrorMotions effects;
  Unmodelled unmodelled;
  double noise_um = 0.5;  // 1-sigma per coordinate
  std::uint64_t seed = 1;
  Schedule schedule;
  /// Written as sphere_nominal_mm (the fit's start); empty: the true
  /// centre rounded to 1 mm.
  std::optional<Eigen::Vector3d> sphere_nominal_mm;
};

/// (b, c) in rad per measurement, in order.
std::vector<Eigen::Vector2d> schedule_angles(const Schedule& s);

/// Probe `actual` (the virtual machine) per the spec; the header carries the
/// nominal pivots of `nominal`, the sphere start and probe_sigma_um =
/// noise_um (omitted when noise_um is 0).
ProbeData synthesize(const SynthSpec& spec, const kin::MachineModel& nominal, const kin::MachineModel& actual);

}  // namespace pivot::calib

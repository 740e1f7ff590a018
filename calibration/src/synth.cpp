// Synthetic probe-sphere data (see synth.hpp).

#include "pivot/calibration/synth.hpp"
#include "pivot/kinematics/random.hpp"
#include "pivot/kinematics/units.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include "pivot/calibration/sphere_model.hpp"

namespace pivot::calib {
namespace {
constexpr double kDegToRad = kin::units::kRadPerDeg;
}

std::vector<Eigen::Vector2d> schedule_angles(const Schedule& s) {
  std::vector<Eigen::Vector2d> out;
  auto add = [&](double b_deg, double c_deg) { out.emplace_back(b_deg * kDegToRad, c_deg * kDegToRad); };
  add(0, 0);
  auto home = [&]() {
    if (s.home_between) add(0, 0);
  };
  const int nc = s.c_step_deg > 0 ? static_cast<int>(std::floor(345.0 / s.c_step_deg + 1e-9)) : 0;
  for (const double b : s.c_sweep_b_deg) {
    for (int k = 0; k <= nc; ++k) add(b, k * s.c_step_deg);
    if (s.both_directions)
      for (int k = nc; k >= 0; --k) add(b, k * s.c_step_deg);
    home();
  }
  const int nb = s.b_step_deg > 0 ? static_cast<int>(std::floor((s.b_max_deg - s.b_min_deg) / s.b_step_deg + 1e-9)) : 0;
  for (const double c : s.b_sweep_c_deg) {
    for (int k = 0; k <= nb; ++k) add(s.b_min_deg + k * s.b_step_deg, c);
    if (s.both_directions)
      for (int k = nb; k >= 0; --k) add(s.b_min_deg + k * s.b_step_deg, c);
    home();
  }
  if (!s.home_between) add(0, 0);
  return out;
}

ProbeData synthesize(const SynthSpec& spec, const kin::MachineModel& nominal, const kin::MachineModel& actual) {
  ProbeData d;
  d.file = "<synthetic>";
  d.header.machine = spec.machine_name.empty() ? nominal.name : spec.machine_name;
  int first = -1, second = -1;
  for (const int i : nominal.table_chain) {
    if (nominal.axes[static_cast<size_t>(i)].type != kin::AxisType::Rotary) continue;
    (first < 0 ? first : second) = i;
  }
  if (first >= 0) d.header.nominal_b_pivot_mm = nominal.axes[static_cast<size_t>(first)].point;
  if (second >= 0) d.header.nominal_c_pivot_mm = nominal.axes[static_cast<size_t>(second)].point;
  d.header.sphere_nominal_mm =
      spec.sphere_nominal_mm ? *spec.sphere_nominal_mm : Eigen::Vector3d(spec.sphere_table_mm.array().round());
  if (spec.noise_um > 0) d.header.probe_sigma_um = spec.noise_um;

  const std::vector<Eigen::Vector2d> angles = schedule_angles(spec.schedule);
  for (size_t i = 0; i < angles.size(); ++i) {
    ProbePoint p;
    p.seq = static_cast<long>(i + 1);
    p.t_s = static_cast<double>(i) * spec.schedule.seconds_per_point;
    p.b_rad = angles[i](0);
    p.c_rad = angles[i](1);
    d.points.push_back(p);
  }
  const std::vector<kin::MotionContext> ctx = motion_contexts(d.points);
  std::mt19937_64 rng(spec.seed);
  // The project's own Gaussian (kin::standard_normal): the same draws on
  // every standard library (std::normal_distribution's are not).
  const double sigma_mm = spec.noise_um * 1e-3;
  auto noise = [&](std::mt19937_64& g) { return sigma_mm * kin::standard_normal(g); };
  for (size_t i = 0; i < d.points.size(); ++i) {
    ProbePoint& p = d.points[i];
    kin::Joints q = kin::Joints::Zero(actual.axis_count());
    if (first >= 0) q(first) = p.b_rad;
    if (second >= 0) q(second) = p.c_rad;
    Eigen::Vector3d m = kin::table_point_in_machine(actual, spec.effects, q, spec.sphere_table_mm, ctx[i]);
    if (spec.unmodelled.order > 0) {
      const double a = spec.unmodelled.order * p.c_rad;
      m += Eigen::Vector3d(spec.unmodelled.amplitude_um * std::cos(a), spec.unmodelled.amplitude_um * std::sin(a),
                           spec.unmodelled.z_um * std::cos(a)) *
           1e-3;
    }
    if (spec.noise_um > 0) {
      const double nx = noise(rng), ny = noise(rng), nz = noise(rng);
      m += Eigen::Vector3d(nx, ny, nz);
    }
    p.measured_mm = m;
  }
  return d;
}

}  // namespace pivot::calib

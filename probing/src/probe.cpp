#include "pivot/probing/probe.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace pivot::probe {

std::optional<double> segment_sphere_entry(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                           const Eigen::Vector3d& centre, double d) {
  if (!(d >= 0.0)) d = 0.0;  // a (noisy) negative trigger distance cannot be reached
  const Eigen::Vector3d dir = p1 - p0;
  const Eigen::Vector3d w = p0 - centre;
  const double a = dir.squaredNorm();
  const double b = 2.0 * w.dot(dir);
  const double c = w.squaredNorm() - d * d;
  if (c < 0.0) return 0.0;                        // already inside: deflected at the start
  if (a == 0.0 || b >= 0.0) return std::nullopt;  // no motion, or not approaching
  const double disc = b * b - 4.0 * a * c;
  if (!(disc > 0.0)) return std::nullopt;  // misses, or only grazes (tangent)
  // Stable smaller root: q = (-b + sqrt(disc)) / 2 > 0, u = c / q.
  const double q = 0.5 * (-b + std::sqrt(disc));
  const double u = c / q;
  if (u > 1.0) return std::nullopt;
  return u;
}

ProbeSimulator::ProbeSimulator(const kin::MachineModel& actual, std::vector<SphereArtefact> artefacts, ProbeTool tool)
    : actual_(actual),
      artefacts_(std::move(artefacts)),
      tool_(tool),
      rng_(tool.seed),
      shift_(artefacts_.size(), Eigen::Vector3d::Zero()) {
  if (!(tool_.ball_radius_mm >= 0.0))
    throw std::invalid_argument("probe: ball radius must be >= 0 mm, got " + std::to_string(tool_.ball_radius_mm));
  if (!(tool_.sigma_mm >= 0.0))
    throw std::invalid_argument("probe: sigma must be >= 0 mm, got " + std::to_string(tool_.sigma_mm));
  for (const SphereArtefact& s : artefacts_)
    if (!(s.radius_mm > 0.0))
      throw std::invalid_argument("probe: artefact '" + s.name + "' radius must be > 0 mm, got " +
                                  std::to_string(s.radius_mm));
}

void ProbeSimulator::reseed(std::uint64_t seed) {
  tool_.seed = seed;
  rng_.seed(seed);
}

double ProbeSimulator::draw_normal() { return standard_normal(rng_); }

std::optional<double> ProbeSimulator::trigger(const kin::Joints& q0, const kin::Joints& q1, double tool_length_mm) {
  const std::optional<TriggerHit> hit = trigger_hit(q0, q1, tool_length_mm);
  if (!hit) return std::nullopt;
  return hit->u;
}

std::optional<TriggerHit> ProbeSimulator::trigger_hit(const kin::Joints& q0, const kin::Joints& q1,
                                                      double tool_length_mm) {
  const Eigen::Index n = actual_.axis_count();
  if (q0.size() != n || q1.size() != n)
    throw std::invalid_argument("probe: joints: expected " + std::to_string(n) + ", got " + std::to_string(q0.size()) +
                                " and " + std::to_string(q1.size()));
  const Eigen::Isometry3d T0 = kin::forward(actual_, q0, tool_length_mm);
  const Eigen::Vector3d p0 = T0.translation();
  const Eigen::Vector3d p1 = kin::forward(actual_, q1, tool_length_mm).translation();
  double pretravel = tool_.pretravel_mm;
  if (tool_.lobing_mm > 0.0 && (p1 - p0).norm() > 0.0) {
    // approach direction in the tool frame (z: tip -> spindle)
    const Eigen::Vector3d d = T0.linear().transpose() * (p1 - p0).normalized();
    const double sin2 = std::max(0.0, 1.0 - d.z() * d.z());
    const double phi = std::atan2(d.y(), d.x());
    pretravel += tool_.lobing_mm * sin2 * 0.5 * (1.0 + std::cos(3.0 * phi));
  }

  // Locate the contact noise-free first, so the draw count depends on the
  // geometry only (one draw per touch).
  int best = -1;
  double best_u = 0.0;
  for (size_t k = 0; k < artefacts_.size(); ++k) {
    const SphereArtefact& s = artefacts_[k];
    const double d = s.radius_mm + tool_.ball_radius_mm - pretravel;
    const std::optional<double> u = segment_sphere_entry(p0, p1, s.centre_table_mm + shift_[k], d);
    if (u && (best < 0 || *u < best_u)) {
      best = static_cast<int>(k);
      best_u = *u;
    }
  }
  if (best < 0) return std::nullopt;

  const SphereArtefact& s = artefacts_[static_cast<size_t>(best)];
  const double noise = tool_.sigma_mm > 0.0 ? tool_.sigma_mm * draw_normal() : 0.0;
  const double d = s.radius_mm + tool_.ball_radius_mm - pretravel + noise;
  const std::optional<double> u =
      noise == 0.0 ? std::optional<double>(best_u)
                   : segment_sphere_entry(p0, p1, s.centre_table_mm + shift_[static_cast<size_t>(best)], d);
  if (!u) return std::nullopt;

  TriggerHit hit;
  hit.u = *u;
  hit.artefact = best;
  hit.ball_centre_table_mm = p0 + *u * (p1 - p0);
  hit.trigger_distance_mm = d;
  hit.noise_mm = noise;
  hit.started_deflected = (*u == 0.0);
  return hit;
}

}  // namespace pivot::probe

#pragma once
// Virtual touch-trigger probe: where a G31 skip move fires against sphere
// artefacts placed in the TRUE machine. Pure math, no I/O, no printing.
//
// Frames (README "Frames and conventions"):
//   table : fixed to the rotary table; equal to the machine frame when every
//           rotary axis is at 0. Artefact centres and the stylus ball centre
//           are expressed here.
// Units: mm and rad.
//
// Geometry: the ball centre is the tool tip of kin::forward(actual, q,
// tool_length_mm), i.e. `tool_length_mm` is measured from the gauge point to
// the ball centre. While the rotaries are fixed, every link of the chains is
// a fixed rotation or a translation linear in its joint, so the ball centre
// moves on a straight line in the table frame and the contact is found
// exactly (a quadratic), not by sampling.

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pivot/kinematics/kinematics.hpp"
#include "pivot/kinematics/model.hpp"
#include "pivot/kinematics/random.hpp"

namespace pivot::probe {

/// A touch-trigger probe.
struct ProbeTool {
  /// Stylus ball radius (mm).
  double ball_radius_mm = 3.0;
  /// Ball-centre travel past first contact before the trigger fires (mm, >= 0
  /// in practice). The trigger distance from a sphere centre is
  /// R_sphere + ball_radius_mm - pretravel_mm + noise.
  double pretravel_mm = 0.0;
  /// Trigger-direction effect (lobing) of a kinematic touch-trigger probe:
  /// extra pretravel for a lateral approach, three-lobed about the stylus
  /// axis: pretravel_mm + lobing_mm * sin^2(theta) * (1 + cos(3 phi)) / 2,
  /// theta = angle between the approach direction and the stylus (0 for a
  /// move along the stylus towards its tip), phi = azimuth of the approach
  /// about the stylus from the tool frame's X (mm, >= 0; 0 = off).
  double lobing_mm = 0.0;
  /// 1-sigma repeatability of the trigger distance (mm); 0 = noise off.
  double sigma_mm = 0.0;
  /// Seed of the noise generator (std::mt19937_64 + own Box–Muller, so the
  /// sequence is identical on every platform and standard library).
  std::uint64_t seed = 1;
};

/// A calibrated sphere fixed to the table.
struct SphereArtefact {
  std::string name;
  /// Centre in the TABLE frame (= machine frame at all rotaries 0), mm.
  Eigen::Vector3d centre_table_mm = Eigen::Vector3d::Zero();
  /// Sphere radius (mm, > 0).
  double radius_mm = 0.0;
};

/// Details of one trigger.
struct TriggerHit {
  /// Fraction of the move in [0, 1] at which the trigger fires (0 only when
  /// the move starts already deflected, see ProbeSimulator::trigger).
  double u = 0.0;
  /// Index into ProbeSimulator::artefacts() of the artefact touched.
  int artefact = -1;
  /// Ball centre at the trigger, table frame (mm).
  Eigen::Vector3d ball_centre_table_mm = Eigen::Vector3d::Zero();
  /// Trigger distance used for this touch, centre to centre (mm), noise
  /// included: R_sphere + r_ball - pretravel + noise.
  double trigger_distance_mm = 0.0;
  /// The noise drawn for this touch (mm).
  double noise_mm = 0.0;
  /// True when the move started inside the trigger distance (u = 0).
  bool started_deflected = false;
};

/// Virtual probe on the true machine. Holds a copy of the machine model and
/// the artefacts; the only mutable state is the noise generator.
class ProbeSimulator {
 public:
  /// `actual`: the true machine (nominal + location errors). `artefacts`:
  /// spheres fixed to the table. Throws std::invalid_argument for a
  /// non-positive sphere radius, a negative ball radius or a negative sigma.
  ProbeSimulator(const kin::MachineModel& actual, std::vector<SphereArtefact> artefacts, ProbeTool tool);

  /// A G31 move from joints q0 to q1 (mm, rad; linear in every joint; the
  /// rotary joints must be equal in q0 and q1 — the caller guarantees it,
  /// only the line between the two end points is used). The ball centre is
  /// the tool tip kin::forward(actual, q, tool_length_mm) in the table frame.
  ///
  /// Returns the fraction u in (0, 1] at which the trigger fires: the first u
  /// where the ball centre is at the trigger distance
  /// D = R_sphere + r_ball - pretravel + noise from a sphere centre while
  /// approaching it (moving from outside towards it); over several artefacts
  /// the earliest wins. If the move STARTS inside D of an artefact (the
  /// stylus is already deflected) it fires at once: u = 0. nullopt when
  /// nothing is touched within the move (no contact, or moving away).
  ///
  /// Noise: the contact is first located with the noise-free D; only then is
  /// one normal deviate drawn (exactly one per call that finds a contact, none
  /// otherwise) and the line solved again with D + noise. If a noisy D makes
  /// the line miss within the move (a grazing touch, or a contact right at
  /// the end of the move), the result is nullopt (the draw is still used).
  /// Throws std::invalid_argument when q0/q1 sizes differ from the model.
  std::optional<double> trigger(const kin::Joints& q0, const kin::Joints& q1, double tool_length_mm);

  /// As trigger(), with the artefact touched and the ball centre.
  std::optional<TriggerHit> trigger_hit(const kin::Joints& q0, const kin::Joints& q1, double tool_length_mm);

  /// Restart the noise sequence from `seed`.
  void reseed(std::uint64_t seed);

  /// Where artefact `k` really is for the next trigger() calls, as a shift of
  /// its centre in the table frame (mm): effects the kinematic model lacks
  /// (error motions, drift, sag; kinematics/error_motions.hpp) move it.
  void set_shift(size_t k, const Eigen::Vector3d& shift_table_mm) { shift_.at(k) = shift_table_mm; }

  const kin::MachineModel& actual() const { return actual_; }
  const std::vector<SphereArtefact>& artefacts() const { return artefacts_; }
  const ProbeTool& tool() const { return tool_; }

 private:
  double draw_normal();

  kin::MachineModel actual_;
  std::vector<SphereArtefact> artefacts_;
  ProbeTool tool_;
  std::mt19937_64 rng_;
  std::vector<Eigen::Vector3d> shift_;
};

/// First u in [0, 1] where the point p(u) = p0 + u (p1 - p0) reaches distance
/// `d` from `centre` while approaching it (all in one frame, mm); 0 when
/// |p0 - centre| < d; nullopt when the segment does not get within d moving
/// towards the centre. Exposed for tests and for callers with their own
/// geometry.
std::optional<double> segment_sphere_entry(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                           const Eigen::Vector3d& centre, double d);

/// The project's one seeded Gaussian (kinematics/random.hpp): Box–Muller on a
/// std::mt19937_64, identical on every standard library.
using kin::standard_normal;

}  // namespace pivot::probe

#pragma once
// G31's skip signal from the virtual touch probe against a setup's sphere
// artefacts, on the true machine (probe::ProbeSimulator behind the
// interpreter's SkipSensor interface).

#include <optional>
#include <vector>

#include "pivot/interp/controller.hpp"
#include "pivot/kinematics/error_motions.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/machines/setup.hpp"
#include "pivot/probing/probe.hpp"

namespace pivot::sim {

/// The stylus ball centre is the probe's physical length from the gauge
/// point (the setup's, not the H value). The machine's error motions
/// (true_geometry.error_motions) move each sphere where
/// table_point_in_machine says it appears; time is the program's simulated
/// time, the approach direction of B and C the sign of their last change
/// between probing moves. `mc` must outlive the probe.
class VirtualProbe : public interp::SkipSensor {
 public:
  VirtualProbe(const machines::MachineConfig& mc, const machines::Setup& st);
  std::optional<double> trigger(const interp::Motion& m) override;

 private:
  void track(int axis, const kin::Joints& q, int& dir);
  double length_mm_;
  const machines::MachineConfig& mc_;
  std::vector<probe::SphereArtefact> spheres_;
  probe::ProbeSimulator sim_;
  int ib_, ic_;
  kin::MotionContext ctx_;
  kin::Joints last_;
};

}  // namespace pivot::sim

#include "pivot/sim/virtual_probe.hpp"

#include <cmath>

#include "pivot/kinematics/kinematics.hpp"

namespace pivot::sim {
namespace {

std::vector<probe::SphereArtefact> spheres_of(const machines::Setup& st) {
  std::vector<probe::SphereArtefact> out;
  for (const machines::SphereSpec& s : st.spheres) out.push_back({s.name, s.centre_mm, s.radius_mm});
  return out;
}

probe::ProbeTool tool_of(const machines::Setup& st) {
  probe::ProbeTool t;
  t.ball_radius_mm = st.probe.ball_radius_mm;
  t.pretravel_mm = st.probe.pretravel_mm;
  t.lobing_mm = st.probe.lobing_mm;
  t.sigma_mm = st.probe.sigma_mm;
  t.seed = st.probe.seed;
  return t;
}

}  // namespace

VirtualProbe::VirtualProbe(const machines::MachineConfig& mc, const machines::Setup& st)
    : length_mm_(st.probe.length_mm),
      mc_(mc),
      spheres_(spheres_of(st)),
      sim_(mc.actual, spheres_, tool_of(st)),
      ib_(mc.actual.find_axis("B")),
      ic_(mc.actual.find_axis("C")) {}

std::optional<double> VirtualProbe::trigger(const interp::Motion& m) {
  if (!mc_.error_motions.is_zero()) {
    track(ib_, m.start, ctx_.approach_b);
    track(ic_, m.start, ctx_.approach_c);
    last_ = m.start;
    ctx_.time_s = m.start_time_s;
    const Eigen::Isometry3d T = kin::machine_table<double>(mc_.actual, m.start);
    for (size_t k = 0; k < spheres_.size(); ++k) {
      const Eigen::Vector3d seen =
          kin::table_point_in_machine(mc_.actual, mc_.error_motions, m.start, spheres_[k].centre_table_mm, ctx_);
      sim_.set_shift(k, T.inverse() * seen - spheres_[k].centre_table_mm);
    }
  }
  return sim_.trigger(m.start, m.end, length_mm_);
}

void VirtualProbe::track(int axis, const kin::Joints& q, int& dir) {
  if (axis < 0 || last_.size() != q.size()) return;
  const double d = q(axis) - last_(axis);
  if (std::abs(d) > 1e-12) dir = d > 0 ? 1 : -1;
}

}  // namespace pivot::sim

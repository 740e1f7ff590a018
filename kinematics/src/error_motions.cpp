// Error motions on top of the location errors (see error_motions.hpp).

#include "pivot/kinematics/error_motions.hpp"

#include <cmath>
#include <stdexcept>

#include "chain_impl.hpp"

namespace pivot::kin {

double harmonic_value(const Harmonics& h, int first_order, double theta) {
  double v = 0.0;
  for (int k = 0; k < 2; ++k) {
    const double n = static_cast<double>(first_order + k);
    v += h.cos_coef[static_cast<size_t>(k)] * std::cos(n * theta) +
         h.sin_coef[static_cast<size_t>(k)] * std::sin(n * theta);
  }
  return v;
}

bool ErrorMotions::is_zero() const {
  return ea0b_rad == 0.0 && ec0b_rad == 0.0 && ea0c_rad == 0.0 && eb0c_rad == 0.0 && exx == 0.0 && eyy == 0.0 &&
         ezz == 0.0 && ec0y_rad == 0.0 && eb0z_rad == 0.0 && ea0z_rad == 0.0 && ebb_rad.is_zero() &&
         ecc_rad.is_zero() && exc_mm.is_zero() && eyc_mm.is_zero() && ezc_mm.is_zero() && reversal_b_rad == 0.0 &&
         reversal_c_rad == 0.0 && drift_mm_per_s.isZero(0.0) && sag_mm == 0.0;
}

namespace {

/// The two table rotaries (chain order) of a table-table machine, or throw.
void table_rotaries(const MachineModel& m, int& first, int& second) {
  first = second = -1;
  for (const int i : m.table_chain) {
    if (m.axes[static_cast<size_t>(i)].type != AxisType::Rotary) continue;
    if (first < 0)
      first = i;
    else if (second < 0)
      second = i;
  }
  if (first < 0 || second < 0) {
    std::string msg("table_point_in_machine: no two table rotaries in ");  // += : GCC 12 -Wrestrict
    msg += m.name;
    throw std::invalid_argument(msg);
  }
}

/// Index 0, 1, 2 of the principal axis nearest `d`.
int principal(const Eigen::Vector3d& d) {
  int k = 0;
  d.cwiseAbs().maxCoeff(&k);
  return k;
}

}  // namespace

Eigen::Vector3d table_point_in_machine(const MachineModel& actual, const ErrorMotions& em, const Joints& q,
                                       const Eigen::Vector3d& p_table, const MotionContext& ctx) {
  if (q.size() != actual.axis_count()) {
    std::string msg("table_point_in_machine: expected ");
    msg += std::to_string(actual.axis_count());
    msg += " joints, got ";
    msg += std::to_string(q.size());
    throw std::invalid_argument(msg);
  }
  int first = -1, second = -1;
  table_rotaries(actual, first, second);

  // Table chain with the rotary error motions inserted.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const int i : actual.table_chain) {
    const Axis& nominal_axis = actual.axes[static_cast<size_t>(i)];
    if (nominal_axis.type == AxisType::Linear) {
      T.translation() += T.linear() * (detail::linear_direction(nominal_axis) * (nominal_axis.sense * q(i)));
      continue;
    }
    Axis a = nominal_axis;  // short name: no heap
    double theta = q(i);
    if (i == first) {
      a.errors.epsilon_rad.x() += em.ea0b_rad;
      a.errors.epsilon_rad.z() += em.ec0b_rad;
      theta += harmonic_value(em.ebb_rad, kAngularFirstOrder, q(i)) + 0.5 * ctx.approach_b * em.reversal_b_rad;
    } else if (i == second) {
      a.errors.epsilon_rad.x() += em.ea0c_rad;
      a.errors.epsilon_rad.y() += em.eb0c_rad;
      theta += harmonic_value(em.ecc_rad, kAngularFirstOrder, q(i)) + 0.5 * ctx.approach_c * em.reversal_c_rad;
      const Eigen::Vector3d radial(harmonic_value(em.exc_mm, kRadialFirstOrder, q(i)),
                                   harmonic_value(em.eyc_mm, kRadialFirstOrder, q(i)),
                                   harmonic_value(em.ezc_mm, kRadialFirstOrder, q(i)));
      T.translation() += T.linear() * radial;
    }
    T = T * link_transform<double>(a, theta);
  }
  Eigen::Vector3d p = T * p_table;

  if (em.sag_mm != 0.0) {
    const Eigen::Vector3d g(0.0, 0.0, -1.0);
    const Eigen::Vector3d a = T.linear().col(2);
    p += em.sag_mm * (g - g.dot(a) * a);
  }
  p += em.drift_mm_per_s * ctx.time_s;

  // Linear axes: true travel directions (columns of A) against nominal (N).
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero(), N = Eigen::Matrix3d::Zero();
  bool seen[3] = {false, false, false};
  for (const int i : actual.tool_chain) {
    const Axis& a = actual.axes[static_cast<size_t>(i)];
    if (a.type != AxisType::Linear)
      throw std::invalid_argument("table_point_in_machine: a rotary axis on the tool chain");
    const Eigen::Vector3d d_nominal = detail::unit(a.direction);
    const int k = principal(d_nominal);
    if (seen[k]) throw std::invalid_argument("table_point_in_machine: two linear axes along one direction");
    seen[k] = true;
    Eigen::Vector3d squareness = Eigen::Vector3d::Zero();
    double scale = 0.0;
    if (k == 0) scale = em.exx;
    if (k == 1) {
      scale = em.eyy;
      squareness.z() = em.ec0y_rad;
    }
    if (k == 2) {
      scale = em.ezz;
      squareness.x() = em.ea0z_rad;
      squareness.y() = em.eb0z_rad;
    }
    A.col(k) = detail::error_rotation(squareness) * detail::linear_direction(a) * (a.sense * (1.0 + scale));
    N.col(k) = d_nominal * a.sense;
  }
  if (!(seen[0] && seen[1] && seen[2]))
    throw std::invalid_argument("table_point_in_machine: the tool chain needs linear X, Y and Z");
  return N * A.partialPivLu().solve(p);
}

}  // namespace pivot::kin

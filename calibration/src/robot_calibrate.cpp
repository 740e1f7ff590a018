#include "pivot/calibration/robot_calibrate.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "pivot/kinematics/least_squares.hpp"

namespace pivot::calib {

namespace rp = kin::robot_param;
namespace re = robot_effect;

const char* joint_source_name(JointSource s) { return s == JointSource::Measured ? "measured" : "commanded"; }

std::string robot_slot_name(int i) {
  if (i < rp::kCount) return kin::robot_param_name(i);
  if (i == re::kComplianceJ2) return "compliance.J2";
  if (i == re::kComplianceJ3) return "compliance.J3";
  if (i == re::kComplianceWrist) return "compliance.J4";
  if (i == re::kComplianceWrist + 1) return "compliance.J5";
  if (i >= re::kBacklash && i < re::kBacklash + 6) return "backlash.J" + std::to_string(i - re::kBacklash + 1);
  static const char* kXyz[3] = {"x", "y", "z"};
  if (i >= re::kDriftLinear && i < re::kDriftLinear + 3)
    return std::string("drift.linear.") + kXyz[i - re::kDriftLinear];
  if (i >= re::kDriftSettling && i < re::kDriftSettling + 3)
    return std::string("drift.settling.") + kXyz[i - re::kDriftSettling];
  if (i == re::kDriftSettling + 3) return "drift.settling.tau";
  return "?";
}

const std::vector<RobotEffectInfo>& robot_effects() {
  static const std::vector<RobotEffectInfo> kEffects = {
      {"compliance.J2", {re::kComplianceJ2}},
      {"compliance.J3", {re::kComplianceJ3}},
      {"compliance.wrist", {re::kComplianceWrist, re::kComplianceWrist + 1}},
      {"backlash",
       {re::kBacklash, re::kBacklash + 1, re::kBacklash + 2, re::kBacklash + 3, re::kBacklash + 4, re::kBacklash + 5}},
      {"drift.fixed", {}},
      {"drift.linear", {re::kDriftLinear, re::kDriftLinear + 1, re::kDriftLinear + 2}},
      {"drift.settling", {re::kDriftSettling, re::kDriftSettling + 1, re::kDriftSettling + 2, re::kDriftSettling + 3}},
  };
  return kEffects;
}

namespace {

const RobotEffectInfo* find_effect(const std::string& name) {
  for (const RobotEffectInfo& e : robot_effects())
    if (e.name == name) return &e;
  return nullptr;
}

double sgn(double v) { return v > 1e-9 ? 1.0 : (v < -1e-9 ? -1.0 : 0.0); }

}  // namespace

RobotPoseInput robot_pose_input(const RobotModel& m, const RobotPose& pose, const RobotPose* previous) {
  RobotPoseInput in;
  const std::array<double, 6>& q = m.joints == JointSource::Measured ? pose.q_deg : pose.q_cmd_deg;
  for (int i = 0; i < 6; ++i) in.q_rad(i) = q[static_cast<size_t>(i)] * M_PI / 180.0;
  const kin::RobotFrames f = kin::robot_frames(m.robot, in.q_rad);
  for (int i = 0; i < 6; ++i) {
    in.lever_wrist_mm(i) = kin::gravity_lever_mm(m.robot, f, i, f.origin[5]);
    in.lever_flange_mm(i) = kin::gravity_lever_mm(m.robot, f, i, f.origin[6]);
    in.approach(i) = 0.0;
    if (previous) {
      const std::array<double, 6>& qp = m.joints == JointSource::Measured ? previous->q_deg : previous->q_cmd_deg;
      in.approach(i) = sgn(q[static_cast<size_t>(i)] - qp[static_cast<size_t>(i)]);
    }
  }
  in.t = pose.seq - 1.0;
  if (m.drift_fixed) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (size_t j = 0; j < 3; ++j) {
      if (!pose.fixed_ok[j] || !m.fixed_ref_ok[j]) continue;
      const Eigen::Vector3d d = pose.fixed_mm[j] - m.fixed_ref_mm[j];
      if (d.norm() > m.fixed_gate_mm) continue;
      sum += d;
      ++n;
    }
    if (n > 0) in.drift_mm = sum / n;
    in.drift_readings = n;
  }
  return in;
}

namespace {

// The joint angles the geometry sees, effects included.
Eigen::Matrix<double, 6, 1> effective_q(const RobotVector& p, const RobotPoseInput& in) {
  Eigen::Matrix<double, 6, 1> q = in.q_rad;
  q(1) += p(re::kComplianceJ2) * in.lever_wrist_mm(1);
  q(2) += p(re::kComplianceJ3) * in.lever_wrist_mm(2);
  q(3) += p(re::kComplianceWrist) * in.lever_flange_mm(3);
  q(4) += p(re::kComplianceWrist + 1) * in.lever_flange_mm(4);
  for (int i = 0; i < 6; ++i) q(i) += p(re::kBacklash + i) * in.approach(i);
  return q;
}

Eigen::Vector3d tracker_drift(const RobotVector& p, const RobotPoseInput& in) {
  Eigen::Vector3d d = in.drift_mm;
  d += Eigen::Vector3d(p(re::kDriftLinear), p(re::kDriftLinear + 1), p(re::kDriftLinear + 2)) * in.t;
  const double tau = p(re::kDriftSettling + 3);
  if (tau > 0.0)
    d += Eigen::Vector3d(p(re::kDriftSettling), p(re::kDriftSettling + 1), p(re::kDriftSettling + 2)) *
         (1.0 - std::exp(-in.t / tau));
  return d;
}

kin::RobotParams<double> geometry(const RobotVector& p) { return p.head<rp::kCount>(); }

}  // namespace

Eigen::Vector3d robot_predict(const RobotModel& m, const RobotVector& p, const RobotPoseInput& in, int k) {
  return kin::robot_reflector(m.robot, geometry(p), effective_q(p, in), k) + tracker_drift(p, in);
}

void robot_predict_jacobian(const RobotModel& m, const RobotVector& p, const RobotPoseInput& in,
                            std::array<Eigen::Vector3d, 3>& pred, std::array<RobotJacobian, 3>& J) {
  kin::RobotPointJacobians g;
  kin::robot_reflector_jacobians(m.robot, geometry(p), effective_q(p, in), m.reflectors, g);
  const Eigen::Vector3d drift = tracker_drift(p, in);
  const double tau = p(re::kDriftSettling + 3);
  const double e = tau > 0.0 ? std::exp(-in.t / tau) : 1.0;
  const Eigen::Vector3d amp(p(re::kDriftSettling), p(re::kDriftSettling + 1), p(re::kDriftSettling + 2));
  for (size_t k = 0; k < 3; ++k) {
    if (!m.reflectors[k]) continue;
    pred[k] = g.p[k] + drift;
    RobotJacobian& Jk = J[k];
    Jk.setZero();
    Jk.leftCols<rp::kCount>() = g.J[k];
    const Eigen::Matrix<double, 3, 6>& dq = g.dq[k];
    Jk.col(re::kComplianceJ2) = dq.col(1) * in.lever_wrist_mm(1);
    Jk.col(re::kComplianceJ3) = dq.col(2) * in.lever_wrist_mm(2);
    Jk.col(re::kComplianceWrist) = dq.col(3) * in.lever_flange_mm(3);
    Jk.col(re::kComplianceWrist + 1) = dq.col(4) * in.lever_flange_mm(4);
    for (int i = 0; i < 6; ++i) Jk.col(re::kBacklash + i) = dq.col(i) * in.approach(i);
    Jk.block<3, 3>(0, re::kDriftLinear) = Eigen::Matrix3d::Identity() * in.t;
    if (tau > 0.0) {
      Jk.block<3, 3>(0, re::kDriftSettling) = Eigen::Matrix3d::Identity() * (1.0 - e);
      Jk.col(re::kDriftSettling + 3) = -amp * e * in.t / (tau * tau);
    }
  }
}

ErrorStats error_stats(std::vector<double> d) {
  ErrorStats s;
  s.n = static_cast<int>(d.size());
  if (d.empty()) return s;
  double ss = 0;
  for (double v : d) ss += v * v;
  s.rms_mm = std::sqrt(ss / static_cast<double>(d.size()));
  std::sort(d.begin(), d.end());
  s.max_mm = d.back();
  // p95: nearest rank.
  const size_t r = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(d.size())));
  s.p95_mm = d[std::max<size_t>(r, 1) - 1];
  return s;
}

namespace {

// Poses of one seq range, with their inputs under one model configuration.
struct PoseSet {
  std::vector<const RobotPose*> poses;
  std::vector<RobotPoseInput> inputs;
  int readings = 0;
};

PoseSet make_set(const RobotData& data, const RobotModel& m, int first, int last) {
  PoseSet s;
  const RobotPose* prev = nullptr;
  for (const RobotPose& p : data.poses) {
    // The approach sign needs the pose before in the run, fitted or not.
    const RobotPose* before = (prev && prev->seq == p.seq - 1) ? prev : nullptr;
    if (p.seq >= first && p.seq <= last) {
      s.poses.push_back(&p);
      s.inputs.push_back(robot_pose_input(m, p, before));
      for (size_t k = 0; k < 3; ++k)
        if (p.tool_ok[k] && m.reflectors[k]) ++s.readings;
    }
    prev = &p;
  }
  return s;
}

struct FitProblem {
  const RobotModel* model;
  const PoseSet* set;
  const std::vector<int>* free;
  int num_residuals() const { return 3 * set->readings; }
  RobotVector full(const Eigen::VectorXd& x) const {
    RobotVector p = model->p;
    for (size_t j = 0; j < free->size(); ++j) p((*free)[j]) = x(static_cast<Eigen::Index>(j));
    return p;
  }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    const RobotVector p = full(x);
    if (p(re::kDriftSettling + 3) < 0.0) return false;
    const kin::RobotParams<double> g = geometry(p);
    Eigen::Index row = 0;
    for (size_t i = 0; i < set->poses.size(); ++i) {
      const RobotPose& pose = *set->poses[i];
      const RobotPoseInput& in = set->inputs[i];
      const Eigen::Isometry3d T = kin::robot_flange(model->robot, g, effective_q(p, in));
      const Eigen::Vector3d drift = tracker_drift(p, in);
      for (int k = 0; k < 3; ++k) {
        if (!pose.tool_ok[static_cast<size_t>(k)] || !model->reflectors[static_cast<size_t>(k)]) continue;
        const Eigen::Vector3d t(g(rp::tool(k, 0)), g(rp::tool(k, 1)), g(rp::tool(k, 2)));
        r.segment<3>(row) = T * t + drift - pose.tool_mm[static_cast<size_t>(k)];
        row += 3;
      }
    }
    return true;
  }
  // Analytic dr/dx (robot_predict_jacobian), the free slots' columns.
  bool jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
    const RobotVector p = full(x);
    if (p(re::kDriftSettling + 3) < 0.0) return false;
    J.resize(num_residuals(), static_cast<Eigen::Index>(free->size()));
    std::array<Eigen::Vector3d, 3> pred;
    std::array<RobotJacobian, 3> Jp;
    Eigen::Index row = 0;
    for (size_t i = 0; i < set->poses.size(); ++i) {
      const RobotPose& pose = *set->poses[i];
      robot_predict_jacobian(*model, p, set->inputs[i], pred, Jp);
      for (size_t k = 0; k < 3; ++k) {
        if (!pose.tool_ok[k] || !model->reflectors[k]) continue;
        for (size_t j = 0; j < free->size(); ++j)
          J.block<3, 1>(row, static_cast<Eigen::Index>(j)) = Jp[k].col((*free)[j]);
        row += 3;
      }
    }
    return true;
  }
};

std::vector<double> distances(const RobotModel& m, const PoseSet& s, std::vector<Eigen::Vector3d>* per_pose = nullptr) {
  std::vector<double> d;
  d.reserve(static_cast<size_t>(s.readings));
  if (per_pose) per_pose->assign(s.poses.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < s.poses.size(); ++i) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (int k = 0; k < 3; ++k) {
      if (!s.poses[i]->tool_ok[static_cast<size_t>(k)] || !m.reflectors[static_cast<size_t>(k)]) continue;
      const Eigen::Vector3d e = robot_predict(m, m.p, s.inputs[i], k) - s.poses[i]->tool_mm[static_cast<size_t>(k)];
      d.push_back(e.norm());
      sum += e;
      ++n;
    }
    if (per_pose && n > 0) (*per_pose)[i] = sum / n;
  }
  return d;
}

double ssr(const RobotModel& m, const PoseSet& s) {
  double t = 0;
  for (double v : distances(m, s)) t += v * v;
  return t;
}

// FitProblem without jacobian(): kin::lsq then forms forward differences
// (the loop before the analytic Jacobian; RobotCalibrationOptions::
// analytic_jacobian = false, kept for the bench's before/after ratio).
template <class P>
struct WithoutJacobian {
  const P* prob;
  int num_residuals() const { return prob->num_residuals(); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const { return prob->residual(x, r); }
};

struct FitSettings {
  int max_iterations = 30;
  bool analytic = true;
};
FitSettings fit_settings(const RobotCalibrationOptions& o) { return {o.max_iterations, o.analytic_jacobian}; }

// dr/dx at x: analytic, or central differences (step 1e-6 max(1, |x_j|)).
Eigen::MatrixXd fit_jacobian(const FitProblem& prob, const Eigen::VectorXd& x, bool analytic) {
  const Eigen::Index m = prob.num_residuals(), n = x.size();
  Eigen::MatrixXd J(m, n);
  if (analytic) {
    prob.jacobian(x, J);
    return J;
  }
  Eigen::VectorXd rp_(m), rm_(m);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x(j)));
    Eigen::VectorXd xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    prob.residual(xp, rp_);
    prob.residual(xm, rm_);
    J.col(j) = (rp_ - rm_) / (2 * h);
  }
  return J;
}

// Initial registration: Kabsch of the nominal flange origins onto the
// measured reflector centroids (the reflectors sit ~0.1 m off the flange, a
// small fraction of the pose cloud's extent).
void initial_registration(RobotModel& m, const PoseSet& s) {
  std::vector<Eigen::Vector3d> a, b;
  RobotVector p0 = RobotVector::Zero();
  for (size_t i = 0; i < s.poses.size(); ++i) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    int n = 0;
    for (size_t k = 0; k < 3; ++k)
      if (s.poses[i]->tool_ok[k] && m.reflectors[k]) {
        c += s.poses[i]->tool_mm[k];
        ++n;
      }
    if (n == 0) continue;
    a.push_back(kin::robot_flange(m.robot, geometry(p0), s.inputs[i].q_rad).translation());
    b.push_back(c / n);
  }
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ca += a[i];
    cb += b[i];
  }
  ca /= static_cast<double>(a.size());
  cb /= static_cast<double>(b.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) H += (a[i] - ca) * (b[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  const Eigen::Vector3d t = cb - R * ca;
  // R = Rz(rz) Ry(ry) Rx(rx)
  m.p(0) = t.x();
  m.p(1) = t.y();
  m.p(2) = t.z();
  m.p(4) = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  m.p(3) = std::atan2(R(2, 1), R(2, 2));
  m.p(5) = std::atan2(R(1, 0), R(0, 0));
}

std::vector<int> base_and_tool(const RobotModel& m) {
  std::vector<int> v = {0, 1, 2, 3, 4, 5};
  for (int k = 0; k < 3; ++k)
    if (m.reflectors[static_cast<size_t>(k)])
      for (int a = 0; a < 3; ++a) v.push_back(rp::tool(k, a));
  return v;
}

Identifiability identify(const RobotModel& m, const PoseSet& s, double tol, bool analytic) {
  Identifiability id;
  std::vector<int> cand = base_and_tool(m);
  const size_t n_forced = cand.size();
  for (int i = rp::kLink; i < rp::kTool; ++i) cand.push_back(i);
  id.candidates = static_cast<int>(cand.size());
  FitProblem prob{&m, &s, &cand};
  Eigen::VectorXd x(static_cast<Eigen::Index>(cand.size()));
  for (size_t j = 0; j < cand.size(); ++j) x(static_cast<Eigen::Index>(j)) = m.p(cand[j]);
  Eigen::MatrixXd J = fit_jacobian(prob, x, analytic);
  Eigen::VectorXd norms(J.cols());
  for (Eigen::Index j = 0; j < J.cols(); ++j) {
    norms(j) = J.col(j).norm();
    if (norms(j) > 0) J.col(j) /= norms(j);
  }
  {
    Eigen::BDCSVD<Eigen::MatrixXd> svd(J);
    for (Eigen::Index k = 0; k < svd.singularValues().size(); ++k)
      id.singular_values.push_back(svd.singularValues()(k));
  }
  // Greedy Gram-Schmidt in the order base, tool, J1..J6: keep a column when
  // what is left of it after projection on the kept ones is above tol.
  Eigen::MatrixXd Q(J.rows(), 0);
  std::vector<Eigen::Index> kept_cols;
  for (size_t j = 0; j < cand.size(); ++j) {
    Eigen::VectorXd c = J.col(static_cast<Eigen::Index>(j));
    if (norms(static_cast<Eigen::Index>(j)) == 0) {
      id.dropped.push_back({cand[j], {}, "no effect on any reading"});
      continue;
    }
    Eigen::VectorXd r = c;
    if (Q.cols() > 0) {
      r -= Q * (Q.transpose() * r);
      r -= Q * (Q.transpose() * r);  // re-orthogonalise
    }
    if (r.norm() > tol || j < n_forced) {
      Q.conservativeResize(Eigen::NoChange, Q.cols() + 1);
      Q.col(Q.cols() - 1) = r / r.norm();
      kept_cols.push_back(static_cast<Eigen::Index>(j));
      id.kept.push_back(cand[j]);
      continue;
    }
    // Dropped: express it by the kept columns (physical units).
    Eigen::MatrixXd K(J.rows(), static_cast<Eigen::Index>(kept_cols.size()));
    for (size_t q = 0; q < kept_cols.size(); ++q) K.col(static_cast<Eigen::Index>(q)) = J.col(kept_cols[q]);
    const Eigen::VectorXd beta = K.colPivHouseholderQr().solve(c);
    std::vector<std::pair<int, double>> by;
    for (size_t q = 0; q < kept_cols.size(); ++q) {
      const double coef =
          beta(static_cast<Eigen::Index>(q)) * norms(static_cast<Eigen::Index>(j)) / norms(kept_cols[q]);
      if (std::abs(beta(static_cast<Eigen::Index>(q))) > 1e-3) by.push_back({cand[kept_cols[q]], coef});
    }
    std::sort(by.begin(), by.end(), [&](const auto& a, const auto& b) {
      // Largest normalised contribution first.
      auto w = [&](int slot) {
        for (size_t q = 0; q < kept_cols.size(); ++q)
          if (cand[kept_cols[q]] == slot) return std::abs(beta(static_cast<Eigen::Index>(q)));
        return 0.0;
      };
      return w(a.first) > w(b.first);
    });
    if (by.size() > 4) by.resize(4);
    bool base = false, tool = false, joint = false;
    for (const auto& [slot, coef] : by) {
      (void)coef;
      if (slot < rp::kLink)
        base = true;
      else if (slot >= rp::kTool)
        tool = true;
      else
        joint = true;
    }
    std::string why = base && !tool && !joint    ? "absorbed by the base registration"
                      : tool && !base && !joint  ? "absorbed by the tool reflector offsets"
                      : (base || tool) && !joint ? "absorbed by base and tool together"
                      : !base && !tool ? "a combination of kept joint parameters (parallel or intersecting axes)"
                                       : "a combination of kept joint, base and tool parameters";
    id.dropped.push_back({cand[j], by, why});
  }
  id.rank = static_cast<int>(id.kept.size());
  {
    Eigen::MatrixXd K(J.rows(), static_cast<Eigen::Index>(kept_cols.size()));
    for (size_t q = 0; q < kept_cols.size(); ++q) K.col(static_cast<Eigen::Index>(q)) = J.col(kept_cols[q]);
    Eigen::BDCSVD<Eigen::MatrixXd> svd(K);
    const Eigen::VectorXd& sv = svd.singularValues();
    id.condition_number = sv(sv.size() - 1) > 0 ? sv(0) / sv(sv.size() - 1) : INFINITY;
  }
  return id;
}

struct FitOutcome {
  ErrorStats stats;
  double ssr = 0;
  int readings = 0;
  std::vector<double> sigma;  // per free slot
};

FitOutcome fit(RobotModel& m, const PoseSet& s, const std::vector<int>& free, const FitSettings& fs, bool want_sigma) {
  FitProblem prob{&m, &s, &free};
  Eigen::VectorXd x(static_cast<Eigen::Index>(free.size()));
  for (size_t j = 0; j < free.size(); ++j) x(static_cast<Eigen::Index>(j)) = m.p(free[j]);
  kin::lsq::Options o;
  o.max_iterations = fs.max_iterations;
  o.function_tolerance = 1e-10;
  o.parameter_tolerance = 1e-10;
  o.differences = kin::lsq::Differences::Forward;
  o.linear_solver = kin::lsq::LinearSolver::Svd;
  o.rank_tolerance = 1e-10;
  if (fs.analytic)
    kin::lsq::solve(prob, x, o);
  else
    kin::lsq::solve(WithoutJacobian<FitProblem>{&prob}, x, o);
  m.p = prob.full(x);
  FitOutcome out;
  std::vector<double> d = distances(m, s);
  for (double v : d) out.ssr += v * v;
  out.readings = static_cast<int>(d.size());
  out.stats = error_stats(std::move(d));
  if (want_sigma && !free.empty()) {
    const Eigen::MatrixXd J = fit_jacobian(prob, x, fs.analytic);
    const double dof = std::max(1.0, static_cast<double>(J.rows() - J.cols()));
    const double s2 = out.ssr / dof;
    // Columns differ by orders of magnitude (mm, rad, rad/mm, poses): invert
    // the column-normalised normal matrix, then undo the scaling.
    Eigen::VectorXd D(J.cols());
    for (Eigen::Index j = 0; j < J.cols(); ++j) D(j) = std::max(J.col(j).norm(), 1e-300);
    const Eigen::MatrixXd Js = J * D.cwiseInverse().asDiagonal();
    const Eigen::MatrixXd Cs = (Js.transpose() * Js).completeOrthogonalDecomposition().pseudoInverse();
    for (Eigen::Index j = 0; j < Cs.rows(); ++j) out.sigma.push_back(std::sqrt(std::max(0.0, Cs(j, j) * s2)) / D(j));
  }
  return out;
}

double bic(double ssr_v, int residuals, int params) {
  const double n = residuals;
  return n * std::log(std::max(ssr_v, 1e-300) / n) + params * std::log(n);
}

void set_fixed_reference(RobotModel& m, const RobotData& data, int first, int last) {
  for (size_t j = 0; j < 3; ++j) {
    std::array<std::vector<double>, 3> v;
    for (const RobotPose& p : data.poses)
      if (p.seq >= first && p.seq <= last && p.fixed_ok[j])
        for (int a = 0; a < 3; ++a) v[static_cast<size_t>(a)].push_back(p.fixed_mm[j](a));
    m.fixed_ref_ok[j] = v[0].size() >= 3;
    if (!m.fixed_ref_ok[j]) continue;
    for (int a = 0; a < 3; ++a) {
      std::vector<double>& w = v[static_cast<size_t>(a)];
      std::nth_element(w.begin(), w.begin() + static_cast<long>(w.size() / 2), w.end());
      m.fixed_ref_mm[j](a) = w[w.size() / 2];
    }
  }
}

void apply_effect(RobotModel& m, const std::string& name, const RobotData& data, int first, int last) {
  m.effects.push_back(name);
  if (name == "drift.fixed") {
    m.drift_fixed = true;
    set_fixed_reference(m, data, first, last);
  }
  if (name == "drift.settling") m.p(re::kDriftSettling + 3) = 100.0;  // start: 100 poses
}

std::vector<int> free_slots(const RobotModel& m, const std::vector<int>& geometry_kept) {
  std::vector<int> f = geometry_kept;
  for (const std::string& e : m.effects)
    if (const RobotEffectInfo* info = find_effect(e))
      for (int s : info->slots) f.push_back(s);
  return f;
}

double normal_sf2(double z) { return std::erfc(z / std::sqrt(2.0)); }

std::vector<StudyFactor> study(const RobotModel& m, const PoseSet& s) {
  std::vector<Eigen::Vector3d> res;
  distances(m, s, &res);
  const size_t n = res.size();
  std::vector<StudyFactor> out;
  if (n < 12) return out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& r : res) mean += r;
  mean /= static_cast<double>(n);
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& r : res) var += (r - mean).cwiseAbs2();
  const Eigen::Vector3d sd = (var / static_cast<double>(n - 1)).cwiseSqrt();
  auto factor = [&](const std::string& name, auto value, int bins) {
    StudyFactor f;
    f.name = name;
    std::vector<std::pair<double, size_t>> v;
    for (size_t i = 0; i < n; ++i) v.push_back({value(i), i});
    std::sort(v.begin(), v.end());
    if (bins == 2) {  // a sign: split at 0
      StudyBin neg, pos;
      neg.lo = -1;
      neg.hi = 0;
      pos.lo = 0;
      pos.hi = 1;
      for (const auto& [x, i] : v) {
        StudyBin& b = x < 0 ? neg : pos;
        if (x == 0) continue;
        b.mean_um += res[i] * 1000;
        b.rms_um += res[i].squaredNorm() * 1e6;
        ++b.n;
      }
      f.bins = {neg, pos};
    } else {
      for (int b = 0; b < bins; ++b) {
        const size_t lo = n * static_cast<size_t>(b) / static_cast<size_t>(bins),
                     hi = n * static_cast<size_t>(b + 1) / static_cast<size_t>(bins);
        StudyBin sb;
        sb.lo = v[lo].first;
        sb.hi = v[hi - 1].first;
        for (size_t q = lo; q < hi; ++q) {
          sb.mean_um += res[v[q].second] * 1000;
          sb.rms_um += res[v[q].second].squaredNorm() * 1e6;
          ++sb.n;
        }
        f.bins.push_back(sb);
      }
    }
    int tests = 0;
    for (size_t b = 0; b < f.bins.size(); ++b) {
      StudyBin& sb = f.bins[b];
      if (sb.n == 0) continue;
      sb.mean_um /= sb.n;
      sb.rms_um = std::sqrt(sb.rms_um / sb.n);
      for (int a = 0; a < 3; ++a) {
        ++tests;
        const double z = std::abs(sb.mean_um(a) / 1000 - mean(a)) / (sd(a) / std::sqrt(static_cast<double>(sb.n)));
        if (z > f.max_z) {
          f.max_z = z;
          f.worst_bin = static_cast<int>(b);
        }
      }
    }
    f.p_corrected = std::min(1.0, normal_sf2(f.max_z) * tests);
    out.push_back(f);
  };
  for (int j = 0; j < 6; ++j)
    factor(
        "q" + std::to_string(j + 1) + "_deg", [&](size_t i) { return s.inputs[i].q_rad(j) * 180.0 / M_PI; }, 12);
  factor(
      "gravity.lever.J2_mm", [&](size_t i) { return s.inputs[i].lever_wrist_mm(1); }, 8);
  factor(
      "gravity.lever.J3_mm", [&](size_t i) { return s.inputs[i].lever_wrist_mm(2); }, 8);
  factor(
      "wrist.lever.J5_mm", [&](size_t i) { return s.inputs[i].lever_flange_mm(4); }, 8);
  factor(
      "seq", [&](size_t i) { return s.inputs[i].t + 1; }, 10);
  for (int j = 0; j < 6; ++j)
    factor(
        "approach.J" + std::to_string(j + 1), [&](size_t i) { return s.inputs[i].approach(j); }, 2);
  return out;
}

// The local-structure tests along the study's continuous factors.
LocalScanReport local_study(const RobotModel& m, const PoseSet& s) {
  std::vector<Eigen::Vector3d> res;
  distances(m, s, &res);
  std::vector<LocalFactor> f;
  auto add = [&](const std::string& name, auto value) {
    LocalFactor lf{name, {}};
    for (size_t i = 0; i < s.inputs.size(); ++i) lf.value.push_back(value(s.inputs[i]));
    f.push_back(std::move(lf));
  };
  for (int j = 0; j < 6; ++j)
    add("q" + std::to_string(j + 1) + "_deg", [j](const RobotPoseInput& in) { return in.q_rad(j) * 180.0 / M_PI; });
  add("gravity.lever.J2_mm", [](const RobotPoseInput& in) { return in.lever_wrist_mm(1); });
  add("gravity.lever.J3_mm", [](const RobotPoseInput& in) { return in.lever_wrist_mm(2); });
  add("wrist.lever.J5_mm", [](const RobotPoseInput& in) { return in.lever_flange_mm(4); });
  add("seq", [](const RobotPoseInput& in) { return in.t + 1; });
  return local_scan(f, res);
}

}  // namespace

ErrorStats fit_robot_model(const RobotData& data, int first, int last, const std::vector<int>& free_slots_in,
                           RobotModel& model, int max_iterations) {
  const PoseSet s = make_set(data, model, first, last);
  return fit(model, s, free_slots_in, FitSettings{max_iterations, true}, false).stats;
}

ErrorStats predict_robot(const RobotModel& model, const RobotData& data, std::vector<RobotPrediction>& out) {
  out.clear();
  const PoseSet s = make_set(data, model, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  std::vector<double> d;
  for (size_t i = 0; i < s.poses.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      if (!s.poses[i]->tool_ok[static_cast<size_t>(k)] || !model.reflectors[static_cast<size_t>(k)]) continue;
      RobotPrediction pr;
      pr.seq = s.poses[i]->seq;
      pr.reflector = k + 1;
      pr.predicted_mm = robot_predict(model, model.p, s.inputs[i], k);
      pr.measured_mm = s.poses[i]->tool_mm[static_cast<size_t>(k)];
      pr.error_mm = (pr.predicted_mm - pr.measured_mm).norm();
      d.push_back(pr.error_mm);
      out.push_back(pr);
    }
  return error_stats(std::move(d));
}

bool calibrate_robot(const RobotData& data, const kin::SerialRobot& robot, const RobotCalibrationOptions& o,
                     RobotCalibrationReport& rep, RobotModel& model, std::vector<Diagnostic>& diagnostics) {
  rep = RobotCalibrationReport{};
  rep.poses = static_cast<int>(data.poses.size());
  RobotModel base;
  base.robot = robot;
  for (size_t k = 0; k < 3; ++k)
    for (const RobotPose& p : data.poses) base.reflectors[k] = base.reflectors[k] || p.tool_ok[k];
  const PoseSet fit0 = make_set(data, base, o.fit_first, o.fit_last);
  const PoseSet val0 = make_set(data, base, o.validation_first, o.validation_last);
  rep.fit_poses = static_cast<int>(fit0.poses.size());
  rep.validation_poses = static_cast<int>(val0.poses.size());
  if (rep.fit_poses < 30) {
    diagnostics.push_back(Diagnostic{SourceLocation{data.file, 0, 0},
                                     "only " + std::to_string(rep.fit_poses) + " poses in the fit range " +
                                         std::to_string(o.fit_first) + "-" + std::to_string(o.fit_last) +
                                         "; need >= 30",
                                     "", Severity::Error});
    return false;
  }

  // Instrument: the tool reflectors' mutual distances (a rigid triangle).
  {
    double pooled = 0;
    int pooled_n = 0;
    for (int a = 0; a < 3; ++a) {
      const size_t i = static_cast<size_t>(a), j = static_cast<size_t>((a + 1) % 3);
      std::vector<double> d;
      for (const RobotPose& p : data.poses)
        if (p.tool_ok[i] && p.tool_ok[j]) d.push_back((p.tool_mm[i] - p.tool_mm[j]).norm());
      if (d.size() < 3) continue;
      const double mu = std::accumulate(d.begin(), d.end(), 0.0) / static_cast<double>(d.size());
      double v = 0;
      for (double x : d) v += (x - mu) * (x - mu);
      v /= static_cast<double>(d.size() - 1);
      rep.mutual_distance_sigma_um[i] = std::sqrt(v) * 1000;
      pooled += v;
      ++pooled_n;
    }
    // A distance of two points with independent per-axis noise s has
    // variance ~2 s^2 along the line: the per-point 1-sigma is sigma_d / sqrt2.
    rep.noise_floor_um = pooled_n ? std::sqrt(pooled / pooled_n / 2.0) * 1000 : 0;
    RobotModel ref = base;
    set_fixed_reference(ref, data, o.fit_first, o.fit_last);
    std::vector<double> w;
    for (const RobotPose& p : data.poses)
      for (size_t j = 0; j < 3; ++j)
        if (p.fixed_ok[j] && ref.fixed_ref_ok[j]) {
          const double d = (p.fixed_mm[j] - ref.fixed_ref_mm[j]).norm();
          if (d > ref.fixed_gate_mm)
            ++rep.fixed_rejected;
          else
            w.push_back(d * 1000);
        }
    if (!w.empty()) {
      std::sort(w.begin(), w.end());
      rep.fixed_drift_median_um = w[w.size() / 2];
      rep.fixed_drift_p95_um = w[std::min(w.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(w.size())))];
    }
    double ss = 0;
    int n = 0;
    for (const RobotPose& p : data.poses)
      for (size_t j = 0; j < 6; ++j) {
        ss += (p.q_deg[j] - p.q_cmd_deg[j]) * (p.q_deg[j] - p.q_cmd_deg[j]);
        ++n;
      }
    rep.joint_cmd_vs_read_rms_deg = n ? std::sqrt(ss / n) : 0;
  }

  // Steps 0-1 for each joint source: registration, then identifiable geometry.
  struct SourceRun {
    RobotModel m;
    Identifiability id;
    RobotStep reg, geo;
  };
  auto run_source = [&](JointSource js) {
    SourceRun r;
    r.m = base;
    r.m.joints = js;
    const PoseSet fs = make_set(data, r.m, o.fit_first, o.fit_last);
    const PoseSet vs = make_set(data, r.m, o.validation_first, o.validation_last);
    initial_registration(r.m, fs);
    const std::vector<int> bt = base_and_tool(r.m);
    FitOutcome f = fit(r.m, fs, bt, fit_settings(o), false);
    r.reg = {"nominal + registration", static_cast<int>(bt.size()), f.stats, error_stats(distances(r.m, vs))};
    r.id = identify(r.m, fs, o.rank_tolerance, o.analytic_jacobian);
    f = fit(r.m, fs, r.id.kept, fit_settings(o), false);
    r.geo = {"+ identifiable geometry", static_cast<int>(r.id.kept.size()), f.stats, error_stats(distances(r.m, vs))};
    return r;
  };
  std::vector<JointSource> sources;
  if (o.joints)
    sources = {*o.joints};
  else
    sources = {JointSource::Measured, JointSource::Commanded};
  std::optional<SourceRun> best;
  for (JointSource js : sources) {
    SourceRun r = run_source(js);
    rep.joint_source_validation[js == JointSource::Measured ? 0 : 1] = r.geo.validation;
    if (!best || r.geo.validation.rms_mm < best->geo.validation.rms_mm) best = std::move(r);
  }
  rep.joints = best->m.joints;
  rep.identifiability = best->id;
  rep.steps.push_back(best->reg);
  rep.steps.push_back(best->geo);
  RobotModel cur = best->m;
  const std::vector<int>& kept = best->id.kept;

  {
    const PoseSet fs = make_set(data, cur, o.fit_first, o.fit_last);
    const PoseSet vs = make_set(data, cur, o.validation_first, o.validation_last);
    rep.study_before = study(cur, vs.poses.empty() ? fs : vs);
    rep.local_before = local_study(cur, vs.poses.empty() ? fs : vs);
  }

  // Forward selection of effects on the validation poses.
  std::vector<std::string> pool;
  for (const RobotEffectInfo& e : robot_effects())
    if (o.candidates.empty() || std::find(o.candidates.begin(), o.candidates.end(), e.name) != o.candidates.end())
      pool.push_back(e.name);
  double cur_val = rep.steps.back().validation.rms_mm;
  double cur_bic = 0;
  {
    const PoseSet fs = make_set(data, cur, o.fit_first, o.fit_last);
    cur_bic = bic(ssr(cur, fs), 3 * fs.readings, static_cast<int>(free_slots(cur, kept).size()));
  }
  for (int round = 1; !pool.empty() && rep.validation_poses > 0; ++round) {
    int best_i = -1;
    RobotModel best_m;
    RobotStep best_step;
    double best_bic = 0;
    for (size_t c = 0; c < pool.size(); ++c) {
      RobotModel t = cur;
      apply_effect(t, pool[c], data, o.fit_first, o.fit_last);
      const PoseSet fs = make_set(data, t, o.fit_first, o.fit_last);
      const PoseSet vs = make_set(data, t, o.validation_first, o.validation_last);
      const std::vector<int> fr = free_slots(t, kept);
      FitOutcome f = fit(t, fs, fr, fit_settings(o), true);
      const ErrorStats vstat = error_stats(distances(t, vs));
      const double b = bic(f.ssr, 3 * f.readings, static_cast<int>(fr.size()));
      RobotEffectTrial tr;
      tr.name = pool[c];
      tr.round = round;
      tr.delta_bic = b - cur_bic;
      tr.validation_rms_mm = vstat.rms_mm;
      if (const RobotEffectInfo* info = find_effect(pool[c]))
        for (int slot : info->slots) {
          tr.slots.push_back(robot_slot_name(slot));
          tr.value.push_back(t.p(slot));
          const auto it = std::find(fr.begin(), fr.end(), slot);
          tr.sigma.push_back(f.sigma.empty() ? 0.0 : f.sigma[static_cast<size_t>(it - fr.begin())]);
        }
      const bool passes = vstat.rms_mm <= cur_val * (1.0 - o.min_validation_gain) && tr.delta_bic <= o.max_delta_bic;
      rep.trials.push_back(tr);
      if (passes && (best_i < 0 || vstat.rms_mm < best_step.validation.rms_mm)) {
        best_i = static_cast<int>(c);
        best_m = t;
        best_step = {"+ " + pool[c], static_cast<int>(fr.size()), f.stats, vstat};
        best_bic = b;
      }
    }
    if (best_i < 0) break;
    for (RobotEffectTrial& tr : rep.trials)
      if (tr.round == round && tr.name == pool[static_cast<size_t>(best_i)]) tr.accepted = true;
    cur = best_m;
    cur_val = best_step.validation.rms_mm;
    cur_bic = best_bic;
    rep.steps.push_back(best_step);
    pool.erase(pool.begin() + best_i);
    // drift.linear and drift.settling describe the same channel: one of them.
    if (cur.effects.back() == "drift.linear" || cur.effects.back() == "drift.settling")
      pool.erase(std::remove_if(pool.begin(), pool.end(),
                                [](const std::string& e) { return e == "drift.linear" || e == "drift.settling"; }),
                 pool.end());
  }
  {
    const PoseSet fs = make_set(data, cur, o.fit_first, o.fit_last);
    const PoseSet vs = make_set(data, cur, o.validation_first, o.validation_last);
    rep.study_after = study(cur, vs.poses.empty() ? fs : vs);
    rep.local_after = local_study(cur, vs.poses.empty() ? fs : vs);
  }

  // Distance-only identification (no registration) vs position-based.
  if (o.distance_comparison && rep.validation_poses > 1) {
    RobotModel pos = best->m;  // geometry step, position-based
    const PoseSet fs = make_set(data, pos, o.fit_first, o.fit_last);
    const PoseSet vs = make_set(data, pos, o.validation_first, o.validation_last);
    struct DistProblem {
      const RobotModel* m;
      const PoseSet* s;
      const std::vector<int>* free;
      std::vector<std::array<int, 3>> pairs;  // pose a, pose b, reflector
      int num_residuals() const { return static_cast<int>(pairs.size()); }
      bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
        RobotVector p = m->p;
        for (size_t j = 0; j < free->size(); ++j) p((*free)[j]) = x(static_cast<Eigen::Index>(j));
        for (size_t i = 0; i < pairs.size(); ++i) {
          const auto& [a, b, k] = pairs[i];
          const Eigen::Vector3d pa = robot_predict(*m, p, s->inputs[static_cast<size_t>(a)], k),
                                pb = robot_predict(*m, p, s->inputs[static_cast<size_t>(b)], k);
          const double meas = (s->poses[static_cast<size_t>(a)]->tool_mm[static_cast<size_t>(k)] -
                               s->poses[static_cast<size_t>(b)]->tool_mm[static_cast<size_t>(k)])
                                  .norm();
          r(static_cast<Eigen::Index>(i)) = (pa - pb).norm() - meas;
        }
        return true;
      }
      // d|pa - pb| = u . (dpa - dpb), u the unit predicted difference.
      bool jacobian(const Eigen::VectorXd& x, Eigen::MatrixXd& J) const {
        RobotVector p = m->p;
        for (size_t j = 0; j < free->size(); ++j) p((*free)[j]) = x(static_cast<Eigen::Index>(j));
        std::vector<std::array<Eigen::Vector3d, 3>> pred(s->poses.size());
        std::vector<std::array<RobotJacobian, 3>> Jp(s->poses.size());
        for (size_t i = 0; i < s->poses.size(); ++i) robot_predict_jacobian(*m, p, s->inputs[i], pred[i], Jp[i]);
        J.resize(num_residuals(), static_cast<Eigen::Index>(free->size()));
        for (size_t i = 0; i < pairs.size(); ++i) {
          const size_t a = static_cast<size_t>(pairs[i][0]), b = static_cast<size_t>(pairs[i][1]),
                       k = static_cast<size_t>(pairs[i][2]);
          const Eigen::Vector3d d = pred[a][k] - pred[b][k];
          const Eigen::Vector3d u = d.norm() > 0 ? Eigen::Vector3d(d / d.norm()) : Eigen::Vector3d::Zero();
          for (size_t j = 0; j < free->size(); ++j)
            J(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
                u.dot(Jp[a][k].col((*free)[j]) - Jp[b][k].col((*free)[j]));
        }
        return true;
      }
    };
    auto pairs_of = [&](const PoseSet& s) {
      std::vector<std::array<int, 3>> v;
      for (size_t i = 0; i + 1 < s.poses.size(); ++i)
        for (int k = 0; k < 3; ++k)
          if (pos.reflectors[static_cast<size_t>(k)] && s.poses[i]->tool_ok[static_cast<size_t>(k)] &&
              s.poses[i + 1]->tool_ok[static_cast<size_t>(k)])
            v.push_back({static_cast<int>(i), static_cast<int>(i + 1), k});
      return v;
    };
    std::vector<int> dfree;
    for (int s : kept)
      if (s >= rp::kLink) dfree.push_back(s);
    DistProblem fp{&pos, &fs, &dfree, pairs_of(fs)};
    DistProblem vp{&pos, &vs, &dfree, pairs_of(vs)};
    rep.distance.pairs_fit = static_cast<int>(fp.pairs.size());
    rep.distance.pairs_validation = static_cast<int>(vp.pairs.size());
    auto dist_rms = [&](const DistProblem& pr, const RobotModel& mm) {
      DistProblem q = pr;
      q.m = &mm;
      std::vector<int> none;
      q.free = &none;
      Eigen::VectorXd r(q.num_residuals());
      q.residual(Eigen::VectorXd(0), r);
      return r.size() ? std::sqrt(r.squaredNorm() / static_cast<double>(r.size())) : 0.0;
    };
    rep.distance.position_based_distance_rms_mm = dist_rms(vp, pos);
    rep.distance.position_based_validation = best->geo.validation;
    // Start the distance-only fit from nominal geometry (tool offsets from
    // the registration step: distances alone fix them only up to the base).
    RobotModel dm = base;
    dm.joints = pos.joints;
    dm.p.head<rp::kLink>() = pos.p.head<rp::kLink>();
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) dm.p(rp::tool(k, a)) = best->m.p(rp::tool(k, a));
    {
      RobotModel reg = base;
      reg.joints = pos.joints;
      initial_registration(reg, fs);
      fit(reg, fs, base_and_tool(reg), fit_settings(o), false);
      dm.p = reg.p;
    }
    DistProblem dp{&dm, &fs, &dfree, fp.pairs};
    Eigen::VectorXd x(static_cast<Eigen::Index>(dfree.size()));
    for (size_t j = 0; j < dfree.size(); ++j) x(static_cast<Eigen::Index>(j)) = dm.p(dfree[j]);
    kin::lsq::Options lo;
    lo.max_iterations = o.max_iterations;
    lo.linear_solver = kin::lsq::LinearSolver::Svd;
    lo.rank_tolerance = 1e-8;
    lo.differences = kin::lsq::Differences::Forward;
    if (o.analytic_jacobian)
      kin::lsq::solve(dp, x, lo);
    else
      kin::lsq::solve(WithoutJacobian<DistProblem>{&dp}, x, lo);
    for (size_t j = 0; j < dfree.size(); ++j) dm.p(dfree[j]) = x(static_cast<Eigen::Index>(j));
    rep.distance.rank = static_cast<int>(dfree.size());
    rep.distance.distance_only_distance_rms_mm = dist_rms(vp, dm);
    // Positions need a frame: register the base only (6 parameters).
    std::vector<int> b6 = {0, 1, 2, 3, 4, 5};
    fit(dm, fs, b6, fit_settings(o), false);
    rep.distance.distance_only_validation = error_stats(distances(dm, vs));
  }

  // The chosen configuration refitted on every pose given.
  model = cur;
  int first = std::numeric_limits<int>::max(), last = 0;
  for (const RobotPose& p : data.poses) {
    first = std::min(first, p.seq);
    last = std::max(last, p.seq);
  }
  if (model.drift_fixed) set_fixed_reference(model, data, first, last);
  const PoseSet all = make_set(data, model, first, last);
  const std::vector<int> ffree = free_slots(model, kept);
  const FitOutcome ff = fit(model, all, ffree, fit_settings(o), true);
  rep.final_fit = ff.stats;
  for (size_t j = kept.size(); j < ffree.size(); ++j)
    rep.final_estimates.push_back({robot_slot_name(ffree[j]), model.p(ffree[j]), ff.sigma[j]});
  rep.final_poses = static_cast<int>(all.poses.size());
  rep.final_effects = model.effects;
  return true;
}

}  // namespace pivot::calib

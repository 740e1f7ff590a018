#include "pivot/probing/errormap.hpp"
#include "pivot/kinematics/units.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <numbers>

#include "pivot/kinematics/kinematics.hpp"

namespace pivot::probe {

namespace {
constexpr double kRadPerDeg = kin::units::kRadPerDeg;
constexpr const char* kForm = "b_deg,c_deg,x_mm,y_mm,z_mm,radius_mm[,t_s]";

bool fail(std::vector<Diagnostic>& d, const std::string& file, int line, int column, std::string msg) {
  d.push_back(Diagnostic{SourceLocation{file, line, column}, std::move(msg), "", Severity::Error});
  return false;
}
}  // namespace

bool parse_probe_log(const std::vector<std::string>& lines, const std::string& file, std::vector<ProbeCycle>& out,
                     std::vector<Diagnostic>& diagnostics) {
  out.clear();
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string l = lines[i];
    const int line = static_cast<int>(i + 1);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (l.empty() || l[0] == '#') continue;
    std::vector<std::pair<std::string, size_t>> fields;  // text, 1-based column
    for (size_t pos = 0;;) {
      const size_t end = l.find(',', pos);
      fields.emplace_back(l.substr(pos, (end == std::string::npos ? l.size() : end) - pos), pos + 1);
      if (end == std::string::npos) break;
      pos = end + 1;
    }
    if (fields.size() != 6 && fields.size() != 7)
      return fail(diagnostics, file, line, 1,
                  std::to_string(fields.size()) + " fields, expected 6 or 7 (" + kForm + ")");
    std::array<double, 7> v{};
    for (size_t k = 0; k < fields.size(); ++k) {
      std::string f = fields[k].first;
      size_t col = fields[k].second;
      while (!f.empty() && f.front() == ' ') {
        f.erase(f.begin());
        ++col;
      }
      while (!f.empty() && f.back() == ' ') f.pop_back();
      const char* b = f.data();
      const auto r = std::from_chars(b, b + f.size(), v[k]);
      if (f.empty() || r.ec != std::errc() || r.ptr != b + f.size() || !std::isfinite(v[k]))
        return fail(diagnostics, file, line, static_cast<int>(col),
                    "field " + std::to_string(k + 1) + " '" + f + "' is not a number (probe log: " + kForm + ")");
    }
    out.push_back(ProbeCycle{v[0], v[1], Eigen::Vector3d(v[2], v[3], v[4]), v[5], v[6], line});
  }
  if (out.size() < 4)
    return fail(diagnostics, file, 0, 0,
                std::to_string(out.size()) + " probing cycles; a map needs the reference and at least 3 indexations");
  return true;
}

bool reduce_map(const std::vector<ProbeCycle>& cycles, ReportFrame frame, const kin::MachineModel& nominal,
                const kin::MachineModel& belief, const Eigen::Vector3d& work_origin_mm, const Eigen::Vector3d& dB,
                const Eigen::Vector3d& dC, MapReduction& m, std::string& error) {
  m = MapReduction{};
  const int ib = nominal.find_axis("B"), ic = nominal.find_axis("C");
  if (ib < 0 || ic < 0 || cycles.size() < 4) {
    error = "an error map needs a machine with B and C and at least 3 indexations after the reference";
    return false;
  }
  bool c_moves = false, b_moves = false;
  for (size_t i = 2; i < cycles.size(); ++i) {
    c_moves = c_moves || std::abs(cycles[i].c_deg - cycles[1].c_deg) > 1e-6;
    b_moves = b_moves || std::abs(cycles[i].b_deg - cycles[1].b_deg) > 1e-6;
  }
  if (c_moves == b_moves) {
    error = std::string("a map moves exactly one rotary axis (here ") + (c_moves ? "both B and C" : "neither") + ")";
    return false;
  }
  m.moving_axis = c_moves ? 'C' : 'B';
  // The reference at B = C = 0: every mode's frame agrees with the work frame there.
  const Eigen::Vector3d S0 = cycles.front().centre_mm;
  std::vector<double> b_rad, c_rad;
  std::vector<Eigen::Vector3d> closed;
  const Eigen::Vector3d dBxz(dB.x(), 0, dB.z()), dCxy(dC.x(), dC.y(), 0);
  for (size_t i = 1; i < cycles.size(); ++i) {
    const ProbeCycle& cy = cycles[i];
    kin::Joints q = kin::Joints::Zero(nominal.axis_count());
    q(ib) = cy.b_deg * kRadPerDeg;
    q(ic) = cy.c_deg * kRadPerDeg;
    const Eigen::Matrix3d R = kin::machine_table<double>(nominal, q).linear();
    // program frame -> machine frame (M), and where the mode expects the reference centre
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    Eigen::Vector3d expected = R * S0;
    if (frame == ReportFrame::Table) {
      M = R;
      expected = S0;
    } else if (frame == ReportFrame::Feature) {
      const Eigen::Matrix3d F = kin::tool_axis_frame(R.transpose() * Eigen::Vector3d::UnitZ());
      M = R * F;
      expected = F.transpose() * S0;
    }
    const Eigen::Vector3d e = M * (cy.centre_mm - expected);
    m.b_deg.push_back(cy.b_deg);
    m.c_deg.push_back(cy.c_deg);
    m.error_mm.push_back(e);
    m.t_s.push_back(cy.t_s);
    b_rad.push_back(q(ib));
    c_rad.push_back(q(ic));
    const Eigen::Matrix3d Ry = rot_y(q(ib)), Rz = rot_z(q(ic));
    closed.push_back((Eigen::Matrix3d::Identity() - Ry) * dBxz + Ry * (Eigen::Matrix3d::Identity() - Rz) * dCxy);
    // where the belief puts the reference centre + the error = the measured centre
    m.centre_machine_mm.push_back(kin::machine_table<double>(belief, q) * Eigen::Vector3d(work_origin_mm + S0) + e);
  }
  m.dist_from_mean_mm = distance_from_mean(m.error_mm);
  const Eigen::Vector3d normal =
      c_moves ? Eigen::Vector3d(rot_y(b_rad.front()) * Eigen::Vector3d::UnitZ()) : Eigen::Vector3d::UnitY();
  m.circle = fit_circle(m.error_mm, normal);
  m.closed_form = fit_circle(closed, normal);
  m.estimate = estimate_bc_location(b_rad, c_rad, m.error_mm);
  return true;
}

}  // namespace pivot::probe

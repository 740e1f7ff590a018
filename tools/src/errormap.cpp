// `pivot errormap` (see errormap.hpp).
//
// JSON report, schema "pivot errormap v1" (µm, deg; vectors in the machine
// frame, i.e. m_true - m_belief of the sphere centre, SCIENCE.md §1):
//   { "schema": "pivot errormap v1", "setup": path, "machine": name,
//     "stored": { "g54_mm": [x,y,z], "p1970x_mm": {"B": [..], "C": [..]},
//                 "g54_minus_p1970x_um": [dx, dy, dz] },   // vs the single point the page implies
//     "modes": { "<mode>": { "pivot_source": "G54" | "P1970x",
//       "maps": { "<n>": {
//         "moving_axis": "C" | "B", "points": n,
//         "b_deg": [...], "c_deg": [...],
//         "error_um": [[x,y,z], ...],              // each indexation's error vector
//         "dist_from_mean_um": [...],              // the seed's Figure 4 metric
//         "radius_um": r, "circle_rms_um": s,      // LSE eccentric circle, plane normal to the moving axis
//         "closed_form_radius_um": r0,             // the same fit of e = (I-Ry)dB + Ry(I-Rz)dC
//         "estimates": { "dx0b_um": v|null, "dz0b_um": .., "dx0c_um": .., "dy0c_um": ..,
//                        "sigma_um": {...}, "rank": k } } } } },
//     "comparison": { "<n>": { "g54_group_radius_um", "p1970x_group_radius_um",
//                              "difference_um", "closed_form_difference_um" } },
//     "explanation": [ text, ... ] }

#include "pivot/app/errormap.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <numeric>
#include <ostream>
#include <sstream>

#include "pivot/app/output.hpp"
#include "pivot/app/params_cli.hpp"
#include "pivot/app/post.hpp"
#include "pivot/app/run.hpp"
#include "pivot/app/svg_plot.hpp"
#include "pivot/calibration/probe_csv.hpp"
#include "pivot/kinematics/kinematics.hpp"
#include "pivot/machines/setup.hpp"
#include "pivot/offsets/store.hpp"
#include "pivot/params/store.hpp"
#include "pivot/probing/errormap.hpp"
#include "pivot/probing/fit.hpp"

namespace pivot::app {
namespace {

namespace fs = std::filesystem;
constexpr double kUm = 1000.0;
constexpr double kDeg = std::numbers::pi / 180.0;

struct MapResult {
  int map = 0;
  probe::MapReduction r;
};

struct ModeResult {
  std::string mode;
  bool g54 = true;
  std::vector<MapResult> maps;
};

std::string jnum(double v, int decimals = 4) { return json_fixed(v, decimals); }
std::string jvec(const Eigen::Vector3d& v, double scale = 1.0) {
  return fmt::format("[{}, {}, {}]", jnum(v.x() * scale), jnum(v.y() * scale), jnum(v.z() * scale));
}

fs::path make_work_dir() {
  static int counter = 0;
  fs::path d = fs::temp_directory_path() / fmt::format("pivot-errormap-{}-{}", ::getpid(), counter++);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

Eigen::Vector3d pivot_of(const std::vector<std::pair<std::string, Eigen::Vector3d>>& v, const std::string& name) {
  for (const auto& [n, p] : v)
    if (n == name) return p;
  return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
}

}  // namespace

namespace {

/// The pivots of the test: the true lines (the setup's, else the true
/// geometry's), the stored page (P1970x) and G54, and the one point the page
/// implies (eq. 10).
struct TestPivots {
  Eigen::Vector3d tB, tC, pB, pC, g54, p_single;
};

/// false (with the message) when the setup cannot be tested.
bool test_pivots(const ErrormapRequest& rq, const machines::Setup& st, int ib, int ic,
                 const machines::StoredPivots& stored, TestPivots& p, std::ostream& err) {
  p.tB = pivot_of(st.true_pivots_mm, "B").allFinite()
             ? pivot_of(st.true_pivots_mm, "B")
             : Eigen::Vector3d(st.machine.actual.axes[static_cast<size_t>(ib)].point +
                               st.machine.actual.axes[static_cast<size_t>(ib)].errors.delta_mm);
  p.tC = pivot_of(st.true_pivots_mm, "C").allFinite()
             ? pivot_of(st.true_pivots_mm, "C")
             : Eigen::Vector3d(st.machine.actual.axes[static_cast<size_t>(ic)].point +
                               st.machine.actual.axes[static_cast<size_t>(ic)].errors.delta_mm);
  p.pB = pivot_of(stored.p1970x_mm, "B");
  p.pC = pivot_of(stored.p1970x_mm, "C");
  if (!p.pB.allFinite() || !p.pC.allFinite()) {
    err << rq.setup.string() << ": error: stored_before.p1970x_mm needs B and C\n";
    return false;
  }
  p.g54 = stored.g54_mm;
  p.p_single = Eigen::Vector3d(p.pC.x(), p.pC.y(), p.pB.z());  // the one point the page implies (eq. 10)
  return true;
}

/// The controller's files for the test in `work` (offsets: G54 + H; params:
/// P1970x); false with the message.
bool commission_work_copy(const ErrormapRequest& rq, const machines::Setup& st, const machines::StoredPivots& stored,
                          const fs::path& work, fs::path& offsets_file, fs::path& params_file, std::ostream& err) {
  const kin::MachineModel& nominal = st.machine.nominal;
  offsets::Store store = interp::make_store(nominal);
  for (int k = 0; k < 3; ++k)
    store.set_work(offsets::kG54, nominal.find_axis(std::string(1, static_cast<char>('X' + k))), stored.g54_mm(k));
  store.tool(st.probe.tool).h_geometry_mm = st.probe.length_mm;
  std::vector<Diagnostic> wd;
  offsets_file = work / "offsets";
  params_file = work / "params";
  const params::Source src{rq.setup.string() + " (stored before + test change)", utc_timestamp()};
  params::Store ps = params::Store::from_machine(nominal, params::Source{"machine file", utc_timestamp()});
  kin::MachineModel lines = nominal;  // the stored per-axis pivots
  for (const auto& [name, point] : stored.p1970x_mm)
    lines.axes[static_cast<size_t>(lines.find_axis(name))].point = point;
  // The work copy is commissioned from the setup the way an operator does
  // it: PWE on, the page written, PWE off (all logged with the setup).
  const params::Source operator_src{"pivot errormap: commissioning the work copy from " + rq.setup.string(), src.time,
                                    params::Origin::Operator};
  int failed = 0;
  (void)ps.set_pwe(true, operator_src);
  const params::WriteStatus w = params::write_table_pivots(ps, lines, src, failed);
  (void)ps.set_pwe(false, operator_src);
  if (w != params::WriteStatus::Ok) {
    err << "error: " << params::Store::explain(w, failed) << '\n';
    return false;
  }
  if (!store.save(offsets_file, wd) || !ps.save(params_file, wd)) {
    for (const Diagnostic& d : wd) err << format(d) << '\n';
    return false;
  }
  return true;
}

/// The probe log of one map in one mode: read from --logs, or the program
/// run on the virtual machine (its DPRNT lines; written to --write-logs).
/// 0, else the exit code.
int map_log(const ErrormapRequest& rq, const machines::Setup& st, const std::string& stem,
            const std::optional<fs::path>& offsets_file, const std::optional<fs::path>& params_file,
            std::vector<std::string>& lines, std::string& log_name, std::ostream& err) {
  if (rq.logs_in) {
    const fs::path lp = *rq.logs_in / (stem + ".log");
    log_name = lp.string();
    std::ifstream in(lp);
    if (!in) {
      err << lp.string() << ": error: cannot open probe log\n";
      return 1;
    }
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return 0;
  }
  RunRequest run;
  run.program = st.programs_dir / (stem + ".nc");
  run.setup = rq.setup;
  run.offsets = offsets_file;
  run.params = params_file;
  run.save_offsets = false;
  run.quiet = true;
  run.dprnt_lines = &lines;
  log_name = run.program.string() + " (DPRNT)";
  std::ostringstream run_out;
  const int code = run_program(run, run_out, err);
  if (code != 0) return code;
  if (rq.logs_out) {
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    std::vector<Diagnostic> wd;
    fs::create_directories(*rq.logs_out);
    if (!offsets::atomic_write(*rq.logs_out / (stem + ".log"), text, wd)) {
      for (const Diagnostic& d : wd) err << format(d) << '\n';
      return 1;
    }
  }
  return 0;
}

/// Every map of one mode: its log parsed and reduced. 0, else the exit code.
int reduce_mode(const ErrormapRequest& rq, const machines::Setup& st, int ib, int ic, const TestPivots& p,
                const std::optional<fs::path>& offsets_file, const std::optional<fs::path>& params_file, ModeResult& mr,
                std::ostream& err) {
  const kin::MachineModel& nominal = st.machine.nominal;
  const Eigen::Vector3d bB = mr.g54 ? p.g54 : p.pB, bC = mr.g54 ? p.g54 : p.pC;  // believed pivots
  const Eigen::Vector3d dB = p.tB - bB, dC = p.tC - bC;
  kin::MachineModel belief = nominal;  // what the mode computes with
  belief.axes[static_cast<size_t>(ib)].point = bB;
  belief.axes[static_cast<size_t>(ic)].point = bC;
  double t_offset = 0;
  for (int map : rq.maps) {
    const std::string stem = fmt::format("map{}_{}", map, mr.mode);
    std::vector<std::string> lines;
    std::string log_name;
    if (const int code = map_log(rq, st, stem, offsets_file, params_file, lines, log_name, err)) return code;
    std::vector<probe::ProbeCycle> cycles;
    std::vector<Diagnostic> ld;
    if (!probe::parse_probe_log(lines, log_name, cycles, ld)) {
      for (const Diagnostic& d : ld) err << format(d) << '\n';
      return 1;
    }
    MapResult m;
    m.map = map;
    const probe::ReportFrame frame = mr.mode == "rtcp" ? probe::ReportFrame::Table
                                     : mr.mode == "tw" ? probe::ReportFrame::Feature
                                                       : probe::ReportFrame::MachineParallel;
    std::string error;
    if (!probe::reduce_map(cycles, frame, nominal, belief, p.g54, dB, dC, m.r, error)) {
      err << log_name << ": error: " << error << '\n';
      return 1;
    }
    for (double& t : m.r.t_s) t += t_offset;
    t_offset += cycles.back().t_s + 60.0;  // maps run one after the other, a minute apart
    mr.maps.push_back(std::move(m));
  }
  return 0;
}

/// Per map: g54 radius, p1970x radius, their closed forms (mean per group).
using Comparison = std::map<int, std::array<double, 4>>;

Comparison compare_groups(const std::vector<int>& maps, const std::vector<ModeResult>& results) {
  Comparison cmp;
  for (int map : maps) {
    double sums[4] = {0, 0, 0, 0};
    int n[2] = {0, 0};
    for (const ModeResult& mr : results)
      for (const MapResult& m : mr.maps)
        if (m.map == map) {
          const int g = mr.g54 ? 0 : 1;
          sums[g] += m.r.circle.radius_mm * kUm;
          sums[2 + g] += m.r.closed_form.radius_mm * kUm;
          ++n[g];
        }
    cmp[map] = {n[0] ? sums[0] / n[0] : NAN, n[1] ? sums[1] / n[1] : NAN, n[0] ? sums[2] / n[0] : NAN,
                n[1] ? sums[3] / n[1] : NAN};
  }
  return cmp;
}

std::vector<std::string> explanation(const TestPivots& p) {
  const Eigen::Vector3d diff_um = (p.g54 - p.p_single) * kUm;
  std::vector<std::string> out;
  out.push_back(fmt::format(
      "G54 - P1970x single point = ({:.1f}, {:.1f}, {:.1f}) um: the G54 modes put both rotary lines through G54, the "
      "P1970x modes use one line per axis",
      diff_um.x(), diff_um.y(), diff_um.z()));
  out.push_back(
      fmt::format("C sweeps (maps 1-3) see the C line in x, y: |dC_xy| = {:.1f} um with G54, {:.1f} um with P1970x",
                  Eigen::Vector2d(p.tC.x() - p.g54.x(), p.tC.y() - p.g54.y()).norm() * kUm,
                  Eigen::Vector2d(p.tC.x() - p.pC.x(), p.tC.y() - p.pC.y()).norm() * kUm));
  out.push_back(
      fmt::format("B sweeps (map 4) see the B line in x, z: |dB_xz| = {:.1f} um with G54, {:.1f} um with P1970x (G54 y "
                  "does not show)",
                  Eigen::Vector2d(p.tB.x() - p.g54.x(), p.tB.z() - p.g54.z()).norm() * kUm,
                  Eigen::Vector2d(p.tB.x() - p.pB.x(), p.tB.z() - p.pB.z()).norm() * kUm));
  return out;
}

/// One map's object of the JSON report.
std::string map_json(const MapResult& m, bool last) {
  auto list = [](const std::vector<double>& v, int dec) {
    std::string s = "[";
    for (size_t t = 0; t < v.size(); ++t) s += (t ? ", " : "") + jnum(v[t], dec);
    return s + "]";
  };
  std::string ev = "[";
  for (size_t t = 0; t < m.r.error_mm.size(); ++t) ev += (t ? ", " : "") + jvec(m.r.error_mm[t], kUm);
  ev += "]";
  auto est = [&](const std::optional<probe::Estimated>& x) {
    return x ? jnum(x->value_mm * kUm) : std::string("null");
  };
  auto sig = [&](const std::optional<probe::Estimated>& x) {
    return x && x->std_uncertainty_mm ? jnum(*x->std_uncertainty_mm * kUm) : std::string("null");
  };
  std::string j = fmt::format("        \"{}\": {{\n", m.map);
  j += fmt::format("          \"moving_axis\": \"{}\", \"points\": {},\n", std::string(1, m.r.moving_axis),
                   m.r.error_mm.size());
  j += fmt::format("          \"b_deg\": {},\n          \"c_deg\": {},\n", list(m.r.b_deg, 3), list(m.r.c_deg, 3));
  j += fmt::format("          \"error_um\": {},\n", ev);
  std::vector<double> dist_um;
  for (double x : m.r.dist_from_mean_mm) dist_um.push_back(x * kUm);
  j += fmt::format("          \"dist_from_mean_um\": {},\n", list(dist_um, 4));
  j += fmt::format("          \"radius_um\": {}, \"circle_rms_um\": {}, \"closed_form_radius_um\": {},\n",
                   jnum(m.r.circle.radius_mm * kUm), jnum(m.r.circle.rms_mm * kUm),
                   jnum(m.r.closed_form.radius_mm * kUm));
  j += fmt::format(
      "          \"estimates\": {{\"dx0b_um\": {}, \"dz0b_um\": {}, \"dx0c_um\": {}, \"dy0c_um\": {}, "
      "\"sigma_um\": "
      "{{\"dx0b\": {}, \"dz0b\": {}, \"dx0c\": {}, \"dy0c\": {}}}, \"rank\": {}}}\n",
      est(m.r.estimate.dx0b), est(m.r.estimate.dz0b), est(m.r.estimate.dx0c), est(m.r.estimate.dy0c),
      sig(m.r.estimate.dx0b), sig(m.r.estimate.dz0b), sig(m.r.estimate.dx0c), sig(m.r.estimate.dy0c),
      m.r.estimate.rank);
  j += fmt::format("        }}{}\n", last ? "" : ",");
  return j;
}

/// The report, schema "pivot errormap v1" (top of this file).
std::string errormap_json(const ErrormapRequest& rq, const machines::Setup& st, const TestPivots& p,
                          const std::vector<ModeResult>& results, const Comparison& cmp,
                          const std::vector<std::string>& explained) {
  const Eigen::Vector3d diff_um = (p.g54 - p.p_single) * kUm;
  std::string j = "{\n  \"schema\": \"pivot errormap v1\",\n";
  j += fmt::format("  \"setup\": {},\n  \"machine\": {},\n", json_string(rq.setup.string()),
                   json_string(st.machine.name));
  j += fmt::format(
      "  \"stored\": {{\"g54_mm\": {}, \"p1970x_mm\": {{\"B\": {}, \"C\": {}}}, \"g54_minus_p1970x_um\": {}}},\n",
      jvec(p.g54), jvec(p.pB), jvec(p.pC), jvec(diff_um));
  j += "  \"modes\": {\n";
  for (size_t k = 0; k < results.size(); ++k) {
    const ModeResult& mr = results[k];
    j += fmt::format("    {}: {{\n      \"pivot_source\": \"{}\",\n      \"maps\": {{\n", json_string(mr.mode),
                     mr.g54 ? "G54" : "P1970x");
    for (size_t i = 0; i < mr.maps.size(); ++i) j += map_json(mr.maps[i], i + 1 == mr.maps.size());
    j += fmt::format("      }}\n    }}{}\n", k + 1 < results.size() ? "," : "");
  }
  j += "  },\n  \"comparison\": {\n";
  size_t ci = 0;
  for (const auto& [map, v] : cmp) {
    j += fmt::format(
        "    \"{}\": {{\"g54_group_radius_um\": {}, \"p1970x_group_radius_um\": {}, \"difference_um\": {}, "
        "\"closed_form_difference_um\": {}}}{}\n",
        map, jnum(v[0]), jnum(v[1]), jnum(v[0] - v[1]), jnum(v[2] - v[3]), ++ci < cmp.size() ? "," : "");
  }
  j += "  },\n  \"explanation\": [";
  for (size_t i = 0; i < explained.size(); ++i) j += (i ? ", " : "") + json_string(explained[i]);
  j += "]\n}\n";
  return j;
}

/// probe-sphere v1 per mode, for pivot calibrate; false with the message.
bool write_probe_sphere(const ErrormapRequest& rq, const machines::Setup& st, const TestPivots& p,
                        const std::vector<ModeResult>& results, std::ostream& err) {
  fs::create_directories(*rq.probe_sphere_out);
  for (const ModeResult& mr : results) {
    calib::ProbeData d;
    d.header.machine =
        fmt::format("{} (pivot errormap {}, mode {})", st.machine.name, rq.setup.filename().string(), mr.mode);
    d.header.nominal_b_pivot_mm = mr.g54 ? p.g54 : p.pB;
    d.header.nominal_c_pivot_mm = mr.g54 ? p.g54 : p.pC;
    d.header.probe_sigma_um = st.probe.sigma_mm * kUm;
    long seq = 0;
    for (const MapResult& m : mr.maps)
      for (size_t i = 0; i < m.r.error_mm.size(); ++i) {
        calib::ProbePoint pt;
        pt.seq = seq++;
        pt.t_s = m.r.t_s[i];
        pt.b_rad = m.r.b_deg[i] * kDeg;
        pt.c_rad = m.r.c_deg[i] * kDeg;
        pt.measured_mm = m.r.centre_machine_mm[i];
        d.points.push_back(pt);
      }
    const std::string t = calib::write_probe_csv(d, 6);
    std::vector<Diagnostic> wd;
    if (!offsets::atomic_write(*rq.probe_sphere_out / ("probe_sphere_" + mr.mode + ".csv"), t, wd)) {
      for (const Diagnostic& dg : wd) err << format(dg) << '\n';
      return false;
    }
  }
  return true;
}

/// One mode's series of map `m` in Figure 4 (distance from the map average)
/// and Figure 5 (the LSE circle in the plane normal to the moving axis).
void plot_series(const ModeResult& mr, const MapResult& m, plot::Chart& c4, plot::Chart& c5) {
  std::vector<double> dist_um;
  for (double x : m.r.dist_from_mean_mm) dist_um.push_back(x * kUm);
  plot::Series s4{mr.mode, {}, dist_um, true, true};
  for (size_t i = 0; i < dist_um.size(); ++i) s4.x.push_back(static_cast<double>(i + 1));
  c4.series.push_back(s4);
  const Eigen::Vector3d nrm = m.r.circle.normal;
  Eigen::Vector3d u = (std::abs(nrm.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ());
  u = (u - u.dot(nrm) * nrm).normalized();
  const Eigen::Vector3d v = nrm.cross(u);
  plot::Series pts{mr.mode, {}, {}, false, true};
  for (const Eigen::Vector3d& e : m.r.error_mm) {
    pts.x.push_back((e - m.r.circle.centre).dot(u) * kUm);
    pts.y.push_back((e - m.r.circle.centre).dot(v) * kUm);
  }
  plot::Series circ{fmt::format("{} r = {:.1f} um", mr.mode, m.r.circle.radius_mm * kUm), {}, {}, true, false};
  for (int t = 0; t <= 72; ++t) {
    circ.x.push_back(m.r.circle.radius_mm * kUm * std::cos(t * 5 * kDeg));
    circ.y.push_back(m.r.circle.radius_mm * kUm * std::sin(t * 5 * kDeg));
  }
  c5.series.push_back(pts);
  c5.series.push_back(circ);
}

/// Figures 4 and 5 as SVG in --plots; false with the message.
bool write_plots(const ErrormapRequest& rq, const std::vector<ModeResult>& results, std::ostream& err) {
  fs::create_directories(*rq.plots_dir);
  std::vector<plot::Chart> fig4, fig5;
  for (int map : rq.maps) {
    plot::Chart c4{fmt::format("Error map {}: distance from the map average", map),
                   "indexation",
                   "distance from average (um)",
                   {},
                   false};
    plot::Chart c5{fmt::format("Error map {}: LSE circle (plane normal to the moving axis)", map),
                   "in-plane u (um)",
                   "in-plane v (um)",
                   {},
                   true};
    for (const ModeResult& mr : results)
      for (const MapResult& m : mr.maps)
        if (m.map == map) plot_series(mr, m, c4, c5);
    fig4.push_back(c4);
    fig5.push_back(c5);
  }
  for (const auto& [name, charts] :
       {std::pair<std::string, const std::vector<plot::Chart>*>{"figure4_distance_from_mean.svg", &fig4},
        {"figure5_lse_circles.svg", &fig5}}) {
    std::vector<Diagnostic> wd;
    if (!offsets::atomic_write(*rq.plots_dir / name, plot::render_svg(*charts, 2, 520, 380), wd)) {
      for (const Diagnostic& d : wd) err << format(d) << '\n';
      return false;
    }
  }
  return true;
}

void print_errormap_summary(const ErrormapRequest& rq, const std::vector<ModeResult>& results, Comparison& cmp,
                            const std::vector<std::string>& explained, std::ostream& out) {
  out << fmt::format("error maps of {} ({} modes x {} maps), LSE eccentric-circle radius um (closed form):\n",
                     rq.setup.string(), results.size(), rq.maps.size());
  out << fmt::format("{:>6}", "map");
  for (const ModeResult& mr : results) out << fmt::format("  {:>22}", mr.mode + (mr.g54 ? " (G54)" : " (P1970x)"));
  out << fmt::format("  {:>12}\n", "G54-P1970x");
  for (int map : rq.maps) {
    out << fmt::format("{:>6}", map);
    for (const ModeResult& mr : results)
      for (const MapResult& m : mr.maps)
        if (m.map == map)
          out << fmt::format("  {:>10.3f} ({:>9.3f})", m.r.circle.radius_mm * kUm, m.r.closed_form.radius_mm * kUm);
    out << fmt::format("  {:>12.3f}\n", cmp[map][0] - cmp[map][1]);
  }
  for (const std::string& e : explained) out << e << '\n';
  if (rq.json) out << "json     " << rq.json->string() << '\n';
  if (rq.plots_dir)
    out << "plots    " << rq.plots_dir->string() << "/figure4_distance_from_mean.svg, figure5_lse_circles.svg\n";
}

}  // namespace

int errormap_command(const ErrormapRequest& rq, std::ostream& out, std::ostream& err) {
  machines::SetupLoadResult sr = machines::load_setup(rq.setup);
  for (const Diagnostic& d : sr.diagnostics) err << format(d) << '\n';
  if (!sr.setup) return 1;
  const machines::Setup& st = *sr.setup;
  const kin::MachineModel& nominal = st.machine.nominal;
  const int ib = nominal.find_axis("B"), ic = nominal.find_axis("C");
  if (nominal.kind != kin::MachineKind::TableTable || ib < 0 || ic < 0) {
    err << rq.setup.string() << ": error: pivot errormap needs a BC table-table machine (SCIENCE.md §1)\n";
    return 1;
  }
  const std::optional<machines::StoredPivots> stored = st.stored_for_test();
  if (!stored) {
    err << rq.setup.string() << ": error: the setup has no stored_before (the controller's pivots to test)\n";
    return 1;
  }
  TestPivots p;
  if (!test_pivots(rq, st, ib, ic, *stored, p, err)) return 1;

  fs::path work;
  std::optional<fs::path> offsets_file, params_file;
  if (!rq.logs_in) {
    work = rq.work_dir ? *rq.work_dir : make_work_dir();
    if (rq.work_dir) fs::create_directories(work);
    offsets_file.emplace();
    params_file.emplace();
    if (!commission_work_copy(rq, st, *stored, work, *offsets_file, *params_file, err)) return 1;
  }
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      if (!p.empty()) fs::remove_all(p, ec);
    }
  } cleanup{rq.work_dir ? fs::path() : work};

  std::vector<ModeResult> results;
  for (const std::string& mode : rq.modes) {
    ModeResult mr;
    mr.mode = mode;
    mr.g54 = mode == "dpp" || mode == "rtdfo";
    if (const int code = reduce_mode(rq, st, ib, ic, p, offsets_file, params_file, mr, err)) return code;
    results.push_back(std::move(mr));
  }
  Comparison cmp = compare_groups(rq.maps, results);
  const std::vector<std::string> explained = explanation(p);
  if (rq.json) {
    std::vector<Diagnostic> wd;
    if (!offsets::atomic_write(*rq.json, errormap_json(rq, st, p, results, cmp, explained), wd)) {
      for (const Diagnostic& d : wd) err << format(d) << '\n';
      return 1;
    }
  }
  if (rq.probe_sphere_out && !write_probe_sphere(rq, st, p, results, err)) return 1;
  if (rq.plots_dir && !write_plots(rq, results, err)) return 1;
  if (!rq.quiet) print_errormap_summary(rq, results, cmp, explained, out);
  return 0;
}

namespace {
struct ErrormapCli {
  ErrormapRequest rq;
  std::string mode = "all", json, plots, logs_in, logs_out, probe_sphere, work;
  CLI::App* cmd = nullptr;
};
ErrormapCli& cli() {
  static ErrormapCli c;
  return c;
}
}  // namespace

void add_errormap_command(CLI::App& app) {
  ErrormapCli& c = cli();
  c.cmd =
      app.add_subcommand("errormap",
                         "run the rotary-axis error-map experiment (SCIENCE.md §1) of a setup in the four modes and "
                         "report radii, distances from the map average and location errors");
  c.cmd->add_option("setup", c.rq.setup, "setup YAML (programs/errormap/setup.yaml); its map<N>_<mode>.nc run")
      ->required();
  c.cmd->add_option("--mode", c.mode, "all | dpp | rtdfo | rtcp | tw")
      ->check(CLI::IsMember({"all", "dpp", "rtdfo", "rtcp", "tw"}))
      ->capture_default_str();
  c.cmd->add_option("--json", c.json, "write the report (schema pivot errormap v1) here");
  c.cmd->add_option("--plots", c.plots, "write Figure 4 / Figure 5 style SVG plots into this folder");
  c.cmd->add_option("--logs", c.logs_in, "read probe logs map<N>_<mode>.log from this folder instead of running");
  c.cmd->add_option("--write-logs", c.logs_out, "write the probe logs of the runs into this folder");
  c.cmd->add_option("--probe-sphere", c.probe_sphere,
                    "write probe_sphere_<mode>.csv (probe-sphere v1, machine coordinates) for pivot calibrate");
  c.cmd->add_option("--work", c.work, "keep the controller's files of the test (offsets, params + log) in this folder");
  c.cmd->add_flag("--quiet,-q", c.rq.quiet, "no summary");
}

bool errormap_command_parsed() { return cli().cmd && cli().cmd->parsed(); }

int run_errormap_command(std::ostream& out, std::ostream& err) {
  ErrormapCli& c = cli();
  ErrormapRequest rq = c.rq;
  if (c.mode != "all") rq.modes = {c.mode};
  if (!c.json.empty()) rq.json = c.json;
  if (!c.plots.empty()) rq.plots_dir = c.plots;
  if (!c.logs_in.empty()) rq.logs_in = c.logs_in;
  if (!c.logs_out.empty()) rq.logs_out = c.logs_out;
  if (!c.probe_sphere.empty()) rq.probe_sphere_out = c.probe_sphere;
  if (!c.work.empty()) rq.work_dir = c.work;
  return errormap_command(rq, out, err);
}

}  // namespace pivot::app

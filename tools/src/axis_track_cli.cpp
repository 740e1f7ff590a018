#include "pivot/app/axis_track_cli.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <ostream>

#include "pivot/app/output.hpp"
#include "pivot/app/svg_plot.hpp"
#include "pivot/calibration/axis_track.hpp"

namespace pivot::app {
namespace {

constexpr const char* kMethod =
    "Per joint (one joint moves, the others fixed): the axis average line (point, direction) common to all SMRs "
    "and one circle per SMR (rigid body: SMR position at 0 deg) are fitted by Levenberg-Marquardt to the 3-D "
    "SMR positions. Residuals are split into radial, axial and tangential components per pose and SMR; the "
    "tangential part divided by the radius is the joint angle error (least squares over the high-leverage "
    "SMRs; SMRs nearer the axis than low_leverage_radius_mm only locate the axis). Candidate effects are tried "
    "on the dominant residual component and kept only when the leave-one-pose-out (LOPO) RMS of the 3-D "
    "residual falls below lopo_gain times the current one, at most max_extra_terms coefficients. sigma is the "
    "standard uncertainty from the fit covariance (residual variance times (J^T J)^-1).";

std::string num(double v) { return json_general(v, 6); }

std::string vec3(const Eigen::Vector3d& v) { return fmt::format("[{}, {}, {}]", num(v.x()), num(v.y()), num(v.z())); }

template <class T, class F>
std::string array_of(const std::vector<T>& v, F f) {
  std::string o = "[";
  for (size_t i = 0; i < v.size(); ++i) o += (i ? ", " : "") + f(v[i]);
  return o + "]";
}

std::string stats_json(const calib::ResidualStats& s) {
  return fmt::format(
      "{{\"rms_radial_um\": {}, \"rms_axial_um\": {}, \"rms_tangential_um\": {}, \"rms_3d_um\": {}, "
      "\"max_radial_um\": {}, \"max_axial_um\": {}, \"max_tangential_um\": {}, \"max_3d_um\": {}, "
      "\"rms_angle_urad\": {}, \"max_angle_urad\": {}}}",
      num(s.rms_radial_um), num(s.rms_axial_um), num(s.rms_tangential_um), num(s.rms_3d_um), num(s.max_radial_um),
      num(s.max_axial_um), num(s.max_tangential_um), num(s.max_3d_um), num(s.rms_angle_urad), num(s.max_angle_urad));
}

std::string residual_json(const calib::ModelEvaluation& e) {
  auto per = [](const std::vector<std::vector<calib::ResidualComponents>>& r, double calib::ResidualComponents::*m) {
    return array_of(r, [&](const std::vector<calib::ResidualComponents>& pose) {
      return array_of(pose, [&](const calib::ResidualComponents& c) { return num(c.*m); });
    });
  };
  auto d = [](double v) { return num(v); };
  return fmt::format(
      "{{\"radial_um\": {}, \"axial_um\": {}, \"tangential_um\": {}, \"angle_urad\": {}, "
      "\"lopo_tangential_um\": {}, \"lopo_angle_urad\": {}}}",
      per(e.residual, &calib::ResidualComponents::radial_um), per(e.residual, &calib::ResidualComponents::axial_um),
      per(e.residual, &calib::ResidualComponents::tangential_um), array_of(e.angle_error_urad, d),
      per(e.lopo_residual, &calib::ResidualComponents::tangential_um), array_of(e.lopo_angle_error_urad, d));
}

std::string joint_json(const calib::JointReport& r) {
  auto d = [](double v) { return num(v); };
  auto i = [](int v) { return std::to_string(v); };
  std::string o = "    {\n";
  o += fmt::format("      \"joint\": {},\n      \"lines\": {},\n      \"angle_deg\": {},\n", r.joint,
                   array_of(r.lines, i), array_of(r.angle_deg, d));
  o += fmt::format("      \"axis\": {{\"point_mm\": {}, \"direction\": {}, \"e1\": {}}},\n",
                   vec3(r.after.line.point_mm), vec3(r.after.line.direction), vec3(r.after.line.e1));
  o += "      \"smrs\": [";
  for (size_t k = 0; k < r.after.circles.size(); ++k) {
    const calib::SmrCircle& c = r.after.circles[k];
    o += fmt::format(
        "{}{{\"index\": {}, \"radius_mm\": {}, \"axial_mm\": {}, \"phase_deg\": {}, \"low_leverage\": {}}}",
        k ? ", " : "", k + 1, num(c.radius_mm), num(c.axial_mm), num(c.phase_deg), c.low_leverage ? "true" : "false");
  }
  o += "],\n";
  o += fmt::format("      \"smr_angle_correlation\": {},\n      \"same_pose_repeatability_um\": {},\n",
                   num(r.smr_angle_correlation), num(r.same_pose_repeatability_um));
  o += fmt::format("      \"before\": {{\"in_sample\": {}, \"lopo\": {}}},\n", stats_json(r.before.in_sample),
                   stats_json(r.before.lopo));
  o += fmt::format("      \"after\": {{\"in_sample\": {}, \"lopo\": {}}},\n", stats_json(r.after.in_sample),
                   stats_json(r.after.lopo));
  o += "      \"effects_added\": " +
       array_of(r.after.effects,
                [](const calib::AddedEffect& e) {
                  return fmt::format("{{\"name\": {}, \"family\": {}, \"value\": {}, \"unit\": {}, \"sigma\": {}}}",
                                     json_string(e.name), json_string(e.family), num(e.value), json_string(e.unit),
                                     num(e.sigma));
                }) +
       ",\n";
  o += "      \"trials\": " +
       array_of(r.trials,
                [](const calib::CandidateTrial& t) {
                  return fmt::format(
                      "{{\"step\": {}, \"component\": {}, \"family\": {}, \"lopo_rms_3d_um\": {}, "
                      "\"in_sample_rms_3d_um\": {}, "
                      "\"accepted\": {}}}",
                      t.step, json_string(t.component), json_string(t.family), num(t.lopo_rms_3d_um),
                      num(t.in_sample_rms_3d_um), t.accepted ? "true" : "false");
                }) +
       ",\n";
  o += fmt::format("      \"residuals\": {{\"before\": {}, \"after\": {}}},\n", residual_json(r.before),
                   residual_json(r.after));
  o += "      \"not_testable\": " + array_of(r.not_testable, [](const std::string& t) { return json_string(t); }) +
       ",\n";
  o += fmt::format("      \"unexplained\": {},\n      \"unexplained_where\": {}\n    }}",
                   r.unexplained ? "true" : "false", json_string(r.unexplained_where));
  return o;
}

std::string report_json(const AxisTrackRequest& rq, const calib::AxisTrackOptions& opt,
                        const std::vector<calib::JointReport>& reports) {
  bool any = false;
  for (const calib::JointReport& r : reports) any = any || r.unexplained;
  std::string o = "{\n  \"format\": \"pivot-axis-track-report v1\",\n";
  o += fmt::format("  \"data\": {},\n  \"method\": {},\n", json_string(rq.data), json_string(kMethod));
  o += fmt::format(
      "  \"options\": {{\"max_extra_terms\": {}, \"lopo_gain\": {}, \"low_leverage_radius_mm\": {}, "
      "\"unexplained_factor\": {}, \"up\": {}}},\n",
      opt.max_extra_terms, num(opt.lopo_gain), num(opt.low_leverage_radius_mm), num(opt.unexplained_factor),
      vec3(opt.up));
  o += "  \"joints\": [\n";
  for (size_t k = 0; k < reports.size(); ++k) o += joint_json(reports[k]) + (k + 1 < reports.size() ? ",\n" : "\n");
  o += fmt::format("  ],\n  \"unexplained\": {}\n}}\n", any ? "true" : "false");
  return o;
}

std::string effects_text(const calib::JointReport& r) {
  if (r.after.effects.empty()) return "none";
  std::string o;
  for (const calib::AddedEffect& e : r.after.effects)
    o += fmt::format("{}{} = {:.0f} +- {:.0f} {}", o.empty() ? "" : "; ", e.name, e.value, e.sigma, e.unit);
  return o;
}

std::string plot_svg(const calib::JointReport& r) {
  using plot::Chart;
  using plot::Series;
  std::vector<Chart> charts;
  const char* names[3] = {"tangential", "radial", "axial"};
  for (int comp = 0; comp < 3; ++comp)
    for (int which = 0; which < 2; ++which) {
      const calib::ModelEvaluation& e = which == 0 ? r.before : r.after;
      Chart c;
      c.title = fmt::format("J{} {} residual, {}", r.joint, names[comp],
                            which == 0 ? "before (axis line + circles)" : "after (+ " + effects_text(r) + ")");
      c.x_label = fmt::format("J{} [deg]", r.joint);
      c.y_label = fmt::format("{} [um]", names[comp]);
      for (size_t k = 0; k < e.circles.size(); ++k) {
        Series s;
        s.label = fmt::format("N{}{}", k + 1, e.circles[k].low_leverage ? " (low leverage)" : "");
        for (size_t i = 0; i < e.residual.size(); ++i) {
          const calib::ResidualComponents& rc = e.residual[i][k];
          s.x.push_back(r.angle_deg[i]);
          s.y.push_back(comp == 0 ? rc.tangential_um : comp == 1 ? rc.radial_um : rc.axial_um);
        }
        c.series.push_back(std::move(s));
      }
      charts.push_back(std::move(c));
    }
  for (int which = 0; which < 2; ++which) {
    const calib::ModelEvaluation& e = which == 0 ? r.before : r.after;
    Chart c;
    c.title = fmt::format("J{} angle error, {}", r.joint, which == 0 ? "before" : "after");
    c.x_label = fmt::format("J{} [deg]", r.joint);
    c.y_label = "angle error [urad]";
    Series in{"in sample", r.angle_deg, e.angle_error_urad, true, true};
    Series lo{"leave-one-pose-out", r.angle_deg, e.lopo_angle_error_urad, false, true};
    c.series.push_back(std::move(in));
    c.series.push_back(std::move(lo));
    charts.push_back(std::move(c));
  }
  return plot::render_svg(charts, 2);
}

bool write_atomic(const std::filesystem::path& p, const std::string& text, std::ostream& err) {
  AtomicOutput out;
  std::string error;
  if (!out.open(p, error)) {
    err << p.string() << ": error: " << error << '\n';
    return false;
  }
  out.write(text);
  if (!out.commit(error)) {
    err << p.string() << ": error: " << error << '\n';
    return false;
  }
  return true;
}

}  // namespace

int run_axis_track(const AxisTrackRequest& rq, std::ostream& out, std::ostream& err) {
  if (rq.data.empty()) {
    err << "error: --axis-track needs a data file\n";
    return 2;
  }
  calib::TrackReadResult rr = calib::read_track_file(rq.data);
  for (const Diagnostic& d : rr.diagnostics) err << format(d) << '\n';
  if (!rr.data) return 1;
  std::vector<Diagnostic> diags;
  std::vector<calib::JointTrack> tracks = calib::split_by_joint(*rr.data, calib::SplitOptions{}, diags);
  for (const Diagnostic& d : diags) err << format(d) << '\n';
  if (has_error(diags) || tracks.empty()) {
    if (!has_error(diags)) err << rq.data << ": error: no joint group found\n";
    return 1;
  }
  const calib::AxisTrackOptions options;
  const std::vector<calib::JointReport> reports = calib::analyse_tracks(tracks, options);

  out << fmt::format("axis track: {} ({} poses, {} joint groups)\n", rq.data, rr.data->rows.size(), tracks.size());
  out << "RMS um (radial/axial/tangential), in sample and leave-one-pose-out; angle = joint angle error RMS\n";
  out << fmt::format("{:<5} {:>6} {:>22} {:>22} {:>22} {:>22} {:>15}  {}\n", "joint", "lines", "before in-sample",
                     "after in-sample", "before LOPO", "after LOPO", "angle urad b/a", "effect added");
  auto trip = [](const calib::ResidualStats& s) {
    return fmt::format("{:.1f}/{:.1f}/{:.1f}", s.rms_radial_um, s.rms_axial_um, s.rms_tangential_um);
  };
  for (const calib::JointReport& r : reports) {
    out << fmt::format(
        "J{:<4} {:>6} {:>22} {:>22} {:>22} {:>22} {:>15}  {}{}\n", r.joint,
        fmt::format("{}-{}", r.lines.front(), r.lines.back()), trip(r.before.in_sample), trip(r.after.in_sample),
        trip(r.before.lopo), trip(r.after.lopo),
        fmt::format("{:.0f}/{:.0f}", r.before.in_sample.rms_angle_urad, r.after.in_sample.rms_angle_urad),
        effects_text(r), r.unexplained ? "  [unexplained]" : "");
  }
  for (const calib::JointReport& r : reports) {
    for (size_t k = 0; k < r.after.circles.size(); ++k)
      if (r.after.circles[k].low_leverage)
        out << fmt::format("note: J{}: SMR N{} is {:.1f} mm from the axis: low leverage, left out of the angle error\n",
                           r.joint, k + 1, r.after.circles[k].radius_mm);
    if (r.unexplained) out << fmt::format("unexplained: J{}: {}\n", r.joint, r.unexplained_where);
    for (const std::string& t : r.not_testable) out << fmt::format("not testable: J{}: {}\n", r.joint, t);
  }

  int rc = 0;
  if (!rq.json.empty() && !write_atomic(rq.json, report_json(rq, options, reports), err)) rc = 1;
  if (!rq.plots_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(rq.plots_dir, ec);
    if (ec) {
      err << rq.plots_dir << ": error: cannot create directory: " << ec.message() << '\n';
      return 1;
    }
    for (const calib::JointReport& r : reports)
      if (!write_atomic(std::filesystem::path(rq.plots_dir) / fmt::format("axis_track_J{}.svg", r.joint), plot_svg(r),
                        err))
        rc = 1;
  }
  return rc;
}

}  // namespace pivot::app

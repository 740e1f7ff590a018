#pragma once
// `pivot calibrate --axis-track DATA`: per-joint axis average line, circle
// residuals and effect selection on laser-tracker circle-point data (one joint
// turning at a time, several SMRs; format of ../shared/data/fanuc-lt-cpa/
// N1N2N3Jval.csv). The maths is pivot::calib::analyse_joint; this prints the
// summary table, writes the JSON report and the plots.
//
// JSON report (stable; numbers in the unit their key names, NaN/inf as null):
// {
//   "format": "pivot-axis-track-report v1",
//   "data": "<path>",
//   "method": "<one paragraph>",
//   "options": {"max_extra_terms", "lopo_gain", "low_leverage_radius_mm", "unexplained_factor", "up"},
//   "joints": [{
//     "joint": 4, "lines": [19, ...], "angle_deg": [-360, ...],
//     "axis": {"point_mm": [x,y,z], "direction": [x,y,z], "e1": [x,y,z]},   // after-model line
//     "smrs": [{"index": 1, "radius_mm", "axial_mm", "phase_deg", "low_leverage"}],
//     "smr_angle_correlation", "same_pose_repeatability_um",
//     "before": STATS, "after": STATS,   // base model / base + effects_added
//     "effects_added": [{"name", "family", "value", "unit", "sigma"}],
//     "trials": [{"step", "component", "family", "lopo_rms_3d_um", "in_sample_rms_3d_um", "accepted"}],
//     "residuals": {"before": RES, "after": RES},
//     "unexplained": bool, "unexplained_where": "..."
//   }],
//   "unexplained": bool                  // any joint unexplained
// }
// STATS = {"in_sample": S, "lopo": S}, S = {"rms_radial_um", "rms_axial_um",
//   "rms_tangential_um", "rms_3d_um", "max_radial_um", "max_axial_um",
//   "max_tangential_um", "max_3d_um", "rms_angle_urad", "max_angle_urad"}
//   (RMS over poses x SMRs; max of |.|; angle from the high-leverage SMRs only).
// RES = {"radial_um", "axial_um", "tangential_um": [[per SMR] per pose],
//   "angle_urad": [per pose], "lopo_tangential_um": [[per SMR] per pose],
//   "lopo_angle_urad": [per pose]}.
// Plots (plots_dir): axis_track_J<n>.svg, per joint the tangential, radial
// and axial residual per SMR against the joint angle, before and after, and
// the joint angle error (in sample and LOPO).

#include <iosfwd>
#include <string>

namespace pivot::app {

struct AxisTrackRequest {
  std::string data;       ///< circle-point file (21 whitespace-separated numbers a row)
  std::string json;       ///< report path; empty = none
  std::string plots_dir;  ///< directory for the SVG plots; empty = none
};

/// 0 ok, 1 input error (diagnostics on `err` as file:line:column: error: ...),
/// 2 usage (empty data path). The summary table goes to `out`.
int run_axis_track(const AxisTrackRequest& request, std::ostream& out, std::ostream& err);

}  // namespace pivot::app

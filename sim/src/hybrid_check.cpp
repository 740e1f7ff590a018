#include "pivot/sim/hybrid_check.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>

namespace pivot::sim {

namespace hyb = kin::hybrid;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

// The trace's fixed-decimal form ("-0.0000" printed as "0.0000", like
// TraceWriter, so that traces diff cleanly).
void put(fmt::memory_buffer& b, double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  if (std::abs(v) * scale < 0.5) v = 0.0;
  fmt::format_to(std::back_inserter(b), ",{:.{}f}", v, decimals);
}
}  // namespace

HybridOutput::HybridOutput(const kin::MachineModel& cartesian, const hyb::Transform& nominal,
                           const hyb::Transform& actual, const TraceOptions& options, TextSink* out,
                           SummarySink& summary)
    : cartesian_(cartesian), nominal_(nominal), actual_(actual), options_(options), out_(out), summary_(summary) {
  q_ = kin::Joints::Zero(cartesian.axis_count());
}

void HybridOutput::write_header(const std::string& comment) {
  auto it = std::back_inserter(buf_);
  if (!comment.empty()) fmt::format_to(it, "# {}\n", comment);
  fmt::format_to(it, "sample,source,n,kind,time_s");
  for (const kin::Axis& a : cartesian_.axes) fmt::format_to(it, ",{}", a.name);
  fmt::format_to(it, ",cmd_x,cmd_y,cmd_z,cmd_i,cmd_j,cmd_k,act_x,act_y,act_z,act_i,act_j,act_k,motion\n");
}

TipSample HybridOutput::tips(const interp::Motion& m, const kin::Joints& q) const {
  const kin::ToolPose c = hyb::tool_pose(nominal_, q, m.tool_length_mm);
  const kin::ToolPose a = hyb::tool_pose(actual_, q, m.physical_tool_length_mm);
  return TipSample{c.tip - m.work_origin_mm, c.axis, a.tip - m.work_origin_mm, a.axis};
}

void HybridOutput::row(const interp::Motion& m, const kin::Joints& q, double t) {
  const TipSample s = tips(m, q);
  auto it = std::back_inserter(buf_);
  const int d = options_.decimals;
  fmt::format_to(it, "{},{}:{},", sample_++, m.file ? *m.file : std::string_view("?"), m.line);
  if (m.n_number >= 0) fmt::format_to(it, "{}", m.n_number);
  fmt::format_to(it, ",{}", interp::motion_kind_name(m.kind));
  put(buf_, t, d);
  for (int i = 0; i < q.size(); ++i)
    put(buf_, cartesian_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary ? q(i) / kDeg : q(i), d);
  for (const Eigen::Vector3d* v : {&s.cmd_tip, &s.cmd_axis, &s.act_tip, &s.act_axis}) {
    const int dec = (v == &s.cmd_tip || v == &s.act_tip) ? d : std::min(d + 4, 12);
    for (int k = 0; k < 3; ++k) put(buf_, (*v)(k), dec);
  }
  fmt::format_to(it, ",{}\n", motion_);
  if (buf_.size() > (1u << 20)) flush();
}

void HybridOutput::on_motion(const interp::Motion& m) {
  if (out_) {
    if (options_.endpoints_only || m.kind == interp::MotionKind::Dwell) {
      row(m, m.end, m.start_time_s + m.duration_s);
    } else {
      const int n = interp::subdivisions(m, cartesian_, options_.step_mm, options_.step_deg * kDeg);
      for (int k = 1; k <= n; ++k) {
        const double u = static_cast<double>(k) / n;
        interp::interpolate(m, u, q_);
        row(m, q_, m.start_time_s + u * m.duration_s);
      }
    }
  }
  ++motion_;
  // The summary at the block end, as SummarySink::on_motion does for a serial machine.
  SummarySink& s = summary_;
  ++s.motions;
  s.last = tips(m, m.end);
  const double dev = (s.last.act_tip - s.last.cmd_tip).norm();
  const double ang = std::atan2(s.last.act_axis.cross(s.last.cmd_axis).norm(), s.last.act_axis.dot(s.last.cmd_axis));
  s.max_tip_dev_mm = std::max(s.max_tip_dev_mm, dev);
  s.max_axis_dev_rad = std::max(s.max_axis_dev_rad, ang);
  s.sum_tip_dev2 += dev * dev;
  s.min_tip = s.min_tip.cwiseMin(s.last.cmd_tip);
  s.max_tip = s.max_tip.cwiseMax(s.last.cmd_tip);
  s.end_time_s = m.start_time_s + m.duration_s;
}

void HybridOutput::flush() {
  if (out_) out_->write(std::string_view(buf_.data(), buf_.size()));
  buf_.clear();
}

}  // namespace pivot::sim

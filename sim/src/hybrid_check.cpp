#include "pivot/sim/hybrid_check.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>

#include "trace_row.hpp"

namespace pivot::sim {

namespace hyb = kin::hybrid;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

double to_deg(double rad) { return rad / kDeg; }

// The fixed-decimal form of this writer's rows ("-0.0000" printed as
// "0.0000", like TraceWriter, so that traces diff cleanly).
char* put(char* p, double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  if (std::abs(v) * scale < 0.5) v = 0.0;
  return fmt::format_to(p, "{:.{}f}", v, decimals);
}
}  // namespace

HybridOutput::HybridOutput(const kin::MachineModel& cartesian, const hyb::Transform& nominal,
                           const hyb::Transform& actual, const TraceOptions& options, TextSink* out,
                           SummarySink& summary)
    : cartesian_(cartesian), nominal_(nominal), actual_(actual), options_(options), out_(out), summary_(summary) {
  q_ = kin::Joints::Zero(cartesian.axis_count());
  if (options_.format == TraceFormat::Binary) binary_ = std::make_unique<detail::BinaryRecords>();
}

HybridOutput::~HybridOutput() = default;

void HybridOutput::write_header(const std::string& comment) {
  detail::write_header(buf_, binary_.get(), cartesian_.axes, comment);
}

TipSample HybridOutput::tips(const interp::Motion& m, const kin::Joints& q) const {
  const kin::ToolPose c = hyb::tool_pose(nominal_, q, m.tool_length_mm);
  const kin::ToolPose a = hyb::tool_pose(actual_, q, m.physical_tool_length_mm);
  return TipSample{c.tip - m.work_origin_mm, c.axis, a.tip - m.work_origin_mm, a.axis};
}

void HybridOutput::row(const interp::Motion& m, const kin::Joints& q, double t) {
  const RowSource src{m.file, m.line, m.n_number, m.kind, motion_, m.path_mode, m.exact_stop_block};
  if (binary_)
    binary_->row(buf_, sample_++, src, cartesian_.axes, q, t, tips(m, q), to_deg);
  else
    detail::trace_row(buf_, sample_++, src, cartesian_.axes, q, t, tips(m, q), options_.decimals, put, to_deg);
  if (buf_.size() > (1u << 20)) flush();
}

void HybridOutput::on_motion(const interp::Motion& m) {
  if (out_) {
    detail::write_tag(buf_, binary_.get(), m, last_tag_, last_tag_line_);
    if (options_.endpoints_only || m.kind == interp::MotionKind::Dwell) {
      row(m, m.end, m.start_time_s + m.duration_s);
    } else {
      const int n = interp::subdivisions(m, cartesian_, options_.step_mm, options_.step_deg * kDeg);
      for (int k = 1; k <= n && !failed(); ++k) {  // a failed output takes no more rows
        const double u = static_cast<double>(k) / n;
        interp::interpolate(m, u, q_);
        row(m, q_, m.start_time_s + u * m.duration_s);
      }
    }
  }
  ++motion_;
  summary_.add(m, tips(m, m.end));  // the block-end statistics, as for a serial machine
}

void HybridOutput::flush() { detail::flush_limited(buf_, out_, options_.max_bytes, written_, too_large_); }

}  // namespace pivot::sim

#include "pivot/sim/hybrid_check.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>

#include "pivot/interp/alarms.hpp"
#include "trace_row.hpp"

namespace pivot::sim {

namespace hyb = kin::hybrid;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

// The fixed-decimal form of this writer's rows ("-0.0000" printed as
// "0.0000", like TraceWriter, so that traces diff cleanly).
void put(fmt::memory_buffer& b, double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  if (std::abs(v) * scale < 0.5) v = 0.0;
  fmt::format_to(std::back_inserter(b), "{:.{}f}", v, decimals);
}
}  // namespace

HybridOutput::HybridOutput(const kin::MachineModel& cartesian, const hyb::Transform& nominal,
                           const hyb::Transform& actual, const TraceOptions& options, TextSink* out,
                           SummarySink& summary)
    : cartesian_(cartesian), nominal_(nominal), actual_(actual), options_(options), out_(out), summary_(summary) {
  q_ = kin::Joints::Zero(cartesian.axis_count());
}

void HybridOutput::write_header(const std::string& comment) { detail::trace_header(buf_, cartesian_.axes, comment); }

void HybridOutput::raise(const interp::Motion& m, const char* code, std::string message) {
  alarm_ = Diagnostic{SourceLocation{m.file ? *m.file : std::string(), m.line, 1}, std::move(message), code,
                      Severity::Error};
}

TipSample HybridOutput::tips(const interp::Motion& m, const kin::Joints& q) const {
  const kin::ToolPose c = hyb::tool_pose(nominal_, q, m.tool_length_mm);
  const kin::ToolPose a = hyb::tool_pose(actual_, q, m.physical_tool_length_mm);
  return TipSample{c.tip - m.work_origin_mm, c.axis, a.tip - m.work_origin_mm, a.axis};
}

void HybridOutput::row(const interp::Motion& m, const kin::Joints& q, double t) {
  detail::trace_row(buf_, sample_++, m, cartesian_.axes, q, t, tips(m, q), options_.decimals, motion_, put,
                    [](double rad) { return rad / kDeg; });
  if (buf_.size() > (1u << 20)) flush();
}

void HybridOutput::on_motion(const interp::Motion& m) {
  if (alarm_) return;
  if (!std::holds_alternative<interp::path::Joint>(m.path) && !std::holds_alternative<interp::path::Arc>(m.path)) {
    raise(m, interp::alarm::kFiveAxisConflict,
          "this five-axis mode (G43.4/G43.5, G54.2, an arc under G68.2) is not available on a hybrid machine: its "
          "kinematic transformation is always on (X Y Z are the tool point, A C the wrist; docs/hybrid.md)");
    return;
  }
  if (m.kind != interp::MotionKind::Dwell) {
    const int n = interp::subdivisions(m, cartesian_, kCheckStepMm, kCheckStepDeg * kDeg);
    hyb::HybridJoints seed = nominal_.control.home;
    for (int j = 1; j <= n; ++j) {
      interp::interpolate(m, static_cast<double>(j) / n, q_);
      const hyb::HybridIk r = hyb::inverse(nominal_.control, q_.head<3>(), q_(3), q_(4), seed);
      if (r.status != hyb::HybridStatus::Ok) {
        raise(m, interp::alarm::kUnreachable,
              fmt::format("the hybrid machine cannot reach X{:.4f} Y{:.4f} Z{:.4f} A{:.4f} C{:.4f} (tool point, "
                          "base frame, mm / deg; {:.0f} % along the move): {}",
                          q_(0), q_(1), q_(2), q_(3) / kDeg, q_(4) / kDeg, 100.0 * j / n, hyb::status_name(r.status)));
        return;
      }
      seed = r.q;
    }
  }
  if (out_) {
    detail::trace_tag(buf_, m, last_tag_, last_tag_line_);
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
  summary_.add(m, tips(m, m.end));  // the block-end statistics, as for a serial machine
}

void HybridOutput::flush() {
  if (out_) out_->write(std::string_view(buf_.data(), buf_.size()));
  buf_.clear();
}

}  // namespace pivot::sim

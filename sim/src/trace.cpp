#include "pivot/sim/trace.hpp"

#include "trace_row.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <numbers>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

namespace pivot::sim {
namespace {

constexpr int kMaxDecimals = 12;  // pivot run --decimals 0-12; axis components at most 12

// The `D` decimals of `u` (an integer scaled by 10^D) written backwards
// ending at `p`; `u` becomes the integer part. A constant divisor is a
// multiplication, and up to 9 decimals the fraction is done in 32 bits.
template <int D>
char* fraction_backwards(char* p, unsigned long long& u) {
  constexpr unsigned long long kScale = [] {
    unsigned long long s = 1;
    for (int i = 0; i < D; ++i) s *= 10;
    return s;
  }();
  using Fraction = std::conditional_t<(D <= 9), uint32_t, unsigned long long>;
  const unsigned long long ip = u / kScale;
  auto fp = static_cast<Fraction>(u - ip * kScale);
  int k = D;
  for (; k >= 2; k -= 2) {
    p -= 2;
    std::memcpy(p, detail::kDigitPairs + 2 * (fp % 100), 2);
    fp /= 100;
  }
  if (k == 1) *--p = static_cast<char>('0' + fp);
  u = ip;
  return p;
}

// fraction_backwards<decimals> for the trace's 0-12 decimals.
template <size_t... D>
char* fraction_for(int decimals, char* p, unsigned long long& u, std::index_sequence<D...>) {
  ((decimals == static_cast<int>(D) && (p = fraction_backwards<static_cast<int>(D)>(p, u), true)) || ...);
  return p;
}

// Fixed-decimal formatting without printf: scale, round half away from zero
// (exactly as std::llround), print the integer two digits at a time
// backwards into a small buffer and copy it with one fixed-size move into
// room reserved in the output. Deterministic, no division by a variable
// and no library call on the common path; "-0.0000" is printed as "0.0000"
// so that traces diff cleanly.
char* put_fixed(char* out, double v, int decimals) {
  static constexpr double kPow10[kMaxDecimals + 1] = {1e0, 1e1, 1e2, 1e3,  1e4,  1e5, 1e6,
                                                      1e7, 1e8, 1e9, 1e10, 1e11, 1e12};
  const double scaled = v * kPow10[decimals];
  if (!(std::abs(scaled) < 9.0e15)) return fmt::format_to(out, "{:.{}f}", v, decimals);
  // llround without the call: truncation is exact below 2^53, and so is
  // the remainder (Sterbenz), so the half-way test is exact too.
  long long n = static_cast<long long>(scaled);
  const double rest = scaled - static_cast<double>(n);
  if (rest >= 0.5)
    ++n;
  else if (rest <= -0.5)
    --n;
  // At most 16 digits, a point and a sign: the text is at most 18 bytes
  // and ends at buf + kTextEnd; the copy moves a fixed kCopy bytes from its
  // start, which stay inside buf (the output has kNumberRoom bytes of room).
  constexpr size_t kTextEnd = 32, kCopy = 24;
  char buf[kTextEnd + kCopy];
  char* const end = buf + kTextEnd;
  char* p = end;
  const bool neg = n < 0;
  unsigned long long u = neg ? static_cast<unsigned long long>(-n) : static_cast<unsigned long long>(n);
  p = fraction_for(decimals, p, u, std::make_index_sequence<std::size(kPow10)>{});
  if (decimals > 0) *--p = '.';
  p = detail::put_digits_backwards(p, u);
  if (neg) *--p = '-';
  std::memcpy(out, p, kCopy);
  return out + (end - p);
}

// The commanded tip is where the controller believes the tip is: FK of the
// model it computes with in this mode (G54 pivot or P1970x page), through
// the controller's cache of it when the motion carries one.
// `M`: interp::Motion or sim::SummaryPoint (the same fields).
template <class M>
TipSample commanded(const kin::MachineModel& nominal, const M& m, const kin::Joints& q,
                    kin::SinCosMemo* memo = nullptr) {
  const kin::ToolPose c = m.belief_pose ? m.belief_pose->tool_pose(q, m.tool_length_mm, memo)
                                        : kin::tool_pose(m.belief ? *m.belief : nominal, q, m.tool_length_mm);
  return TipSample{c.tip - m.work_origin_mm, c.axis, {}, {}};
}

// The actual tip is where the physical tool is (it differs under G44).
template <class M>
void set_actual(const kin::ToolPose& a, const M& m, TipSample& s) {
  s.act_tip = a.tip - m.work_origin_mm;
  s.act_axis = a.axis;
}

// evaluate_tip with the sink's cache of the true machine.
template <class M>
TipSample evaluate_cached(const kin::MachineModel& nominal, const kin::PoseCache& actual, const M& m,
                          const kin::Joints& q, kin::SinCosMemo& memo) {
  TipSample s = commanded(nominal, m, q, &memo);
  set_actual(actual.tool_pose(q, m.physical_tool_length_mm, &memo), m, s);
  return s;
}

// The trace's degrees: one conversion for the CSV and the binary rows.
double to_deg(double rad) { return rad * (180.0 / std::numbers::pi); }

}  // namespace

std::string fixed_decimal(double v, int decimals) {
  if (decimals < 0 || decimals > kMaxDecimals)
    throw std::invalid_argument("fixed_decimal: decimals must be 0 to " + std::to_string(kMaxDecimals) + ", got " +
                                std::to_string(decimals));
  char buf[detail::kNumberRoom];
  return std::string(buf, put_fixed(buf, v, decimals));
}

TipSample evaluate_tip(const kin::MachineModel& nominal, const kin::MachineModel& actual, const interp::Motion& m,
                       const kin::Joints& q) {
  TipSample s = commanded(nominal, m, q);
  actual_tip(actual, m, q, s);
  return s;
}

void actual_tip(const kin::MachineModel& actual, const interp::Motion& m, const kin::Joints& q, TipSample& s) {
  set_actual(kin::tool_pose(actual, q, m.physical_tool_length_mm), m, s);
}

void SummarySink::on_motion(const interp::Motion& m) {
  add(m, evaluate_cached(nominal_, actual_pose_, m, m.end, memo_));
}

void SummarySink::add(const SummaryPoint& p) {
  count(p.end_time_s, evaluate_cached(nominal_, actual_pose_, p, p.end, memo_));
}

void SummarySink::add(const interp::Motion& m, const TipSample& end) { count(m.start_time_s + m.duration_s, end); }

void SummarySink::count(double end_time_s_of_motion, const TipSample& end) {
  ++motions;
  last = end;
  // The squared deviation is what the sum takes; its root only for a new
  // largest one (the root is monotonic and correctly rounded, so the root
  // of the largest square is the largest root).
  const double d2 = (last.act_tip - last.cmd_tip).squaredNorm();
  if (d2 > max_tip_dev2_) {
    max_tip_dev2_ = d2;
    max_tip_dev_mm = std::max(max_tip_dev_mm, std::sqrt(d2));
  }
  // The angle between the (unit) axes grows with their chord, so the
  // largest angle is that of the largest chord (atan2 only then).
  if (const double chord2 = (last.act_axis - last.cmd_axis).squaredNorm(); chord2 > max_axis_chord2_) {
    max_axis_chord2_ = chord2;
    max_axis_dev_rad = std::max(
        max_axis_dev_rad, std::atan2(last.act_axis.cross(last.cmd_axis).norm(), last.act_axis.dot(last.cmd_axis)));
  }
  sum_tip_dev2 += d2;
  min_tip = min_tip.cwiseMin(last.cmd_tip);
  max_tip = max_tip.cwiseMax(last.cmd_tip);
  end_time_s = end_time_s_of_motion;
}

TraceWriter::TraceWriter(const kin::MachineModel& nominal, const kin::MachineModel& actual, const TraceOptions& options,
                         TextSink& out, interp::MotionSink* next)
    : nominal_(nominal), actual_(actual), actual_pose_(actual), options_(options), out_(out), next_(next) {
  q_ = kin::Joints::Zero(nominal.axis_count());
  if (auto* s = dynamic_cast<SummarySink*>(next); s && s->evaluates_with(nominal, actual)) summary_ = s;
  if (options_.format == TraceFormat::Binary) {
    binary_ = std::make_unique<detail::BinaryRecords>();
    buf_.reserve((1u << 20) + 4096);  // flush() empties it past 1 MiB: rows never grow it again
  }
}

TraceWriter::~TraceWriter() = default;

void TraceWriter::write_header(const std::string& comment) {
  detail::write_header(buf_, binary_.get(), nominal_.axes, comment, options_.servo_time);
}

TipSample TraceWriter::row(const interp::Motion& m, const kin::Joints& q, double t) {
  const TipSample s = evaluate_cached(nominal_, actual_pose_, m, q, memo_);
  write_row(RowSource{m.file, m.line, m.n_number, m.kind, motion_, m.path_mode, m.exact_stop_block}, q, t, s);
  return s;
}

void TraceWriter::write_row(const RowSource& src, const kin::Joints& q, double t, const TipSample& s, double servo_t) {
  const double* servo = options_.servo_time ? &servo_t : nullptr;
  if (binary_)
    binary_->row(buf_, sample_++, src, nominal_.axes, q, t, s, to_deg, servo);
  else
    detail::trace_row(buf_, sample_++, src, nominal_.axes, q, t, s, options_.decimals, put_fixed, to_deg, servo);
  if (buf_.size() > (1u << 20)) flush();
}

void TraceWriter::write_tag(const interp::Motion& m) {
  detail::write_tag(buf_, binary_.get(), m, last_tag_, last_tag_line_);
}

void TraceWriter::on_motion(const interp::Motion& m) {
  write_tag(m);
  if (options_.endpoints_only || m.kind == interp::MotionKind::Dwell) {
    const TipSample end = row(m, m.end, m.start_time_s + m.duration_s);
    ++motion_;
    if (summary_)
      summary_->add(m, end);  // what the summary would evaluate at m.end, evaluated once
    else if (next_)
      next_->on_motion(m);
    return;
  }
  int n = interp::subdivisions(m, nominal_, options_.step_mm, options_.step_deg * std::numbers::pi / 180.0);
  for (int k = 1; k <= n && !failed(); ++k) {  // a failed output takes no more rows
    double u = static_cast<double>(k) / n;
    interp::interpolate(m, u, q_);
    row(m, q_, m.start_time_s + u * m.duration_s);
  }
  ++motion_;
  if (next_) next_->on_motion(m);
}

void TraceWriter::flush() { detail::flush_limited(buf_, &out_, options_.max_bytes, written_, too_large_); }

}  // namespace pivot::sim

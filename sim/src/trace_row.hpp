#pragma once
// The rows of trace v1 (trace.hpp), written by sim::TraceWriter (serial
// machines) and sim::HybridOutput (through a hybrid transformation): one
// layout, the number formatting and the degree conversion the writer's own
// (`put(buf, value, decimals)` without the separator, `to_deg(rad)`), so
// that each writes the bytes it always wrote.

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <map>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "pivot/interp/motion.hpp"
#include "pivot/kinematics/model.hpp"
#include "pivot/sim/binary_trace.hpp"
#include "pivot/sim/trace.hpp"

namespace pivot::sim::detail {

inline constexpr char kDigitPairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/// Writes the decimal digits of `u` (at least one) backwards ending at `p`;
/// returns the first.
inline char* put_digits_backwards(char* p, unsigned long long u) {
  while (u >= 100) {
    p -= 2;
    std::memcpy(p, kDigitPairs + 2 * (u % 100), 2);
    u /= 100;
  }
  if (u >= 10) {
    p -= 2;
    std::memcpy(p, kDigitPairs + 2 * u, 2);
  } else {
    *--p = static_cast<char>('0' + u);
  }
  return p;
}

/// `v` in decimal at `p`, as fmt's "{}" prints an integer; returns the
/// end. Needs room for 20 bytes.
inline char* put_int(char* p, long long v) {
  char digits[24];
  char* const end = digits + sizeof digits;
  const unsigned long long u = v < 0 ? 0ULL - static_cast<unsigned long long>(v) : static_cast<unsigned long long>(v);
  char* d = put_digits_backwards(end, u);
  if (v < 0) *--d = '-';
  const size_t len = static_cast<size_t>(end - d);
  std::memcpy(p, d, len);
  return p + len;
}

/// Room a row writer's `put(p, value, decimals)` may use for one number:
/// the longest fixed form of a finite double (309 integer digits, a sign, a
/// point and 12 decimals) with margin.
inline constexpr size_t kNumberRoom = 352;

/// The column header; `servo_time`: the `servo_t_s` column of `pivot run --servo`.
inline void trace_header(fmt::memory_buffer& buf, const std::vector<kin::Axis>& axes, const std::string& comment,
                         bool servo_time = false) {
  auto it = std::back_inserter(buf);
  if (!comment.empty()) fmt::format_to(it, "# {}\n", comment);
  fmt::format_to(it, "sample,source,n,kind,time_s");
  for (const kin::Axis& a : axes) fmt::format_to(it, ",{}", a.name);
  fmt::format_to(it, ",cmd_x,cmd_y,cmd_z,cmd_i,cmd_j,cmd_k,act_x,act_y,act_z,act_i,act_j,act_k,motion{}\n",
                 servo_time ? ",servo_t_s" : "");
}

/// The tag row "# tag <line> <name>" before the first row of a motion whose
/// (TAG name) differs from the last one written (`last`, `last_line`).
inline void trace_tag(fmt::memory_buffer& buf, const interp::Motion& m, const std::string*& last, int& last_line) {
  if (!m.tag || (m.tag == last && m.tag_line == last_line)) return;
  last = m.tag;
  last_line = m.tag_line;
  fmt::format_to(std::back_inserter(buf), "# tag {} {}\n", m.tag_line, *m.tag);
}

/// One row: sample, source, n, kind, time, the axes (rotaries in degrees,
/// `to_deg(rad)`), the tips (`decimals`) and axes (`decimals` + 4, at most
/// 12), motion, and (`servo_t`, when given) the servo time (at least 6
/// decimals). The row is written through a cursor into room reserved once
/// (`put(p, value, decimals)` returns the end of what it wrote, at most
/// kNumberRoom bytes), then the buffer is cut to what was written.
template <typename Put, typename ToDeg>
void trace_row(fmt::memory_buffer& buf, long sample, const RowSource& m, const std::vector<kin::Axis>& axes,
               const kin::Joints& q, double t, const TipSample& s, int decimals, Put put, ToDeg to_deg,
               const double* servo_t = nullptr) {
  const std::string_view file = m.file ? std::string_view(*m.file) : std::string_view("?");
  const std::string_view kind = interp::motion_kind_label(m.kind, m.path_mode, m.exact_stop_block);
  const size_t numbers = static_cast<size_t>(q.size()) + 14;  // time, axes, 12 tip/axis values, servo time
  const size_t old = buf.size();
  buf.resize(old + file.size() + kind.size() + 4 * 24 + 8 + numbers * (kNumberRoom + 1));
  char* const start = buf.data() + old;
  char* p = put_int(start, sample);
  *p++ = ',';
  std::memcpy(p, file.data(), file.size());
  p += file.size();
  *p++ = ':';
  p = put_int(p, m.line);
  *p++ = ',';
  if (m.n_number >= 0) p = put_int(p, m.n_number);
  *p++ = ',';
  std::memcpy(p, kind.data(), kind.size());
  p += kind.size();
  *p++ = ',';
  p = put(p, t, decimals);
  for (int i = 0; i < q.size(); ++i) {
    double v = q(i);
    if (axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) v = to_deg(v);
    *p++ = ',';
    p = put(p, v, decimals);
  }
  const int axis_decimals = std::min(decimals + 4, 12);
  for (const Eigen::Vector3d* v : {&s.cmd_tip, &s.cmd_axis, &s.act_tip, &s.act_axis}) {
    const int dec = (v == &s.cmd_tip || v == &s.act_tip) ? decimals : axis_decimals;
    for (int k = 0; k < 3; ++k) {
      *p++ = ',';
      p = put(p, (*v)(k), dec);
    }
  }
  *p++ = ',';
  p = put_int(p, m.motion);
  if (servo_t) {
    *p++ = ',';
    p = put(p, *servo_t, std::max(decimals, 6));
  }
  *p++ = '\n';
  buf.resize(old + static_cast<size_t>(p - start));
}

/// Hands `buf` to `out` (none: dropped) unless that takes the bytes
/// written past `max_bytes` (0: no limit); then sets `too_large` and writes
/// nothing more (TraceOptions::max_bytes, PV0017). Empties `buf`.
inline void flush_limited(fmt::memory_buffer& buf, TextSink* out, int64_t max_bytes, int64_t& written,
                          bool& too_large) {
  if (max_bytes > 0 && written + static_cast<int64_t>(buf.size()) > max_bytes) too_large = true;
  if (out && !too_large) {
    out->write(std::string_view(buf.data(), buf.size()));
    written += static_cast<int64_t>(buf.size());
  }
  buf.clear();
}

/// `v`'s bytes at `p` (the host is little-endian, binary_trace.hpp); returns the end.
template <typename T>
char* put_le(char* p, T v) {
  std::memcpy(p, &v, sizeof v);
  return p + sizeof v;
}

/// The records of a binary trace (binary_trace.hpp) with their string
/// table: a file name, kind label or tag name gets its string record the
/// first time a row or tag uses it. Rows are copied into room reserved in
/// the buffer, never formatted; after the first rows nothing allocates.
class BinaryRecords {
 public:
  /// The preamble and the header text (the CSV's comment and column lines).
  static void header(fmt::memory_buffer& buf, std::string_view text) {
    const size_t old = buf.size();
    buf.resize(old + binary_trace::kPreamble + text.size());
    char* p = buf.data() + old;
    std::memcpy(p, binary_trace::kMagic.data(), binary_trace::kMagic.size());
    p = put_le<uint32_t>(p + binary_trace::kMagic.size(), binary_trace::kVersion);
    p = put_le<uint32_t>(p, static_cast<uint32_t>(text.size()));
    std::memcpy(p, text.data(), text.size());
  }

  /// The tag record of motion `m`, under trace_tag's rule (when its tag differs from the last one).
  void tag(fmt::memory_buffer& buf, const interp::Motion& m, const std::string*& last, int& last_line) {
    if (!m.tag || (m.tag == last && m.tag_line == last_line)) return;
    last = m.tag;
    last_line = m.tag_line;
    const uint32_t name = id(buf, m.tag, *m.tag);
    const size_t old = buf.size();
    buf.resize(old + 9);
    char* p = buf.data() + old;
    *p++ = static_cast<char>(binary_trace::kTag);
    p = put_le<int32_t>(p, m.tag_line);
    put_le<uint32_t>(p, name);
  }

  /// One row record: trace_row's columns, every number the double that
  /// trace_row would print (rotaries through `to_deg`).
  template <typename ToDeg>
  void row(fmt::memory_buffer& buf, long sample, const RowSource& m, const std::vector<kin::Axis>& axes,
           const kin::Joints& q, double t, const TipSample& s, ToDeg to_deg, const double* servo_t = nullptr) {
    static const std::string kUnknownFile = "?";
    const std::string& file = m.file ? *m.file : kUnknownFile;
    if (&file != last_file_) {
      last_file_id_ = id(buf, &file, file);
      last_file_ = &file;
    }
    const char* kind = interp::motion_kind_label(m.kind, m.path_mode, m.exact_stop_block);
    if (kind != last_kind_) {
      last_kind_id_ = id(buf, kind, kind);
      last_kind_ = kind;
    }
    const size_t old = buf.size();
    buf.resize(old + binary_trace::row_bytes(static_cast<size_t>(q.size()) + 13, servo_t != nullptr));
    char* p = buf.data() + old;
    *p++ = static_cast<char>(binary_trace::kRow);
    p = put_le<int64_t>(p, sample);
    p = put_le<uint32_t>(p, last_file_id_);
    p = put_le<int32_t>(p, m.line);
    p = put_le<int64_t>(p, m.n_number >= 0 ? m.n_number : -1);
    p = put_le<uint32_t>(p, last_kind_id_);
    p = put_le<double>(p, t);
    for (int i = 0; i < q.size(); ++i)
      p = put_le<double>(p, axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary ? to_deg(q(i)) : q(i));
    for (const Eigen::Vector3d* v : {&s.cmd_tip, &s.cmd_axis, &s.act_tip, &s.act_axis}) {
      std::memcpy(p, v->data(), 3 * sizeof(double));
      p += 3 * sizeof(double);
    }
    p = put_le<int64_t>(p, m.motion);
    if (servo_t) put_le<double>(p, *servo_t);
  }

 private:
  /// The id of `text` (the string `key` points to), its string record written on first use.
  uint32_t id(fmt::memory_buffer& buf, const void* key, std::string_view text) {
    if (const auto known = by_key_.find(key); known != by_key_.end()) return known->second;
    auto it = by_text_.find(text);
    if (it == by_text_.end()) {
      it = by_text_.emplace(std::string(text), static_cast<uint32_t>(by_text_.size())).first;
      const size_t old = buf.size();
      buf.resize(old + 9 + text.size());
      char* p = buf.data() + old;
      *p++ = static_cast<char>(binary_trace::kString);
      p = put_le<uint32_t>(p, it->second);
      p = put_le<uint32_t>(p, static_cast<uint32_t>(text.size()));
      std::memcpy(p, text.data(), text.size());
    }
    by_key_.emplace(key, it->second);
    return it->second;
  }

  std::unordered_map<const void*, uint32_t> by_key_;
  std::map<std::string, uint32_t, std::less<>> by_text_;
  const void* last_file_ = nullptr;
  const void* last_kind_ = nullptr;
  uint32_t last_file_id_ = 0, last_kind_id_ = 0;
};

/// The header in the trace's form: the CSV's text, or (`binary` given) the
/// binary preamble carrying that very text.
inline void write_header(fmt::memory_buffer& buf, const BinaryRecords* binary, const std::vector<kin::Axis>& axes,
                         const std::string& comment, bool servo_time = false) {
  if (!binary) return trace_header(buf, axes, comment, servo_time);
  fmt::memory_buffer text;
  trace_header(text, axes, comment, servo_time);
  BinaryRecords::header(buf, std::string_view(text.data(), text.size()));
}

/// The tag row (CSV) or record (`binary` given) of motion `m`, under trace_tag's rule.
inline void write_tag(fmt::memory_buffer& buf, BinaryRecords* binary, const interp::Motion& m, const std::string*& last,
                      int& last_line) {
  if (binary)
    binary->tag(buf, m, last, last_line);
  else
    trace_tag(buf, m, last, last_line);
}

}  // namespace pivot::sim::detail

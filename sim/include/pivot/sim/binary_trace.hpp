#pragma once
// The binary form of trace v1 (`pivot run --trace-format binary`,
// docs/trace.md "Binary trace"): the CSV's header text and its rows with
// every number as the double the CSV would print, copied, not formatted.
// Little-endian throughout:
//
//   header  magic "PIVOTBIN" (8 bytes), u32 version (1), u32 L, L bytes:
//           the CSV's header text (its `# ...` comment line and the column
//           line, each ending in '\n')
//   records each starts with a one-byte type:
//     1 string  u32 id, u32 length, the bytes (a file name, a kind label
//               such as `G01/G61`, a tag name); ids count from 0 in order
//     2 tag     i32 line, u32 name id (the CSV's `# tag <line> <name>` row)
//     3 row     i64 sample, u32 file id, i32 line, i64 n (-1: none),
//               u32 kind id, f64 per numeric column in header order (time_s,
//               the axes, cmd_x..act_k), i64 motion, f64 servo_t_s (when
//               the header has that column)
//
// The writer is sim::TraceWriter; the reader sim::TraceReader (trace_reader.hpp).

#include <bit>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace pivot::sim::binary_trace {

static_assert(std::endian::native == std::endian::little,
              "the binary trace is written and read as the host's bytes: a little-endian host");

inline constexpr std::string_view kMagic = "PIVOTBIN";
inline constexpr uint32_t kVersion = 1;
inline constexpr uint8_t kString = 1, kTag = 2, kRow = 3;
/// Bytes of the header before its text: magic, version, text length.
inline constexpr size_t kPreamble = 16;
/// Largest header text and string entry the reader accepts; a length must
/// also fit in what is left of the file (a corrupt length field is an
/// error, not an allocation).
inline constexpr uint32_t kMaxHeaderBytes = 1u << 24, kMaxStringBytes = 1u << 24;
/// The fixed part of a row before its f64 columns: type, sample, file id,
/// line, n, kind id.
inline constexpr size_t kRowLead = 1 + 8 + 4 + 4 + 8 + 4;
/// Bytes of one row record with `numbers` f64 columns before `motion`
/// (time_s, the axes and the 12 tip and axis components) and, when
/// `servo_time`, the servo_t_s column after it.
constexpr size_t row_bytes(size_t numbers, bool servo_time) {
  return kRowLead + 8 * numbers + 8 + (servo_time ? 8 : 0);
}

}  // namespace pivot::sim::binary_trace

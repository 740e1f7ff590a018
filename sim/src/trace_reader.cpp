#include "pivot/sim/trace_reader.hpp"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>

#include "pivot/sim/binary_trace.hpp"

namespace pivot::sim {
namespace {

constexpr const char* kTipNames[12] = {"act_x", "act_y", "act_z", "act_i", "act_j", "act_k",
                                       "cmd_x", "cmd_y", "cmd_z", "cmd_i", "cmd_j", "cmd_k"};
// The binary trace's columns around the axes (binary_trace.hpp).
constexpr const char* kLeadNames[5] = {"sample", "source", "n", "kind", "time_s"};
constexpr const char* kTailNames[13] = {"cmd_x", "cmd_y", "cmd_z", "cmd_i", "cmd_j", "cmd_k", "act_x",
                                        "act_y", "act_z", "act_i", "act_j", "act_k", "motion"};

template <typename T>
T get_le(const char*& p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  p += sizeof v;
  return v;
}

}  // namespace

bool TraceReader::error(std::vector<Diagnostic>& d, int line, int col, std::string msg) {
  d.push_back(Diagnostic{SourceLocation{path_, line, col}, std::move(msg), "", Severity::Error});
  return false;
}

void TraceReader::split(const std::string& text) {
  fields_.clear();
  starts_.clear();
  size_t pos = 0;
  for (;;) {
    size_t comma = text.find(',', pos);
    starts_.push_back(static_cast<int>(pos) + 1);
    fields_.push_back(text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  if (!fields_.empty() && !fields_.back().empty() && fields_.back().back() == '\r') fields_.back().pop_back();
}

namespace {
// A count column's value (sample, n, motion): a whole number that a double
// holds exactly, so that the cast to long is exact too.
bool whole_count(double v) { return std::abs(v) <= 9007199254740992.0 && v == std::trunc(v); }
}  // namespace

bool TraceReader::number(size_t col, double& out, std::vector<Diagnostic>& d) {
  const std::string& f = fields_[col];
  auto [p, ec] = std::from_chars(f.data(), f.data() + f.size(), out);
  if (f.empty() || ec != std::errc() || p != f.data() + f.size() || !std::isfinite(out))
    return error(d, line_, starts_[col], "'" + f + "' is not a number");
  return true;
}

int TraceReader::column(std::string_view name) const {
  for (size_t k = 0; k < header_.size(); ++k)
    if (header_[k] == name) return static_cast<int>(k);
  return -1;
}

bool TraceReader::error_at(std::vector<Diagnostic>& d, int64_t offset, const std::string& msg) {
  return error(d, offset <= INT_MAX ? static_cast<int>(offset) : 0, 0,
               "binary trace, byte offset " + std::to_string(offset) + ": " + msg);
}

bool TraceReader::find_columns(std::vector<Diagnostic>& d, int line) {
  for (int k = 0; k < 12; ++k) {
    tip_cols_[k] = column(kTipNames[k]);
    if (tip_cols_[k] < 0)
      return error(d, line, 1, std::string("header has no column ") + kTipNames[k] + " (not a pivot trace?)");
  }
  sample_col_ = column("sample");
  source_col_ = column("source");
  kind_col_ = column("kind");
  n_col_ = column("n");
  motion_col_ = column("motion");
  if (sample_col_ < 0 || source_col_ < 0 || kind_col_ < 0)
    return error(d, line, 1, "header needs sample, source and kind columns");
  return true;
}

bool TraceReader::open(const std::filesystem::path& p, std::vector<Diagnostic>& d) {
  path_ = p.string();
  in_.open(p, std::ios::binary);
  if (!in_) return error(d, 0, 0, "cannot open trace");
  char magic[binary_trace::kMagic.size()];
  if (in_.read(magic, sizeof magic) && std::string_view(magic, sizeof magic) == binary_trace::kMagic)
    return open_binary(p, d);
  in_.clear();
  in_.seekg(0);
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    if (text.empty() || text[0] == '#') continue;
    split(text);
    header_ = fields_;
    return find_columns(d, line_);
  }
  return error(d, line_ + 1, 1, "no header line (empty file?)");
}

bool TraceReader::read_bytes(char* out, size_t n, int64_t record, std::vector<Diagnostic>& d) {
  if (in_.read(out, static_cast<std::streamsize>(n))) {
    offset_ += static_cast<int64_t>(n);
    return true;
  }
  return error_at(d, record,
                  "the file ends inside this record (" + std::to_string(offset_ + in_.gcount() - record) +
                      " of its bytes there; truncated?)");
}

bool TraceReader::open_binary(const std::filesystem::path& p, std::vector<Diagnostic>& d) {
  binary_ = true;
  std::error_code ec;
  const auto size = std::filesystem::file_size(p, ec);
  file_size_ = ec ? -1 : static_cast<int64_t>(size);
  offset_ = static_cast<int64_t>(binary_trace::kMagic.size());
  char pre[8];
  if (!read_bytes(pre, sizeof pre, 0, d)) return false;
  const char* q = pre;
  const auto version = get_le<uint32_t>(q);
  const auto length = get_le<uint32_t>(q);
  if (version != binary_trace::kVersion)
    return error_at(d, 8, "version " + std::to_string(version) + ", this reader reads version 1");
  if (length > binary_trace::kMaxHeaderBytes ||
      (file_size_ >= 0 && static_cast<int64_t>(length) > file_size_ - offset_))
    return error_at(d, 12, "header text of " + std::to_string(length) + " bytes: beyond the file or the limit");
  std::string text(length, '\0');
  if (!read_bytes(text.data(), length, 0, d)) return false;
  // The CSV's header text: `#` comment lines, then the column line, each ending in '\n'.
  size_t start = 0;
  std::string columns;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    if (end == std::string::npos) break;
    if (text[start] != '#') {
      columns = text.substr(start, end - start);
      start = end + 1;
      break;
    }
    start = end + 1;
  }
  if (columns.empty() || start != text.size())
    return error_at(d, 16, "the header text is not comment lines and one column line, each ending in a newline");
  split(columns);
  header_ = fields_;
  if (!find_columns(d, 16)) return false;
  servo_ = header_.back() == "servo_t_s";
  const size_t tail = std::size(kTailNames) + (servo_ ? 1 : 0);
  bool layout = header_.size() >= std::size(kLeadNames) + tail;
  for (size_t k = 0; layout && k < std::size(kLeadNames); ++k) layout = header_[k] == kLeadNames[k];
  for (size_t k = 0; layout && k < std::size(kTailNames); ++k)
    layout = header_[header_.size() - tail + k] == kTailNames[k];
  if (!layout)
    return error_at(
        d, 16, "columns are not sample,source,n,kind,time_s,<axes>,cmd_x..act_k,motion[,servo_t_s]: '" + columns + "'");
  numbers_ = header_.size() - 4 - (servo_ ? 2 : 1);
  record_.resize(binary_trace::row_bytes(numbers_, servo_) - 1);
  line_ = static_cast<int>(std::min<int64_t>(offset_, INT_MAX));
  return true;
}

bool TraceReader::tag_row(const std::string& text, std::vector<Diagnostic>& d) {
  // "# tag <line> <name>"
  constexpr std::string_view kPrefix = "# tag ";
  const size_t space = text.find(' ', kPrefix.size());
  long line = 0;
  auto [p, ec] = std::from_chars(text.data() + kPrefix.size(), text.data() + text.size(), line);
  if (ec != std::errc() || space == std::string::npos || p != text.data() + space || space + 1 >= text.size())
    return error(d, line_, static_cast<int>(kPrefix.size()) + 1, "expected '# tag <line> <name>'");
  tag_ = text.substr(space + 1);
  if (!tag_.empty() && tag_.back() == '\r') tag_.pop_back();
  ++tag_stretch_;
  return true;
}

void TraceReader::fill(TraceRow& r) const {
  r.sample = static_cast<long>(r.values[static_cast<size_t>(sample_col_)]);
  r.motion = motion_col_ < 0 ? -1 : static_cast<long>(r.values[static_cast<size_t>(motion_col_)]);
  r.tag = tag_;
  r.tag_stretch = tag_stretch_;
  auto vec = [&](int first) {
    return Eigen::Vector3d(r.values[static_cast<size_t>(tip_cols_[first])],
                           r.values[static_cast<size_t>(tip_cols_[first + 1])],
                           r.values[static_cast<size_t>(tip_cols_[first + 2])]);
  };
  r.act_tip = vec(0);
  r.act_axis = vec(3);
  r.cmd_tip = vec(6);
  r.cmd_axis = vec(9);
}

bool TraceReader::decode_row(TraceRow& r, int64_t record, std::vector<Diagnostic>& d) {
  const char* p = record_.data();
  const auto sample = get_le<int64_t>(p);
  const auto file = get_le<uint32_t>(p);
  const auto line = get_le<int32_t>(p);
  const auto n = get_le<int64_t>(p);
  const auto kind = get_le<uint32_t>(p);
  for (const uint32_t id : {file, kind})
    if (id >= strings_.size())
      return error_at(d, record,
                      "row uses string id " + std::to_string(id) + ", " + std::to_string(strings_.size()) +
                          " strings defined before it");
  if (n < -1) return error_at(d, record, "row has N number " + std::to_string(n) + " (-1: none)");
  r.values.assign(header_.size(), std::numeric_limits<double>::quiet_NaN());
  r.values[0] = static_cast<double>(sample);
  if (n >= 0) r.values[2] = static_cast<double>(n);
  const size_t motion_col = 4 + numbers_;
  for (size_t k = 4; k < header_.size(); ++k) {
    const double v = k == motion_col ? static_cast<double>(get_le<int64_t>(p)) : get_le<double>(p);
    if (!std::isfinite(v)) return error_at(d, record, "column " + header_[k] + " is not a finite number");
    r.values[k] = v;
  }
  for (const size_t k : {size_t{0}, size_t{2}, motion_col})  // sample, n, motion
    if (k < header_.size() && !std::isnan(r.values[k]) && !whole_count(r.values[k]))
      return error_at(d, record, "column " + header_[k] + " is beyond 2^53");
  r.source = strings_[file];
  r.source += ':';
  r.source += std::to_string(line);
  r.line = line;
  r.n = static_cast<long>(n);
  r.kind = strings_[kind];
  fill(r);
  return true;
}

int TraceReader::next_binary(TraceRow& r, std::vector<Diagnostic>& d) {
  for (;;) {
    const int64_t record = offset_;
    line_ = static_cast<int>(std::min<int64_t>(record, INT_MAX));
    char type = 0;
    if (!in_.get(type)) return 0;  // the end, at a record boundary
    ++offset_;
    char b[8];
    switch (static_cast<uint8_t>(type)) {
      case binary_trace::kString: {
        if (!read_bytes(b, sizeof b, record, d)) return -1;
        const char* p = b;
        const auto id = get_le<uint32_t>(p);
        const auto length = get_le<uint32_t>(p);
        if (id != strings_.size()) {
          error_at(d, record, "string id " + std::to_string(id) + ", expected " + std::to_string(strings_.size()));
          return -1;
        }
        if (length > binary_trace::kMaxStringBytes ||
            (file_size_ >= 0 && static_cast<int64_t>(length) > file_size_ - offset_)) {
          error_at(d, record, "string of " + std::to_string(length) + " bytes: beyond the file or the limit");
          return -1;
        }
        std::string text(length, '\0');
        if (!read_bytes(text.data(), length, record, d)) return -1;
        strings_.push_back(std::move(text));
        break;
      }
      case binary_trace::kTag: {
        if (!read_bytes(b, sizeof b, record, d)) return -1;
        const char* p = b;
        get_le<int32_t>(p);  // the tag's source line: TraceRow does not carry it
        const auto id = get_le<uint32_t>(p);
        if (id >= strings_.size()) {
          error_at(d, record,
                   "tag uses string id " + std::to_string(id) + ", " + std::to_string(strings_.size()) +
                       " strings defined before it");
          return -1;
        }
        tag_ = strings_[id];
        ++tag_stretch_;
        break;
      }
      case binary_trace::kRow:
        if (!read_bytes(record_.data(), record_.size(), record, d) || !decode_row(r, record, d)) return -1;
        return 1;
      default: {
        error_at(d, record, "unknown record type " + std::to_string(static_cast<uint8_t>(type)));
        return -1;
      }
    }
  }
}

int TraceReader::next(TraceRow& r, std::vector<Diagnostic>& d) {
  if (binary_) return next_binary(r, d);
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    if (text.rfind("# tag ", 0) == 0) {
      if (!tag_row(text, d)) return -1;
      continue;
    }
    if (text.empty() || text[0] == '#') continue;
    split(text);
    if (fields_.size() != header_.size()) {
      error(d, line_, 1,
            "row has " + std::to_string(fields_.size()) + " fields, the header " + std::to_string(header_.size()));
      return -1;
    }
    r.values.assign(fields_.size(), std::numeric_limits<double>::quiet_NaN());
    for (size_t k = 0; k < fields_.size(); ++k) {
      const int c = static_cast<int>(k);
      if (c == source_col_ || c == kind_col_ || (c == n_col_ && fields_[k].empty())) continue;
      if (!number(k, r.values[k], d)) return -1;
      // sample, motion and n are counts: whole numbers a double holds exactly
      // (whole_count), so their cast to long is exact (the fuzzer found a
      // 113-digit sample number cast to long).
      if ((c == sample_col_ || c == motion_col_ || c == n_col_) && !whole_count(r.values[k])) {
        error(d, line_, starts_[k], "'" + fields_[k] + "' is not a whole number (column " + header_[k] + ")");
        return -1;
      }
    }
    r.source = fields_[static_cast<size_t>(source_col_)];
    r.kind = fields_[static_cast<size_t>(kind_col_)];
    const size_t colon = r.source.rfind(':');
    r.line = 0;  // "file:line"; a line part that is no number (or beyond a long) reads as 0
    if (colon != std::string::npos &&
        std::from_chars(r.source.data() + colon + 1, r.source.data() + r.source.size(), r.line).ec != std::errc())
      r.line = 0;
    r.n = n_col_ < 0 || fields_[static_cast<size_t>(n_col_)].empty()
              ? -1
              : static_cast<long>(r.values[static_cast<size_t>(n_col_)]);
    fill(r);
    return 1;
  }
  return 0;
}

bool read_trace(const std::filesystem::path& path, std::vector<TraceRow>& rows, std::vector<Diagnostic>& d) {
  TraceReader reader;
  if (!reader.open(path, d)) return false;
  rows.clear();
  TraceRow r;
  int k;
  while ((k = reader.next(r, d)) == 1) rows.push_back(r);
  return k == 0;
}

}  // namespace pivot::sim

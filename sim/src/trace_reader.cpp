#include "pivot/sim/trace_reader.hpp"

#include <charconv>
#include <cmath>
#include <limits>

namespace pivot::sim {
namespace {

constexpr const char* kTipNames[12] = {"act_x", "act_y", "act_z", "act_i", "act_j", "act_k",
                                       "cmd_x", "cmd_y", "cmd_z", "cmd_i", "cmd_j", "cmd_k"};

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

bool TraceReader::open(const std::filesystem::path& p, std::vector<Diagnostic>& d) {
  path_ = p.string();
  in_.open(p);
  if (!in_) return error(d, 0, 0, "cannot open trace");
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    if (text.empty() || text[0] == '#') continue;
    split(text);
    header_ = fields_;
    for (int k = 0; k < 12; ++k) {
      tip_cols_[k] = column(kTipNames[k]);
      if (tip_cols_[k] < 0)
        return error(d, line_, 1, std::string("header has no column ") + kTipNames[k] + " (not a pivot trace?)");
    }
    sample_col_ = column("sample");
    source_col_ = column("source");
    kind_col_ = column("kind");
    n_col_ = column("n");
    motion_col_ = column("motion");
    if (sample_col_ < 0 || source_col_ < 0 || kind_col_ < 0)
      return error(d, line_, 1, "header needs sample, source and kind columns");
    return true;
  }
  return error(d, line_ + 1, 1, "no header line (empty file?)");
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

int TraceReader::next(TraceRow& r, std::vector<Diagnostic>& d) {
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
    }
    r.sample = static_cast<long>(r.values[static_cast<size_t>(sample_col_)]);
    r.source = fields_[static_cast<size_t>(source_col_)];
    r.kind = fields_[static_cast<size_t>(kind_col_)];
    const size_t colon = r.source.rfind(':');
    r.line = colon == std::string::npos ? 0 : std::atol(r.source.c_str() + colon + 1);
    r.n = n_col_ < 0 || fields_[static_cast<size_t>(n_col_)].empty()
              ? -1
              : static_cast<long>(r.values[static_cast<size_t>(n_col_)]);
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

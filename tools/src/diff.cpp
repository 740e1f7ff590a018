#include "pivot/app/diff.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

namespace pivot::app {
namespace {

struct Row {
  long sample = 0;
  std::string source;
  long line = 0;                // source line number (file part ignored)
  std::array<double, 6> v{};    // tip x y z, axis i j k
};

class TraceReader {
 public:
  TraceReader(const std::filesystem::path& p, DiffWhich which, std::vector<Diagnostic>& d)
      : path_(p.string()), in_(p), which_(which), diags_(d) {}

  bool open() {
    if (!in_) return error(0, 0, "cannot open trace");
    std::string text;
    while (std::getline(in_, text)) {
      ++line_;
      if (text.empty() || text[0] == '#') continue;
      split(text);
      auto find = [&](const std::string& name) {
        for (size_t k = 0; k < fields_.size(); ++k)
          if (fields_[k] == name) return static_cast<int>(k);
        return -1;
      };
      sample_col_ = find("sample");
      source_col_ = find("source");
      const char* pre = which_ == DiffWhich::Actual ? "act_" : "cmd_";
      const char* names[6] = {"x", "y", "z", "i", "j", "k"};
      for (int k = 0; k < 6; ++k) {
        cols_[static_cast<size_t>(k)] = find(std::string(pre) + names[k]);
        if (cols_[static_cast<size_t>(k)] < 0)
          return error(line_, 1, std::string("header has no column ") + pre + names[k] + " (not a pivot trace?)");
      }
      if (sample_col_ < 0 || source_col_ < 0) return error(line_, 1, "header needs sample and source columns");
      return true;
    }
    return error(line_ + 1, 1, "no header line (empty file?)");
  }

  /// 1 = row read, 0 = end, -1 = error
  int next(Row& r) {
    std::string text;
    while (std::getline(in_, text)) {
      ++line_;
      if (text.empty() || text[0] == '#') continue;
      split(text);
      int need = std::max({sample_col_, source_col_, cols_[0], cols_[1], cols_[2], cols_[3], cols_[4], cols_[5]});
      if (static_cast<int>(fields_.size()) <= need)
      {
        error(line_, 1, "row has " + std::to_string(fields_.size()) + " fields, expected at least " +
                            std::to_string(need + 1));
        return -1;
      }
      double s = 0;
      if (!number(sample_col_, s)) return -1;
      r.sample = static_cast<long>(s);
      r.source = fields_[static_cast<size_t>(source_col_)];
      size_t colon = r.source.rfind(':');
      r.line = colon == std::string::npos ? 0 : std::atol(r.source.c_str() + colon + 1);
      for (int k = 0; k < 6; ++k)
        if (!number(cols_[static_cast<size_t>(k)], r.v[static_cast<size_t>(k)])) return -1;
      return 1;
    }
    return 0;
  }

 private:
  bool error(int line, int col, std::string msg) {
    diags_.push_back(Diagnostic{SourceLocation{path_, line, col}, std::move(msg), "", Severity::Error});
    return false;
  }
  void split(const std::string& text) {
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
  bool number(int col, double& out) {
    const std::string& f = fields_[static_cast<size_t>(col)];
    auto [p, ec] = std::from_chars(f.data(), f.data() + f.size(), out);
    if (ec != std::errc() || p != f.data() + f.size() || !std::isfinite(out))
      return error(line_, starts_[static_cast<size_t>(col)], "'" + f + "' is not a number");
    return true;
  }

  std::string path_;
  std::ifstream in_;
  DiffWhich which_;
  std::vector<Diagnostic>& diags_;
  int line_ = 0;
  int sample_col_ = -1, source_col_ = -1;
  std::array<int, 6> cols_{};
  std::vector<std::string> fields_;
  std::vector<int> starts_;
};

}  // namespace

bool diff_traces(const std::filesystem::path& a, const std::filesystem::path& b, const DiffOptions& o,
                 DiffResult& res, std::vector<Diagnostic>& diags) {
  TraceReader ra(a, o.which, diags), rb(b, o.which, diags);
  bool ok_a = ra.open();
  bool ok_b = rb.open();
  if (!ok_a || !ok_b) return false;
  res = DiffResult{};
  double sum_tip2 = 0, sum_axis2 = 0;
  auto compare = [&](const Row& x, const Row& y) {
    double dx = x.v[0] - y.v[0], dy = x.v[1] - y.v[1], dz = x.v[2] - y.v[2];
    double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    double dot = x.v[3] * y.v[3] + x.v[4] * y.v[4] + x.v[5] * y.v[5];
    double cx = x.v[4] * y.v[5] - x.v[5] * y.v[4], cy = x.v[5] * y.v[3] - x.v[3] * y.v[5],
           cz = x.v[3] * y.v[4] - x.v[4] * y.v[3];
    double ang = std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), dot) * 180.0 / std::numbers::pi;
    ++res.compared;
    sum_tip2 += d * d;
    sum_axis2 += ang * ang;
    if (d > res.max_tip_mm) {
      res.max_tip_mm = d;
      res.max_tip_sample = x.sample;
    }
    res.max_axis_deg = std::max(res.max_axis_deg, ang);
    if (d > o.tol_mm && res.first_beyond < 0) {
      res.first_beyond = x.sample;
      res.first_beyond_source = x.source;
      res.first_beyond_mm = d;
    }
  };
  Row x, y;
  if (o.align == DiffAlign::Sample) {
    for (;;) {
      int ka = ra.next(x), kb = rb.next(y);
      if (ka < 0 || kb < 0) return false;
      if (ka == 0 && kb == 0) break;
      if (ka == 0) { ++res.only_in_b; continue; }
      if (kb == 0) { ++res.only_in_a; continue; }
      compare(x, y);
    }
  } else {
    // k-th sample of source line L in A against the k-th of line L in B
    std::map<long, std::vector<Row>> by_line;
    int k;
    while ((k = rb.next(y)) == 1) by_line[y.line].push_back(y);
    if (k < 0) return false;
    std::map<long, size_t> used;
    while ((k = ra.next(x)) == 1) {
      auto it = by_line.find(x.line);
      size_t& u = used[x.line];
      if (it == by_line.end() || u >= it->second.size()) {
        ++res.only_in_a;
        continue;
      }
      compare(x, it->second[u++]);
    }
    if (k < 0) return false;
    for (const auto& [line, rows] : by_line) res.only_in_b += static_cast<long>(rows.size() - used[line]);
  }
  if (res.compared > 0) {
    res.rms_tip_mm = std::sqrt(sum_tip2 / static_cast<double>(res.compared));
    res.rms_axis_deg = std::sqrt(sum_axis2 / static_cast<double>(res.compared));
  }
  return true;
}

}  // namespace pivot::app

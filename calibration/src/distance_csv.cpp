// `# pivot aacmm v1` measurement files and `i,j` pair files.
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "pivot/calibration/distance.hpp"

namespace pivot::calib {

namespace {

constexpr const char* kMagic = "# pivot aacmm v1";
constexpr const char* kHeader = "pose,L1_mm,L2_mm,L3_mm,A_deg,C_deg,x_mm,y_mm,z_mm";
constexpr const char* kPairHeader = "i,j";

void error(std::vector<Diagnostic>& diags, const std::string& file, int line, int col, std::string msg) {
  Diagnostic d;
  d.where = SourceLocation{file, line, col};
  d.message = std::move(msg);
  diags.push_back(std::move(d));
}

struct Field {
  std::string_view text;
  int column = 1;  // 1-based
};

std::vector<Field> split(std::string_view line) {
  std::vector<Field> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
    std::string_view t = line.substr(start, end - start);
    int col = static_cast<int>(start) + 1;
    while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) {
      t.remove_prefix(1);
      ++col;
    }
    while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.remove_suffix(1);
    out.push_back(Field{t, col});
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

bool to_double(std::string_view t, double& v) {
  if (t.empty()) return false;
  if (t.front() == '+') t.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  return ec == std::errc() && ptr == t.data() + t.size();
}

bool to_int(std::string_view t, long long& v) {
  if (t.empty()) return false;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  return ec == std::errc() && ptr == t.data() + t.size();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string l; std::getline(ss, l);) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    out.push_back(std::move(l));
  }
  return out;
}

bool slurp(const std::filesystem::path& path, std::string& text, std::vector<Diagnostic>& diags) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error(diags, path.string(), 0, 0, "cannot open file");
    return false;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  text = ss.str();
  return true;
}

std::string fmt_num(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace

bool parse_aacmm_csv(const std::string& text, const std::string& file, AacmmData& data,
                     std::vector<Diagnostic>& diags) {
  const std::size_t before = diags.size();
  data = AacmmData{};
  data.file = file;
  const std::vector<std::string> lines = lines_of(text);
  if (lines.empty() || lines[0] != kMagic) {
    error(diags, file, 1, 1, std::string("expected '") + kMagic + "' as the first line");
    return false;
  }
  std::size_t i = 1;
  for (; i < lines.size() && !lines[i].empty() && lines[i][0] == '#'; ++i) {
    const std::string& l = lines[i];
    const std::size_t colon = l.find(':');
    if (colon != std::string::npos) {
      std::string key = l.substr(1, colon - 1);
      std::string value = l.substr(colon + 1);
      auto trim = [](std::string& s) {
        while (!s.empty() && s.front() == ' ') s.erase(s.begin());
        while (!s.empty() && s.back() == ' ') s.pop_back();
      };
      trim(key);
      trim(value);
      if (key == "machine") data.machine = value;
    }
  }
  if (i >= lines.size() || lines[i] != kHeader) {
    error(diags, file, static_cast<int>(i) + 1, 1, std::string("expected the header '") + kHeader + "'");
    return false;
  }
  std::map<std::array<double, 5>, int> seen;  // joint readings -> pose
  for (++i; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    const std::string& l = lines[i];
    if (l.empty() || l[0] == '#') continue;
    const std::vector<Field> f = split(l);
    if (f.size() != 9) {
      error(diags, file, line, 1, "expected 9 fields (" + std::string(kHeader) + "), got " + std::to_string(f.size()));
      continue;
    }
    long long pose = 0;
    if (!to_int(f[0].text, pose)) {
      error(diags, file, line, f[0].column, "pose: expected a 0-based integer, got '" + std::string(f[0].text) + "'");
      continue;
    }
    if (pose != static_cast<long long>(data.poses.size())) {
      error(diags, file, line, f[0].column,
            "pose: expected " + std::to_string(data.poses.size()) + " (poses are numbered 0, 1, ... in order), got " +
                std::to_string(pose));
      continue;
    }
    double v[8];
    bool ok = true;
    static const char* kNames[8] = {"L1_mm", "L2_mm", "L3_mm", "A_deg", "C_deg", "x_mm", "y_mm", "z_mm"};
    for (int k = 0; k < 8; ++k) {
      if (!to_double(f[k + 1].text, v[k]) || !std::isfinite(v[k])) {
        error(diags, file, line, f[k + 1].column,
              std::string(kNames[k]) + ": expected a finite number, got '" + std::string(f[k + 1].text) + "'");
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    const std::array<double, 5> key = {v[0], v[1], v[2], v[3], v[4]};
    const auto it = seen.find(key);
    if (it != seen.end()) {
      error(diags, file, line, f[1].column,
            "duplicated pose: the same axis readings as pose " + std::to_string(it->second) + " (line " +
                std::to_string(data.poses[static_cast<std::size_t>(it->second)].line) +
                "); its distance would carry no information");
      continue;
    }
    seen.emplace(key, static_cast<int>(data.poses.size()));
    AacmmPose p;
    p.q << v[0], v[1], v[2], v[3] * M_PI / 180.0, v[4] * M_PI / 180.0;
    p.point_mm = Eigen::Vector3d(v[5], v[6], v[7]);
    p.line = line;
    data.poses.push_back(p);
  }
  if (diags.size() == before && data.poses.size() < 2)
    error(diags, file, static_cast<int>(lines.size()), 1,
          "need at least 2 poses, got " + std::to_string(data.poses.size()));
  if (diags.size() == before) data.pairs = all_pairs(static_cast<int>(data.poses.size()));
  return diags.size() == before;
}

bool read_aacmm_csv(const std::filesystem::path& path, AacmmData& data, std::vector<Diagnostic>& diags) {
  std::string text;
  if (!slurp(path, text, diags)) return false;
  return parse_aacmm_csv(text, path.string(), data, diags);
}

bool parse_pairs_csv(const std::string& text, const std::string& file, AacmmData& data,
                     std::vector<Diagnostic>& diags) {
  const std::size_t before = diags.size();
  const std::vector<std::string> lines = lines_of(text);
  if (lines.empty() || lines[0] != kPairHeader) {
    error(diags, file, 1, 1, std::string("expected the header '") + kPairHeader + "'");
    return false;
  }
  const long long n = static_cast<long long>(data.poses.size());
  std::vector<std::pair<int, int>> pairs;
  std::map<std::pair<int, int>, int> seen;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    if (lines[i].empty() || lines[i][0] == '#') continue;
    const std::vector<Field> f = split(lines[i]);
    if (f.size() != 2) {
      error(diags, file, line, 1, "expected 2 fields (i,j), got " + std::to_string(f.size()));
      continue;
    }
    long long v[2];
    bool ok = true;
    for (int k = 0; k < 2; ++k) {
      if (!to_int(f[k].text, v[k])) {
        error(diags, file, line, f[k].column,
              std::string(k ? "j" : "i") + ": expected a 0-based pose number, got '" + std::string(f[k].text) + "'");
        ok = false;
        break;
      }
      if (v[k] < 0 || v[k] >= n) {
        error(diags, file, line, f[k].column,
              std::string(k ? "j" : "i") + ": pose " + std::to_string(v[k]) + " out of range (the data has poses 0.." +
                  std::to_string(n - 1) + ")");
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    if (v[0] == v[1]) {
      error(diags, file, line, f[1].column, "j: a pose paired with itself (" + std::to_string(v[0]) + ")");
      continue;
    }
    const std::pair<int, int> key(static_cast<int>(std::min(v[0], v[1])), static_cast<int>(std::max(v[0], v[1])));
    const auto it = seen.find(key);
    if (it != seen.end()) {
      error(diags, file, line, 1, "duplicated pair (first on line " + std::to_string(it->second) + ")");
      continue;
    }
    seen.emplace(key, line);
    pairs.emplace_back(static_cast<int>(v[0]), static_cast<int>(v[1]));
  }
  if (diags.size() == before && pairs.empty()) error(diags, file, 1, 1, "no pairs");
  if (diags.size() != before) return false;
  data.pairs = std::move(pairs);
  return true;
}

bool read_pairs_csv(const std::filesystem::path& path, AacmmData& data, std::vector<Diagnostic>& diags) {
  std::string text;
  if (!slurp(path, text, diags)) return false;
  return parse_pairs_csv(text, path.string(), data, diags);
}

std::vector<std::pair<int, int>> all_pairs(int poses) {
  std::vector<std::pair<int, int>> out;
  for (int i = 0; i < poses; ++i)
    for (int j = i + 1; j < poses; ++j) out.emplace_back(i, j);
  return out;
}

std::string format_aacmm_csv(const AacmmData& data) {
  std::string s = std::string(kMagic) + "\n";
  if (!data.machine.empty()) s += "# machine: " + data.machine + "\n";
  s += std::string(kHeader) + "\n";
  for (std::size_t i = 0; i < data.poses.size(); ++i) {
    const AacmmPose& p = data.poses[i];
    s += std::to_string(i) + "," + fmt_num(p.q(0), 6) + "," + fmt_num(p.q(1), 6) + "," + fmt_num(p.q(2), 6) + "," +
         fmt_num(p.q(3) * 180.0 / M_PI, 9) + "," + fmt_num(p.q(4) * 180.0 / M_PI, 9) + "," +
         fmt_num(p.point_mm.x(), 6) + "," + fmt_num(p.point_mm.y(), 6) + "," + fmt_num(p.point_mm.z(), 6) + "\n";
  }
  return s;
}

std::string format_pairs_csv(const AacmmData& data) {
  std::string s = std::string(kPairHeader) + "\n";
  for (const auto& [i, j] : data.pairs) s += std::to_string(i) + "," + std::to_string(j) + "\n";
  return s;
}

}  // namespace pivot::calib

// Reader for the whitespace-separated circle-point file and the split of its
// rows into one-joint groups (see axis_track.hpp).

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "fields.hpp"
#include "pivot/calibration/axis_track.hpp"
#include "pivot/kinematics/units.hpp"

namespace pivot::calib {
namespace {

Diagnostic error_at(const std::string& file, int line, int column, std::string message) {
  Diagnostic d;
  d.where = SourceLocation{file, line, column};
  d.message = std::move(message);
  return d;
}

using detail::Field;
using detail::split_fields;

// 0 = ok, 1 = not a number, 2 = not finite
int parse_number(std::string_view s, double& v) {
  std::string_view t = s;
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  const char* end = t.data() + t.size();
  std::from_chars_result r = std::from_chars(t.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end) return 1;
  if (!std::isfinite(v)) return 2;
  return 0;
}

std::string joint_list(const std::vector<int>& joints) {
  std::string out;
  for (size_t k = 0; k < joints.size(); ++k) {
    if (k > 0) out += k + 1 == joints.size() ? " and " : ", ";
    out += 'J';
    out += std::to_string(joints[k]);
  }
  return out;
}

}  // namespace

TrackReadResult parse_track(std::string_view text, std::string file, int smr_count) {
  TrackReadResult result;
  TrackData data;
  data.file = file;
  data.smr_count = smr_count;
  const int expected = 3 * smr_count + 12;
  int line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    std::vector<Field> fields = split_fields(line);
    if (fields.empty() || fields.front().text.front() == '#') continue;
    if (static_cast<int>(fields.size()) != expected) {
      int column = static_cast<int>(fields.size()) > expected
                       ? fields[static_cast<size_t>(expected)].column
                       : static_cast<int>(line.size() - (!line.empty() && line.back() == '\r' ? 1 : 0)) + 1;
      result.diagnostics.push_back(
          error_at(file, line_no, column,
                   "expected " + std::to_string(expected) + " numbers (x y z of " + std::to_string(smr_count) +
                       " SMRs, 6 controller values, J1..J6), got " + std::to_string(fields.size())));
      continue;
    }
    TrackRow row;
    row.line = line_no;
    row.smr_mm.resize(static_cast<size_t>(smr_count));
    bool ok = true;
    for (int k = 0; k < expected; ++k) {
      const Field& f = fields[static_cast<size_t>(k)];
      double v = 0;
      int status = parse_number(f.text, v);
      if (status != 0) {
        std::string message = "'";
        message.append(f.text);
        message.append(status == 1 ? "' is not a number" : "' is not a finite number");
        result.diagnostics.push_back(error_at(file, line_no, f.column, std::move(message)));
        ok = false;
        break;
      }
      if (k < 3 * smr_count)
        row.smr_mm[static_cast<size_t>(k / 3)][k % 3] = v;
      else if (k >= 3 * smr_count + 6)
        row.joints_deg[static_cast<size_t>(k - 3 * smr_count - 6)] = v;
    }
    if (ok) data.rows.push_back(std::move(row));
  }
  if (data.rows.empty() && result.diagnostics.empty())
    result.diagnostics.push_back(error_at(file, line_no > 0 ? line_no : 1, 1, "no data rows (empty file?)"));
  if (!has_error(result.diagnostics)) result.data = std::move(data);
  return result;
}

TrackReadResult read_track_file(const std::filesystem::path& path, int smr_count) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    TrackReadResult r;
    r.diagnostics.push_back(error_at(path.string(), 0, 0, "cannot open file"));
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_track(ss.str(), path.string(), smr_count);
}

std::vector<JointTrack> split_by_joint(const TrackData& data, const SplitOptions& options,
                                       std::vector<Diagnostic>& diagnostics) {
  const size_t n = data.rows.size();
  // Physical joint angles: with the FANUC coupling the elbow is J3 + J2.
  std::vector<std::array<double, 6>> q(n);
  for (size_t i = 0; i < n; ++i) {
    q[i] = data.rows[i].joints_deg;
    if (options.fanuc_j2_j3_coupling) q[i][2] += q[i][1];
  }
  auto changed = [&](size_t a, size_t b) {
    std::vector<int> out;
    for (int j = 0; j < 6; ++j)
      if (std::abs(q[a][static_cast<size_t>(j)] - q[b][static_cast<size_t>(j)]) > options.same_angle_tol_deg)
        out.push_back(j + 1);
    return out;
  };
  std::vector<JointTrack> groups;
  size_t i = 0;
  while (i < n) {
    size_t j = i + 1;
    while (j < n && changed(i, j).empty()) ++j;
    if (j >= n) {
      diagnostics.push_back(error_at(data.file, data.rows[i].line, 1,
                                     "no joint moves from this line to the end of the file; expected a "
                                     "group of at least " +
                                         std::to_string(options.min_poses) + " poses"));
      break;
    }
    std::vector<int> moving = changed(i, j);
    if (moving.size() != 1) {
      diagnostics.push_back(error_at(data.file, data.rows[j].line, 1,
                                     joint_list(moving) + " change at once (from line " +
                                         std::to_string(data.rows[i].line) + "); expected one joint to move per group" +
                                         (options.fanuc_j2_j3_coupling ? "" : " (FANUC J2/J3 coupling is off)")));
      i = j;
      continue;
    }
    const int joint = moving.front();
    size_t end = j + 1;
    while (end < n) {
      std::vector<int> c = changed(i, end);
      if (c.size() > 1 || (c.size() == 1 && c.front() != joint)) break;
      ++end;
    }
    JointTrack t;
    t.joint = joint;
    t.start_deg = q[i];
    for (size_t k = i; k < end; ++k) {
      t.lines.push_back(data.rows[k].line);
      t.angle_rad.push_back(q[k][static_cast<size_t>(joint - 1)] * kin::units::kRadPerDeg);
      t.smr_mm.push_back(data.rows[k].smr_mm);
    }
    if (static_cast<int>(t.lines.size()) < options.min_poses) {
      diagnostics.push_back(error_at(data.file, t.lines.front(), 1,
                                     "joint J" + std::to_string(joint) + " group (lines " +
                                         std::to_string(t.lines.front()) + "-" + std::to_string(t.lines.back()) +
                                         ") has " + std::to_string(t.lines.size()) + " poses; at least " +
                                         std::to_string(options.min_poses) + " needed for a leave-one-pose-out fit"));
    } else {
      groups.push_back(std::move(t));
    }
    i = end;
  }
  return groups;
}

}  // namespace pivot::calib

#include "pivot/machines/robot.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace pivot::machines {

namespace {

struct Reader {
  std::string file;
  std::vector<Diagnostic>& diags;
  bool error(const YAML::Mark& m, const std::string& msg) {
    diags.push_back(Diagnostic{SourceLocation{file, m.line + 1, m.column + 1}, msg, "", Severity::Error});
    return false;
  }
  bool number(const YAML::Node& n, const std::string& what, double& v) {
    if (!n.IsScalar() || n.Tag() == "!") return error(n.Mark(), what + ": expected a plain number");
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      return error(n.Mark(), what + ": expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) return error(n.Mark(), what + ": expected a finite number, got '" + n.Scalar() + "'");
    return true;
  }
  // Keys of a map: unknown / duplicate -> errors.
  void keys(const YAML::Node& map, const std::set<std::string>& known, const std::string& where) {
    std::set<std::string> seen;
    for (const auto& kv : map) {
      const std::string k = kv.first.Scalar();
      if (!known.count(k)) {
        std::string list;
        for (const std::string& s : known) list += (list.empty() ? "" : ", ") + s;
        error(kv.first.Mark(), "unknown key '" + k + "' in " + where + " (known: " + list + ")");
      }
      if (!seen.insert(k).second) error(kv.first.Mark(), "duplicate key '" + k + "' in " + where);
    }
  }
};

}  // namespace

RobotLoadResult load_robot_text(const std::string& text, const std::string& file) {
  RobotLoadResult out;
  Reader rd{file, out.diagnostics};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    rd.error(e.mark, "YAML: " + e.msg);
    return out;
  }
  if (!root.IsMap()) {
    rd.error(root.Mark(), "a robot file is a mapping (name, kind, dh, ...)");
    return out;
  }
  rd.keys(root, {"name", "kind", "source", "dh", "gravity_base", "limits_deg"}, "the robot file");
  RobotConfig c;
  c.file = file;
  for (auto& l : c.limits_deg) l = {-1e9, 1e9};
  if (const YAML::Node n = root["name"]; !n || !n.IsScalar()) {
    rd.error(root.Mark(), "missing key 'name'");
  } else {
    c.robot.name = n.Scalar();
    bool ok = !c.robot.name.empty();
    for (char ch : c.robot.name) ok = ok && ((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '-');
    if (!ok) rd.error(n.Mark(), "key 'name': expected [a-z0-9-]+, got '" + c.robot.name + "'");
  }
  if (const YAML::Node n = root["kind"]; !n || !n.IsScalar())
    rd.error(root.Mark(), "missing key 'kind'");
  else if (n.Scalar() != "serial-robot")
    rd.error(n.Mark(), "key 'kind': a robot file has kind 'serial-robot', got '" + n.Scalar() + "'");
  if (const YAML::Node n = root["source"]) c.source = n.IsScalar() ? n.Scalar() : "";
  if (const YAML::Node n = root["dh"]; !n) {
    rd.error(root.Mark(), "missing key 'dh' (6 links {d_mm, a_mm, alpha_deg, theta_offset_deg})");
  } else if (!n.IsSequence() || n.size() != 6) {
    rd.error(n.Mark(), "key 'dh': expected a list of 6 links, got " +
                           (n.IsSequence() ? std::to_string(n.size()) : std::string("no list")));
  } else {
    for (size_t i = 0; i < 6; ++i) {
      const YAML::Node L = n[i];
      const std::string where = "dh link " + std::to_string(i + 1);
      if (!L.IsMap()) {
        rd.error(L.Mark(), where + ": expected {d_mm, a_mm, alpha_deg, theta_offset_deg}");
        continue;
      }
      rd.keys(L, {"d_mm", "a_mm", "alpha_deg", "theta_offset_deg"}, where);
      double v[4] = {0, 0, 0, 0};
      const char* names[4] = {"d_mm", "a_mm", "alpha_deg", "theta_offset_deg"};
      for (int q = 0; q < 4; ++q) {
        const YAML::Node x = L[names[q]];
        if (!x)
          rd.error(L.Mark(), where + ": missing key '" + names[q] + "'");
        else
          rd.number(x, where + " " + names[q], v[q]);
      }
      c.robot.links[i] = {v[0], v[1], v[2] * M_PI / 180.0, v[3] * M_PI / 180.0};
    }
  }
  if (const YAML::Node n = root["gravity_base"]) {
    if (!n.IsSequence() || n.size() != 3)
      rd.error(n.Mark(), "key 'gravity_base': expected [x, y, z]");
    else {
      Eigen::Vector3d g;
      bool ok = true;
      for (size_t a = 0; a < 3; ++a) ok = rd.number(n[a], "gravity_base", g(static_cast<Eigen::Index>(a))) && ok;
      if (ok && g.norm() < 1e-12)
        rd.error(n.Mark(), "key 'gravity_base': must be non-zero");
      else if (ok)
        c.robot.gravity_base = g.normalized();
    }
  }
  if (const YAML::Node n = root["limits_deg"]) {
    if (!n.IsSequence() || n.size() != 6)
      rd.error(n.Mark(), "key 'limits_deg': expected 6 [min, max] pairs");
    else
      for (size_t i = 0; i < 6; ++i) {
        const YAML::Node l = n[i];
        double lo = 0, hi = 0;
        if (!l.IsSequence() || l.size() != 2) {
          rd.error(l.Mark(), "limits_deg: expected [min, max]");
          continue;
        }
        if (rd.number(l[0], "limits_deg", lo) && rd.number(l[1], "limits_deg", hi)) {
          if (!(lo < hi)) rd.error(l.Mark(), "limits_deg: min must be < max");
          c.limits_deg[i] = {lo, hi};
        }
      }
  }
  if (!has_error(out.diagnostics)) out.config = c;
  return out;
}

RobotLoadResult load_robot(const std::filesystem::path& yaml) {
  std::ifstream in(yaml, std::ios::binary);
  if (!in) {
    RobotLoadResult r;
    r.diagnostics.push_back(Diagnostic{SourceLocation{yaml.string(), 0, 0}, "cannot read file", "", Severity::Error});
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return load_robot_text(ss.str(), yaml.string());
}

bool is_robot_file(const std::filesystem::path& yaml) {
  try {
    const YAML::Node root = YAML::LoadFile(yaml.string());
    return root.IsMap() && root["kind"] && root["kind"].IsScalar() && root["kind"].Scalar() == "serial-robot";
  } catch (...) {
    return false;
  }
}

}  // namespace pivot::machines

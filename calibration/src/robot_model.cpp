// Saved robot models (JSON): writer, and a reader on yaml-cpp (JSON is a
// subset of YAML 1.2 flow style), errors at file:line:col.
//
// {
//   "format": "pivot-robot-model v1",
//   "machine": "abb-irb120",
//   "joints": "measured" | "commanded",
//   "dh": [[d_mm, a_mm, alpha_deg, theta_offset_deg] x 6],
//   "gravity_base": [gx, gy, gz],
//   "reflectors": [true, true, true],
//   "effects": ["compliance.J2", ...],
//   "drift_fixed": false, "fixed_gate_mm": 0.1,
//   "fixed_reference_mm": [[x, y, z] | null, x 3],
//   "parameters": {"base.tx": ..., every slot by name (mm, rad, rad/mm, mm/pose, poses)},
//   "fit": {...}   (informational, ignored by the reader)
// }

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>

#include "pivot/calibration/robot_calibrate.hpp"

namespace pivot::calib {

namespace {

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string num6(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6f", v);
  return b;
}
std::string quoted(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}
std::string stats_json(const ErrorStats& s) {
  return "{\"n\": " + std::to_string(s.n) + ", \"rms_mm\": " + num6(s.rms_mm) + ", \"p95_mm\": " + num6(s.p95_mm) +
         ", \"max_mm\": " + num6(s.max_mm) + "}";
}

}  // namespace

std::string robot_model_json(const RobotModel& m, const RobotCalibrationReport* rep) {
  std::string s = "{\n  \"format\": \"pivot-robot-model v1\",\n";
  s += "  \"machine\": " + quoted(m.robot.name) + ",\n";
  s += std::string("  \"joints\": \"") + joint_source_name(m.joints) + "\",\n  \"dh\": [";
  for (size_t i = 0; i < 6; ++i) {
    const kin::DhLink& L = m.robot.links[i];
    s += (i ? ", [" : "[") + num(L.d_mm) + ", " + num(L.a_mm) + ", " + num(L.alpha_rad * 180 / M_PI) + ", " +
         num(L.theta_offset_rad * 180 / M_PI) + "]";
  }
  s += "],\n  \"gravity_base\": [" + num(m.robot.gravity_base.x()) + ", " + num(m.robot.gravity_base.y()) + ", " +
       num(m.robot.gravity_base.z()) + "],\n";
  s += "  \"reflectors\": [";
  for (size_t k = 0; k < 3; ++k) s += std::string(k ? ", " : "") + (m.reflectors[k] ? "true" : "false");
  s += "],\n  \"effects\": [";
  for (size_t i = 0; i < m.effects.size(); ++i) s += (i ? ", " : "") + quoted(m.effects[i]);
  s += "],\n  \"drift_fixed\": " + std::string(m.drift_fixed ? "true" : "false") +
       ",\n  \"fixed_gate_mm\": " + num(m.fixed_gate_mm) + ",\n  \"fixed_reference_mm\": [";
  for (size_t j = 0; j < 3; ++j) {
    s += j ? ", " : "";
    if (!m.fixed_ref_ok[j])
      s += "null";
    else
      s += "[" + num(m.fixed_ref_mm[j].x()) + ", " + num(m.fixed_ref_mm[j].y()) + ", " + num(m.fixed_ref_mm[j].z()) +
           "]";
  }
  s += "],\n  \"parameters\": {\n";
  for (int i = 0; i < robot_effect::kCount; ++i)
    s += "    " + quoted(robot_slot_name(i)) + ": " + num(m.p(i)) + (i + 1 < robot_effect::kCount ? ",\n" : "\n");
  s += "  }";
  if (rep) {
    s += ",\n  \"fit\": {\n    \"poses\": " + std::to_string(rep->final_poses) +
         ",\n    \"all_rows\": " + stats_json(rep->final_fit) + ",\n    \"steps\": [";
    for (size_t i = 0; i < rep->steps.size(); ++i)
      s += std::string(i ? ",\n      " : "\n      ") + "{\"step\": " + quoted(rep->steps[i].name) +
           ", \"parameters\": " + std::to_string(rep->steps[i].parameters) +
           ", \"fit\": " + stats_json(rep->steps[i].fit) + ", \"validation\": " + stats_json(rep->steps[i].validation) +
           "}";
    s += "\n    ]\n  }";
  }
  s += "\n}\n";
  return s;
}

bool read_robot_model(const std::string& text, const std::string& file, RobotModel& m,
                      std::vector<Diagnostic>& diagnostics) {
  auto err = [&](const YAML::Mark& mk, const std::string& msg) {
    diagnostics.push_back(Diagnostic{SourceLocation{file, mk.line + 1, mk.column + 1}, msg, "", Severity::Error});
    return false;
  };
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return err(e.mark, "not a JSON model: " + e.msg);
  }
  if (!root.IsMap()) return err(root.Mark(), "a robot model is a JSON object");
  m = RobotModel{};
  auto need = [&](const char* key) -> YAML::Node {
    YAML::Node n = root[key];
    if (!n) err(root.Mark(), std::string("missing key '") + key + "'");
    return n;
  };
  auto number = [&](const YAML::Node& n, double& v) {
    try {
      if (!n.IsScalar()) return err(n.Mark(), "expected a number");
      v = n.as<double>();
      if (!std::isfinite(v)) return err(n.Mark(), "expected a finite number");
      return true;
    } catch (const YAML::Exception&) {
      return err(n.Mark(), "expected a number, got '" + n.Scalar() + "'");
    }
  };
  auto boolean = [&](const YAML::Node& n, bool& v) {
    if (!n.IsScalar() || (n.Scalar() != "true" && n.Scalar() != "false"))
      return err(n.Mark(), "expected true or false");
    v = n.Scalar() == "true";
    return true;
  };
  const size_t before = diagnostics.size();
  YAML::Node f = need("format");
  if (f && (!f.IsScalar() || f.Scalar() != "pivot-robot-model v1"))
    err(f.Mark(), "format must be \"pivot-robot-model v1\"");
  if (YAML::Node n = need("machine")) m.robot.name = n.IsScalar() ? n.Scalar() : "";
  if (YAML::Node n = need("joints")) {
    if (n.IsScalar() && n.Scalar() == "measured")
      m.joints = JointSource::Measured;
    else if (n.IsScalar() && n.Scalar() == "commanded")
      m.joints = JointSource::Commanded;
    else
      err(n.Mark(), "joints must be \"measured\" or \"commanded\"");
  }
  if (YAML::Node n = need("dh")) {
    if (!n.IsSequence() || n.size() != 6)
      err(n.Mark(), "dh: expected 6 links [d_mm, a_mm, alpha_deg, theta_offset_deg]");
    else
      for (size_t i = 0; i < 6; ++i) {
        const YAML::Node L = n[i];
        if (!L.IsSequence() || L.size() != 4) {
          err(L.Mark(), "dh link: expected [d_mm, a_mm, alpha_deg, theta_offset_deg]");
          continue;
        }
        double v[4] = {0, 0, 0, 0};
        for (size_t q = 0; q < 4; ++q) number(L[q], v[q]);
        m.robot.links[i] = {v[0], v[1], v[2] * M_PI / 180, v[3] * M_PI / 180};
      }
  }
  if (YAML::Node n = need("gravity_base")) {
    if (!n.IsSequence() || n.size() != 3)
      err(n.Mark(), "gravity_base: expected [x, y, z]");
    else {
      for (size_t a = 0; a < 3; ++a) number(n[a], m.robot.gravity_base(static_cast<Eigen::Index>(a)));
      if (m.robot.gravity_base.norm() < 1e-9)
        err(n.Mark(), "gravity_base must be non-zero");
      else
        m.robot.gravity_base.normalize();
    }
  }
  if (YAML::Node n = need("reflectors")) {
    if (!n.IsSequence() || n.size() != 3)
      err(n.Mark(), "reflectors: expected [bool, bool, bool]");
    else
      for (size_t k = 0; k < 3; ++k) boolean(n[k], m.reflectors[k]);
  }
  if (YAML::Node n = need("effects")) {
    if (!n.IsSequence())
      err(n.Mark(), "effects: expected a list of names");
    else
      for (const YAML::Node& e : n) {
        const std::string name = e.IsScalar() ? e.Scalar() : "";
        bool known = false;
        for (const RobotEffectInfo& info : robot_effects()) known = known || info.name == name;
        if (!known)
          err(e.Mark(), "unknown effect '" + name + "'");
        else
          m.effects.push_back(name);
      }
  }
  if (YAML::Node n = need("drift_fixed")) boolean(n, m.drift_fixed);
  if (YAML::Node n = need("fixed_gate_mm")) {
    number(n, m.fixed_gate_mm);
    if (!(m.fixed_gate_mm > 0)) err(n.Mark(), "fixed_gate_mm must be > 0");
  }
  if (YAML::Node n = need("fixed_reference_mm")) {
    if (!n.IsSequence() || n.size() != 3)
      err(n.Mark(), "fixed_reference_mm: expected 3 entries ([x, y, z] or null)");
    else
      for (size_t j = 0; j < 3; ++j) {
        const YAML::Node r = n[j];
        if (r.IsNull()) continue;
        if (!r.IsSequence() || r.size() != 3) {
          err(r.Mark(), "expected [x, y, z] or null");
          continue;
        }
        for (size_t a = 0; a < 3; ++a) number(r[a], m.fixed_ref_mm[j](static_cast<Eigen::Index>(a)));
        m.fixed_ref_ok[j] = true;
      }
  }
  if (YAML::Node n = need("parameters")) {
    if (!n.IsMap())
      err(n.Mark(), "parameters: expected an object {name: value}");
    else {
      std::vector<bool> seen(robot_effect::kCount, false);
      for (const auto& kv : n) {
        const std::string key = kv.first.Scalar();
        int slot = -1;
        for (int i = 0; i < robot_effect::kCount; ++i)
          if (robot_slot_name(i) == key) slot = i;
        if (slot < 0) {
          err(kv.first.Mark(), "unknown parameter '" + key + "'");
          continue;
        }
        if (seen[static_cast<size_t>(slot)]) err(kv.first.Mark(), "duplicate parameter '" + key + "'");
        seen[static_cast<size_t>(slot)] = true;
        number(kv.second, m.p(slot));
      }
      for (int i = 0; i < robot_effect::kCount; ++i)
        if (!seen[static_cast<size_t>(i)]) err(n.Mark(), "parameters: missing '" + robot_slot_name(i) + "'");
    }
  }
  for (size_t i = before; i < diagnostics.size(); ++i)
    if (diagnostics[i].severity == Severity::Error) return false;
  return true;
}

}  // namespace pivot::calib

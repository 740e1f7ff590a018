// machines/*.yaml `drives:` section -> validated machines::Drives
// (format at the top of pivot/machines/drives.hpp).
#include "drives_yaml.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <set>

namespace pivot::machines::detail {
namespace {

constexpr double kMaxPeriodS = 0.1;

SourceLocation where_of(const std::string& file, const YAML::Mark& m) {
  SourceLocation s;
  s.file = file;
  if (m.line >= 0 && m.column >= 0) {
    s.line = m.line + 1;
    s.column = m.column + 1;
  }
  return s;
}

class Reader {
 public:
  Reader(const std::string& file, const DriveErrorFn& error) : file_(file), error_(error) {}
  int errors = 0;

  void fail(const YAML::Mark& m, const std::string& msg) {
    ++errors;
    error_(m, msg);
  }

  std::optional<double> number(const YAML::Node& key, const YAML::Node& v, const std::string& where) {
    if (!v.IsScalar()) {
      fail(v.IsNull() ? key.Mark() : v.Mark(), fmt::format("{}: expected a number", where));
      return std::nullopt;
    }
    const std::string& s = v.Scalar();
    double x = 0.0;
    const char* b = s.data();
    const char* e = s.data() + s.size();
    if (!s.empty() && *b == '+') ++b;
    auto [p, ec] = std::from_chars(b, e, x);
    if (ec != std::errc() || p != e || !std::isfinite(x)) {
      fail(v.Mark(), fmt::format("{}: expected a finite number, got '{}'", where, s));
      return std::nullopt;
    }
    return x;
  }

  std::optional<std::string> word(const YAML::Node& key, const YAML::Node& v, const std::string& where) {
    if (!v.IsScalar()) {
      fail(v.IsNull() ? key.Mark() : v.Mark(), fmt::format("{}: expected a word", where));
      return std::nullopt;
    }
    return v.Scalar();
  }

  const std::string& file() const { return file_; }

 private:
  const std::string& file_;
  const DriveErrorFn& error_;
};

struct Check {
  double lo;
  bool lo_open;
  const char* what;
};

}  // namespace

std::optional<Drives> read_drives(const YAML::Node& node, const YAML::Mark& key_mark, const std::string& file,
                                  const std::vector<std::string>& axis_names, const std::vector<bool>& is_rotary,
                                  const DriveErrorFn& error) {
  Reader r(file, error);
  Drives d;
  d.where = where_of(file, key_mark);
  if (!node.IsMap()) {
    r.fail(node.IsNull() ? key_mark : node.Mark(), "key 'drives': expected a map (period_s, controller, axes, ...)");
    return std::nullopt;
  }
  std::set<std::string> seen;
  bool have_axes = false;
  for (auto it = node.begin(); it != node.end(); ++it) {
    const YAML::Node k = it->first;
    const YAML::Node v = it->second;
    const std::string key = k.Scalar();
    const std::string where = "drives." + key;
    if (!seen.insert(key).second) {
      r.fail(k.Mark(), fmt::format("duplicate key '{}' in drives", key));
      continue;
    }
    auto positive = [&](double& out, double max) {
      if (auto x = r.number(k, v, where)) {
        if (!(*x > 0.0) || *x > max)
          r.fail(v.Mark(), fmt::format("{}: expected a number in (0, {}], got {}", where, max, *x));
        else
          out = *x;
      }
    };
    if (key == "period_s") {
      positive(d.period_s, kMaxPeriodS);
    } else if (key == "controller") {
      if (auto s = r.word(k, v, where)) {
        if (*s == "smc")
          d.controller = ServoController::Smc;
        else if (*s == "ppi")
          d.controller = ServoController::Ppi;
        else
          r.fail(v.Mark(), fmt::format("{}: expected smc or ppi, got '{}'", where, *s));
      }
    } else if (key == "ks_policy") {
      if (auto s = r.word(k, v, where)) {
        if (*s == "printed")
          d.ks_policy = KsPolicy::Printed;
        else if (*s == "clamp")
          d.ks_policy = KsPolicy::Clamp;
        else
          r.fail(v.Mark(), fmt::format("{}: expected printed or clamp, got '{}'", where, *s));
      }
    } else if (key == "ks_clamp_ratio") {
      positive(d.ks_clamp_ratio, 2.0);
    } else if (key == "encoder_quantisation") {
      if (auto s = r.word(k, v, where)) {
        if (*s == "true")
          d.encoder_quantisation = true;
        else if (*s == "false")
          d.encoder_quantisation = false;
        else
          r.fail(v.Mark(), fmt::format("{}: expected true or false, got '{}'", where, *s));
      }
    } else if (key == "feed_mm_per_s") {
      positive(d.feed_mm_per_s, 1e5);
    } else if (key == "accel_mm_per_s2") {
      positive(d.accel_mm_per_s2, 1e7);
    } else if (key == "jerk_mm_per_s3") {
      positive(d.jerk_mm_per_s3, 1e10);
    } else if (key == "profile") {
      if (auto s = r.word(k, v, where)) {
        if (*s == "cubic")
          d.profile = FeedProfile::Cubic;
        else if (*s == "scurve")
          d.profile = FeedProfile::SCurve;
        else
          r.fail(v.Mark(), fmt::format("{}: expected cubic or scurve, got '{}'", where, *s));
      }
    } else if (key == "friction_tune_peak_um") {
      double x = 0.0;
      positive(x, 1e6);
      if (x > 0.0) d.friction_tune_peak_um = x;
    } else if (key == "axes") {
      have_axes = true;
      if (!v.IsMap()) {
        r.fail(v.IsNull() ? k.Mark() : v.Mark(), "drives.axes: expected a map from axis name to drive data");
        continue;
      }
      std::vector<std::optional<AxisDrive>> by_axis(axis_names.size());
      for (auto jt = v.begin(); jt != v.end(); ++jt) {
        const YAML::Node ak = jt->first;
        const YAML::Node av = jt->second;
        const std::string name = ak.Scalar();
        std::size_t idx = axis_names.size();
        for (std::size_t i = 0; i < axis_names.size(); ++i)
          if (axis_names[i] == name) idx = i;
        if (idx == axis_names.size()) {
          std::string list;
          for (const auto& n : axis_names) list += (list.empty() ? "" : ", ") + n;
          r.fail(ak.Mark(), fmt::format("drives.axes: unknown axis '{}' (defined axes: {})", name, list));
          continue;
        }
        if (by_axis[idx]) {
          r.fail(ak.Mark(), fmt::format("drives.axes: axis '{}' given twice", name));
          continue;
        }
        const std::string aw = "drives.axes." + name;
        if (!av.IsMap()) {
          r.fail(av.IsNull() ? ak.Mark() : av.Mark(), fmt::format("{}: expected a map (m, c, coulomb_V, ...)", aw));
          continue;
        }
        AxisDrive a;
        a.axis = name;
        a.where = where_of(file, ak.Mark());
        a.where_ks = a.where;
        const char* unit = is_rotary[idx] ? "rad" : "mm";
        bool has_m = false, has_c = false;
        std::set<std::string> aseen;
        for (auto f = av.begin(); f != av.end(); ++f) {
          const std::string fk = f->first.Scalar();
          const std::string fw = aw + "." + fk;
          if (!aseen.insert(fk).second) {
            r.fail(f->first.Mark(), fmt::format("duplicate key '{}' in {}", fk, aw));
            continue;
          }
          struct Field {
            const char* key;
            double* out;
            double lo;
            bool open;  // lo excluded
          };
          const Field fields[] = {{"m", &a.m, 0.0, true},
                                  {"c", &a.c, 0.0, false},
                                  {"coulomb_V", &a.coulomb_V, 0.0, false},
                                  {"bias_V", &a.bias_V, -1e9, false},
                                  {"encoder", &a.encoder, 0.0, true},
                                  {"wn", &a.wn, 0.0, true},
                                  {"ks", &a.ks, 0.0, true},
                                  {"gamma", &a.gamma, 0.0, false},
                                  {"kp", &a.kp, 0.0, true},
                                  {"kv", &a.kv, 0.0, true},
                                  {"ki", &a.ki, 0.0, false},
                                  {"vmax", &a.vmax, 0.0, true},
                                  {"amax", &a.amax, 0.0, true}};
          const Field* hit = nullptr;
          for (const Field& fd : fields)
            if (fk == fd.key) hit = &fd;
          if (!hit) {
            r.fail(f->first.Mark(),
                   fmt::format("unknown key '{}' in {} (expected one of m, c, coulomb_V, bias_V, encoder, wn, ks, "
                               "gamma, kp, kv, ki, vmax, amax)",
                               fk, aw));
            continue;
          }
          if (auto x = r.number(f->first, f->second, fw)) {
            const bool bad = hit->open ? !(*x > hit->lo) : !(*x >= hit->lo);
            if (bad) {
              r.fail(f->second.Mark(),
                     fmt::format("{}: expected a number {} {}, got {}{}", fw, hit->open ? ">" : ">=", hit->lo, *x,
                                 fk == "m" ? fmt::format(" (an inertia in V s^2/{} must be positive)", unit) : ""));
            } else {
              *hit->out = *x;
            }
          }
          if (fk == "m") has_m = true;
          if (fk == "c") has_c = true;
          if (fk == "ks") a.where_ks = where_of(file, f->second.Mark());
        }
        if (!has_m) r.fail(ak.Mark(), fmt::format("{}: missing key 'm' (equivalent inertia, V s^2/{})", aw, unit));
        if (!has_c) r.fail(ak.Mark(), fmt::format("{}: missing key 'c' (viscous damping, V s/{})", aw, unit));
        by_axis[idx] = a;
      }
      for (std::size_t i = 0; i < axis_names.size(); ++i) {
        if (!by_axis[i]) {
          r.fail(k.Mark(), fmt::format("drives.axes: no drive data for axis '{}'", axis_names[i]));
          continue;
        }
        d.axes.push_back(*by_axis[i]);
      }
    } else {
      r.fail(k.Mark(), fmt::format("unknown key '{}' in drives (expected one of period_s, controller, ks_policy, "
                                   "ks_clamp_ratio, encoder_quantisation, feed_mm_per_s, accel_mm_per_s2, profile, "
                                   "jerk_mm_per_s3, friction_tune_peak_um, axes)",
                                   key));
    }
  }
  if (!have_axes) r.fail(node.Mark(), "drives: missing key 'axes'");
  if (d.encoder_quantisation) {
    for (const AxisDrive& a : d.axes)
      if (!(a.encoder > 0.0)) {
        YAML::Mark m;
        m.line = a.where.line - 1;
        m.column = a.where.column - 1;
        r.fail(m, fmt::format("drives.axes.{}: encoder_quantisation is on but 'encoder' (resolution) is not given",
                              a.axis));
      }
  }
  if (r.errors != 0) return std::nullopt;
  return d;
}

}  // namespace pivot::machines::detail

#pragma once
// probe-sphere v1: measured sphere centres, one per indexation (issue 5 §1).
//
//   # format: probe-sphere v1
//   # machine: bc-trunnion                      free text
//   # nominal_b_pivot_mm: -300, -200, -450      a point of the B line (x, y, z)
//   # nominal_c_pivot_mm: -300, -200, 0         a point of the C line at B = 0
//   # sphere_nominal_mm: -180, -200, -350       sphere centre, table frame
//   # probe_sigma_um: 0.5                       1-sigma per coordinate
//   seq,t_s,b_deg,c_deg,x_mm,y_mm,z_mm
//   1,0,0,0,-180.0012,-200.0031,-349.9987
//
// Header lines are `# key: value` before the column line; a vector may be
// written `x, y, z`, `x y z` or `[x, y, z]`. `#` lines without `key:` are
// comments. Header values override the machine file's nominal geometry.
// Columns: the seven above, any order, any case; unknown columns and keys are
// ignored with a note. A known quantity with another unit (`x_in`, `b_rad`)
// is an error, as are rows with a wrong field count, non-numbers, NaN or
// infinity, a non-integer or non-increasing seq, a decreasing t_s, and a file
// without rows. seq = measurement order; t_s = seconds since the first
// measurement; x y z = measured sphere centre in machine coordinates (mm).
// Diagnostics are `file:line:column` (1-based), at most 20 errors.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::calib {

struct ProbePoint {
  long seq = 0;
  double t_s = 0.0;
  double b_rad = 0.0, c_rad = 0.0;
  Eigen::Vector3d measured_mm = Eigen::Vector3d::Zero();  // machine frame
  int line = 0;                                           // 1-based, 0 = generated
};

struct ProbeHeader {
  std::string machine;
  std::optional<Eigen::Vector3d> nominal_b_pivot_mm, nominal_c_pivot_mm, sphere_nominal_mm;
  std::optional<double> probe_sigma_um;
  /// Keys kept verbatim in the order read (written back by write_probe_csv),
  /// including ones this reader does not know.
  std::vector<std::pair<std::string, std::string>> extra;
};

struct ProbeData {
  std::string file;  // as given, for diagnostics
  ProbeHeader header;
  std::vector<ProbePoint> points;  // file order (= seq order)
};

/// Parse probe-sphere text. False when any error was found (diagnostics with
/// Severity::Error); notes (ignored columns/keys) are added either way.
bool parse_probe_csv(std::string_view text, const std::string& file, ProbeData& out,
                     std::vector<Diagnostic>& diagnostics);
/// Read and parse a file (an unreadable file is one diagnostic).
bool read_probe_csv(const std::filesystem::path& path, ProbeData& out, std::vector<Diagnostic>& diagnostics);
/// The probe-sphere v1 text of `data` (`decimals` for mm and deg, 3 for s).
std::string write_probe_csv(const ProbeData& data, int decimals = 6);

}  // namespace pivot::calib

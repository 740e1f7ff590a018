#pragma once
// `pivot diff`: compare two traces sample by sample (or by source line).

#include <filesystem>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::app {

enum class DiffAlign { Sample, Line };
enum class DiffWhich { Actual, Commanded };

struct DiffOptions {
  DiffAlign align = DiffAlign::Sample;
  DiffWhich which = DiffWhich::Actual;
  double tol_mm = 0.001;
};

struct DiffResult {
  long compared = 0;
  long only_in_a = 0, only_in_b = 0;  // unmatched rows
  double max_tip_mm = 0.0, rms_tip_mm = 0.0;
  double max_axis_deg = 0.0, rms_axis_deg = 0.0;
  long max_tip_sample = -1;           // sample index in A of the largest deviation
  long first_beyond = -1;             // first sample index in A beyond tol
  std::string first_beyond_source;    // its source (file:line)
  double first_beyond_mm = 0.0;
  bool within_tolerance() const { return first_beyond < 0 && only_in_a == 0 && only_in_b == 0; }
};

/// False with diagnostics (file:line:column) when either file is not a
/// readable trace.
bool diff_traces(const std::filesystem::path& a, const std::filesystem::path& b,
                 const DiffOptions& options, DiffResult& result, std::vector<Diagnostic>& diagnostics);

}  // namespace pivot::app

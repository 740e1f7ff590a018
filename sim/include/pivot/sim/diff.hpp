#pragma once
// Comparing two traces (`pivot diff`). Both traces are in the workpiece
// frame (trace.hpp), so traces of different programs of the same part -
// e.g. one cut posted in DPP and in RTCP - compare directly once they are
// aligned by what both share:
//   Sample     row k of A against row k of B (two runs of one program)
//   Line       the k-th sample of source line L in A against the k-th of L in B
//   N          the end point of the k-th motion of block N<n> in A and in B
//   Ends       the end points of the feed motions (G01/G02/G03; with
//              `rapids` also G00), k-th against k-th: what two postings of
//              the same cut share; positioning moves are left out
//   Path       geometric: every sample's distance to the closest point of
//              the other trace's polyline, both ways (Hausdorff distance,
//              mean, percentile), with the tool-axis angle at that point
//   ArcLength  the sample at fraction f of A's path length against the
//              point at fraction f of B's
//   Tag        tag by tag: a "(TAG name)" comment labels the motions from
//              its block to the next TAG (the trace's `# tag` rows); the
//              k-th stretch of a name in A against the k-th of that name in
//              B, by the end points of their feed motions in order (as Ends,
//              within the stretch); a name (or a stretch) only in one trace
//              is unmatched; rows before the first TAG are not compared
// Verdict: SAME when at least one pair was compared, nothing is left
// unmatched and no distance exceeds tol_mm (nor the axis angle tol_deg when
// tol_deg >= 0).

#include <filesystem>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/sim/trace_reader.hpp"

namespace pivot::sim {

enum class DiffAlign { Sample, Line, N, Ends, Path, ArcLength, Tag };
enum class DiffWhich { Actual, Commanded };

/// "sample", "line", "n", "ends", "path", "arclength", "tag".
const char* diff_align_name(DiffAlign a);
/// false when `name` is none of the above.
bool parse_diff_align(const std::string& name, DiffAlign& out);

struct DiffOptions {
  DiffAlign align = DiffAlign::Sample;
  DiffWhich which = DiffWhich::Actual;
  double tol_mm = 0.001;
  double tol_deg = -1.0;     // < 0: the axis angle is reported, not judged
  double percentile = 95.0;  // reported percentile of the tip distances
  bool rapids = false;       // Ends, Tag: include G00 end points
};

/// Align::Tag: the comparison of one tag name.
struct TagDiff {
  std::string name;
  long stretches_a = 0, stretches_b = 0;  // runs of rows with this tag
  long compared = 0;                      // end points compared
  long only_in_a = 0, only_in_b = 0;      // end points left unmatched
  double max_tip_mm = 0.0, max_axis_deg = 0.0;
  std::string max_tip_source;  // file:line in A of the largest distance
  bool beyond = false;         // a distance beyond a tolerance
  bool same() const {
    return compared > 0 && !beyond && only_in_a == 0 && only_in_b == 0 && stretches_a == stretches_b;
  }
};

struct DiffResult {
  long compared = 0;                  // pairs compared (Path: samples of A and of B)
  long only_in_a = 0, only_in_b = 0;  // rows left unmatched
  double max_tip_mm = 0.0, rms_tip_mm = 0.0, mean_tip_mm = 0.0, percentile_tip_mm = 0.0;
  double max_axis_deg = 0.0, rms_axis_deg = 0.0;
  long max_tip_sample = -1;    // sample index of the largest distance
  std::string max_tip_source;  // its source (file:line); "B " prefix when in B
  long first_beyond = -1;      // first sample in A (then B) beyond a tolerance
  std::string first_beyond_source;
  double first_beyond_mm = 0.0;
  double length_a_mm = 0.0, length_b_mm = 0.0;  // path lengths of the compared tips
  std::vector<TagDiff> tags;                    // Tag: per name, A's order, then names only in B
  long unmatched_stretches = 0;                 // Tag: stretches without a partner (a name only in one trace)
  bool within_tolerance() const {
    return compared > 0 && first_beyond < 0 && only_in_a == 0 && only_in_b == 0 && unmatched_stretches == 0;
  }
};

/// Compare rows already read (e.g. with read_trace).
DiffResult diff_rows(const std::vector<TraceRow>& a, const std::vector<TraceRow>& b, const DiffOptions& options);

/// Read both traces and compare them; false with diagnostics
/// (file:line:column) when either is not a readable trace.
bool diff_traces(const std::filesystem::path& a, const std::filesystem::path& b, const DiffOptions& options,
                 DiffResult& result, std::vector<Diagnostic>& diagnostics);

}  // namespace pivot::sim

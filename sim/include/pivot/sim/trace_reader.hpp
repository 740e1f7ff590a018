#pragma once
// The one reader of pivot traces (format in trace.hpp), used by `pivot diff`
// and by the tests. Columns are found by name, so traces with added columns
// (or without the optional `motion` column of older traces) still read.
// Bad input gives a Diagnostic with file:line:column, never an exception.
// After the header, `#` lines are comments except `# tag <line> <name>`
// (trace.hpp), which labels the rows below it. A binary trace
// (binary_trace.hpp, found by its magic at open()) fills the same rows; its
// diagnostics carry the byte offset of the bad record where a CSV's carry
// the line (and say "byte offset" in the message).

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::sim {

struct TraceRow {
  long sample = 0;
  std::string source;  // "file:line"
  long line = 0;       // the line part of source
  long n = -1;         // N number, -1 when the block had none
  std::string kind;    // G00 G01 G02 G03 G04, with /G61 /G62 /G63 /G09 (docs/trace.md)
  long motion = -1;    // motion index (-1: the trace has no motion column)
  /// The (TAG name) labelling this row (the last `# tag <line> <name>` row
  /// above it), empty before the first; `tag_stretch` numbers the tag rows
  /// of the trace from 0 (-1: untagged), so each stretch is one run of rows.
  std::string tag;
  long tag_stretch = -1;
  Eigen::Vector3d cmd_tip = Eigen::Vector3d::Zero(), cmd_axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d act_tip = Eigen::Vector3d::Zero(), act_axis = Eigen::Vector3d::UnitZ();
  /// Every column as a number in header order; NaN for source, kind and an
  /// empty n.
  std::vector<double> values;
};

class TraceReader {
 public:
  /// Opens `path` and reads up to the header; false with a diagnostic when
  /// the file cannot be read or the header lacks a required column
  /// (sample, source, kind, cmd_x..cmd_k, act_x..act_k).
  bool open(const std::filesystem::path& path, std::vector<Diagnostic>& diagnostics);
  const std::vector<std::string>& columns() const { return header_; }
  /// Index of a column by name, -1 when absent.
  int column(std::string_view name) const;
  bool has_motion_column() const { return motion_col_ >= 0; }
  /// 1: a row was read into `row`; 0: end of file; -1: bad row (diagnostic).
  int next(TraceRow& row, std::vector<Diagnostic>& diagnostics);
  /// Source line number of the last line read (a binary trace: the byte
  /// offset of the last record read, at most INT_MAX).
  int line_number() const { return line_; }
  bool binary() const { return binary_; }

 private:
  bool error(std::vector<Diagnostic>& d, int line, int col, std::string msg);
  /// A binary trace's error at byte `offset` (in the diagnostic's line).
  bool error_at(std::vector<Diagnostic>& d, int64_t offset, const std::string& msg);
  void split(const std::string& text);
  bool number(size_t col, double& out, std::vector<Diagnostic>& d);
  bool tag_row(const std::string& text, std::vector<Diagnostic>& d);
  /// The column indices from header_; false (diagnostic at `line`) without a required one.
  bool find_columns(std::vector<Diagnostic>& d, int line);
  /// TraceRow's fields from r.values, source, kind and the tag state.
  void fill(TraceRow& r) const;
  bool open_binary(const std::filesystem::path& path, std::vector<Diagnostic>& d);
  int next_binary(TraceRow& row, std::vector<Diagnostic>& d);
  /// Reads `n` bytes of the record that starts at `record`; false (diagnostic) when the file ends first.
  bool read_bytes(char* out, size_t n, int64_t record, std::vector<Diagnostic>& d);
  bool decode_row(TraceRow& row, int64_t record, std::vector<Diagnostic>& d);

  std::string path_;
  std::ifstream in_;
  int line_ = 0;
  std::vector<std::string> header_;
  int sample_col_ = -1, source_col_ = -1, n_col_ = -1, kind_col_ = -1, motion_col_ = -1;
  int tip_cols_[12] = {};
  std::vector<std::string> fields_;
  std::vector<int> starts_;
  std::string tag_;
  long tag_stretch_ = -1;
  // binary traces
  bool binary_ = false;
  int64_t offset_ = 0;      // byte offset of the next record
  int64_t file_size_ = -1;  // -1: unknown (lengths are then checked against the limits only)
  std::vector<std::string> strings_;
  std::vector<char> record_;  // one row record after its type byte
  size_t numbers_ = 0;        // f64 columns before motion: time_s, the axes, the 12 tip and axis components
  bool servo_ = false;        // the servo_t_s column after motion
};

/// Every row of a trace; false (with diagnostics) on the first bad line.
bool read_trace(const std::filesystem::path& path, std::vector<TraceRow>& rows, std::vector<Diagnostic>& diagnostics);

}  // namespace pivot::sim

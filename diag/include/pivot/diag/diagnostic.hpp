#pragma once
// Diagnostics shared by every module: a 1-based source location and a
// message, optionally tagged with a Fanuc-style alarm code (e.g. "PS0010").
// Header-only and dependency-free so that every module may use it without
// breaking the one-way dependency order.

#include <string>
#include <string_view>
#include <vector>

namespace pivot {

struct SourceLocation {
  std::string file;
  int line = 0;    // 1-based; 0 = unknown
  int column = 0;  // 1-based; 0 = unknown
};

enum class Severity { Error, Warning, Note };

struct Diagnostic {
  SourceLocation where;
  std::string message;
  std::string code;  // alarm code such as "PS0010"; empty when none applies
  Severity severity = Severity::Error;
};

/// "file:line:col: error: PS0010 message" (line/column omitted when 0).
inline std::string format(const Diagnostic& d) {
  std::string out = d.where.file.empty() ? std::string("<input>") : d.where.file;
  if (d.where.line > 0) {
    out += ':';
    out += std::to_string(d.where.line);
    if (d.where.column > 0) {
      out += ':';
      out += std::to_string(d.where.column);
    }
  }
  switch (d.severity) {
    case Severity::Error:
      out += ": error: ";
      break;
    case Severity::Warning:
      out += ": warning: ";
      break;
    case Severity::Note:
      out += ": note: ";
      break;
  }
  if (!d.code.empty()) {
    out += d.code;
    out += ' ';
  }
  out += d.message;
  return out;
}

inline bool has_error(const std::vector<Diagnostic>& ds) {
  for (const Diagnostic& d : ds)
    if (d.severity == Severity::Error) return true;
  return false;
}

}  // namespace pivot

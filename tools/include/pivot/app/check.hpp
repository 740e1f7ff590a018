#pragma once
// `pivot check`: parse a whole NC file without executing it (the parse-only
// benchmark path, and a lint that reports every syntax error, resyncing at
// the next block).

#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::app {

struct CheckResult {
  long lines = 0, blocks = 0, errors = 0;
  long long bytes = 0;
};

/// False if the file cannot be read or has syntax errors (at most
/// `max_errors` are reported).
bool check_program(const std::string& path, int max_errors, CheckResult& result, std::vector<Diagnostic>& diagnostics);

}  // namespace pivot::app

#include "pivot/app/check.hpp"

#include <cerrno>
#include <cstring>

#include "pivot/interp/block.hpp"
#include "pivot/interp/source.hpp"

namespace pivot::app {

bool check_program(const std::string& path, int max_errors, CheckResult& r, std::vector<Diagnostic>& diags) {
  interp::LineReader reader;
  if (!reader.open(path)) {
    diags.push_back(Diagnostic{SourceLocation{path, 0, 0}, std::string("cannot open: ") + std::strerror(errno), "",
                               Severity::Error});
    return false;
  }
  interp::Block block;
  std::string_view line;
  for (;;) {
    interp::LineReader::Status st = reader.next(line);
    if (st == interp::LineReader::Status::End) break;
    if (st != interp::LineReader::Status::Ok) {
      diags.push_back(Diagnostic{SourceLocation{path, reader.position().line, 1},
                                 st == interp::LineReader::Status::TooLong ? "line too long" : "read error", "",
                                 Severity::Error});
      ++r.errors;
      break;
    }
    ++r.lines;
    if (interp::parse_block(line, reader.last_position().line, path, block, diags)) {
      if (!block.empty) ++r.blocks;
    } else if (++r.errors >= max_errors) {
      break;
    }
  }
  r.bytes = reader.consumed();
  return r.errors == 0;
}

}  // namespace pivot::app

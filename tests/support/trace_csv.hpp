#pragma once
// Tests read traces through the one trace reader (sim::TraceReader) into rows
// of named numeric columns; source and kind kept as text. A trace that does
// not read is a test failure (ADD_FAILURE with the diagnostics).

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "pivot/sim/trace_reader.hpp"

namespace pivot::test {

struct TraceRow {
  std::map<std::string, double> v;  // every numeric column by name (not n)
  std::string source, kind;
};

inline std::vector<TraceRow> read_trace(const std::filesystem::path& p) {
  sim::TraceReader reader;
  std::vector<Diagnostic> diags;
  std::vector<TraceRow> rows;
  if (!reader.open(p, diags)) {
    for (const Diagnostic& d : diags) ADD_FAILURE() << format(d);
    return rows;
  }
  sim::TraceRow r;
  int k;
  while ((k = reader.next(r, diags)) == 1) {
    TraceRow t;
    t.source = r.source;
    t.kind = r.kind;
    for (size_t c = 0; c < reader.columns().size(); ++c) {
      const std::string& name = reader.columns()[c];
      if (name == "source" || name == "kind" || name == "n") continue;
      t.v[name] = r.values[c];
    }
    rows.push_back(std::move(t));
  }
  if (k < 0)
    for (const Diagnostic& d : diags) ADD_FAILURE() << format(d);
  return rows;
}

}  // namespace pivot::test

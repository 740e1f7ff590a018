#pragma once
// Test helper: read a pivot trace CSV into rows of named numeric columns
// (source and kind kept as text). Independent of the writer's code.

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace pivot::test {

struct TraceRow {
  std::map<std::string, double> v;
  std::string source, kind;
};

inline std::vector<TraceRow> read_trace(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  std::vector<std::string> header;
  std::vector<TraceRow> rows;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    if (header.empty()) {
      header = f;
      continue;
    }
    TraceRow r;
    for (size_t k = 0; k < f.size() && k < header.size(); ++k) {
      if (header[k] == "source") r.source = f[k];
      else if (header[k] == "kind") r.kind = f[k];
      else if (header[k] != "n" && !f[k].empty()) r.v[header[k]] = std::stod(f[k]);
    }
    rows.push_back(r);
  }
  return rows;
}

}  // namespace pivot::test

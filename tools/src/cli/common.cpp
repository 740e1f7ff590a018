#include <ostream>
#include <sstream>

#include "cli.hpp"

namespace pivot::cli {

const CLI::Validator kPositive(
    [](std::string& in) -> std::string {
      double v = 0;
      try {
        size_t used = 0;
        v = std::stod(in, &used);
        if (used != in.size()) return "'" + in + "' is not a number";
      } catch (...) {
        return "'" + in + "' is not a number";
      }
      return v > 0 ? std::string() : "value must be > 0, got " + in;
    },
    "> 0", "positive");

void print(std::ostream& err, const std::vector<Diagnostic>& diagnostics) {
  for (const Diagnostic& d : diagnostics) err << format(d) << '\n';
}

std::vector<std::string> split_list(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(item);
  return out;
}

}  // namespace pivot::cli

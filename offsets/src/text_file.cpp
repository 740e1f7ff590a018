// The shared text-file plumbing (see text_file.hpp): moved here from the
// offsets and parameter stores, which each had a copy.

#include "pivot/offsets/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <system_error>

namespace pivot::offsets {

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

// Built member by member: brace-initialising the aggregate trips a false
// -Wmaybe-uninitialized in GCC 12.
Diagnostic make_diag(const std::string& file, int line, int column, std::string message, Severity severity) {
  Diagnostic d;
  d.where.file = file;
  d.where.line = line;
  d.where.column = column;
  d.message = std::move(message);
  d.severity = severity;
  return d;
}

// Splits one line (comment and CR already removed) into tokens.
std::vector<Token> tokenize(std::string_view line) {
  std::vector<Token> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i >= line.size()) break;
    size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    out.push_back({line.substr(start, i - start), static_cast<int>(start) + 1});
  }
  return out;
}

// Reads the whole file; false (and a diagnostic) on any I/O error.
bool read_file(const std::filesystem::path& path, std::string& out, std::vector<Diagnostic>& diags) {
  const std::string file = path.string();
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    diags.push_back(make_diag(file, 0, 0, "cannot open: " + errno_text(err)));
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) == 0 && !S_ISREG(st.st_mode)) {
    ::close(fd);
    diags.push_back(make_diag(file, 0, 0, "cannot open: not a regular file"));
    return false;
  }
  char buf[1 << 16];
  for (;;) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      diags.push_back(make_diag(file, 0, 0, "cannot read: " + errno_text(err)));
      return false;
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return true;
}

}  // namespace pivot::offsets

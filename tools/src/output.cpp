#include "pivot/app/output.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

namespace pivot::app {

AtomicOutput::~AtomicOutput() { abandon(); }

bool AtomicOutput::open(const std::filesystem::path& target, std::string& error) {
  static std::atomic<int> counter{0};
  target_ = target;
  std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  temp_ = dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
                 std::to_string(counter++));
  int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = "cannot create " + target.string() + ": " + std::strerror(errno);
    return false;
  }
  file_ = ::fdopen(fd, "w");
  if (!file_) {
    ::close(fd);
    error = "cannot open " + temp_.string();
    return false;
  }
  failed_ = false;
  return true;
}

void AtomicOutput::write(std::string_view s) {
  if (!file_ || failed_) return;
  if (std::fwrite(s.data(), 1, s.size(), file_) != s.size()) failed_ = true;
}

bool AtomicOutput::commit(std::string& error) {
  if (!file_) {
    error = "output not open";
    return false;
  }
  bool ok = !failed_ && std::fflush(file_) == 0 && ::fsync(::fileno(file_)) == 0;
  int saved = errno;
  std::fclose(file_);
  file_ = nullptr;
  if (!ok || std::rename(temp_.c_str(), target_.c_str()) != 0) {
    if (ok) saved = errno;
    error = "cannot write " + target_.string() + ": " + std::strerror(saved);
    ::unlink(temp_.c_str());
    return false;
  }
  return true;
}

void AtomicOutput::abandon() {
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
    ::unlink(temp_.c_str());
  }
}

}  // namespace pivot::app

#include "pivot/offsets/file_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <system_error>

namespace pivot::offsets {

FileLock& FileLock::operator=(FileLock&& o) noexcept {
  if (this != &o) {
    release();
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

FileLock::~FileLock() { release(); }

void FileLock::release() {
  if (fd_ >= 0) {
    ::flock(fd_, LOCK_UN);
    ::close(fd_);
    fd_ = -1;
  }
}

std::filesystem::path FileLock::lock_path(const std::filesystem::path& stored_file) {
  std::filesystem::path dir = stored_file.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

FileLock::Status FileLock::try_acquire(const std::filesystem::path& stored_file, std::string& error) {
  release();
  const std::string lp = lock_path(stored_file).string();
  const int fd = ::open(lp.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    error = "cannot open folder " + lp + " to lock it: " + std::error_code(errno, std::generic_category()).message();
    return Status::Error;
  }
  for (;;) {
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      fd_ = fd;
      return Status::Acquired;
    }
    const int err = errno;
    if (err == EINTR) continue;
    ::close(fd);
    if (err == EWOULDBLOCK) return Status::Busy;
    error = "cannot lock " + lp + ": " + std::error_code(err, std::generic_category()).message();
    return Status::Error;
  }
}

}  // namespace pivot::offsets

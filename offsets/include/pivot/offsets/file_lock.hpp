#pragma once
// An exclusive lock on a stored file for a read-modify-write (load, run,
// save): flock(2) on `<path>.lock` beside it, not on the file itself, whose
// inode every atomic save replaces. Advisory: every pivot command that loads
// and saves an offsets or parameter file takes it, so two runs that each do
// `#500 = #500 + 1` end at +2, and an `offsets set` made during a run waits
// for the run instead of being reverted by its save. The lock goes with the
// process (close or crash); the empty `.lock` file stays and is harmless.
// No clock here: waiting with a time-out is the caller's loop.

#include <filesystem>
#include <string>

namespace pivot::offsets {

class FileLock {
 public:
  enum class Status { Acquired, Busy, Error };

  FileLock() = default;
  FileLock(FileLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  FileLock& operator=(FileLock&& o) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

  /// Try once, without waiting: Acquired (held until destruction or
  /// release()), Busy (another process holds it) or Error (`error` says why).
  Status try_acquire(const std::filesystem::path& stored_file, std::string& error);
  bool held() const { return fd_ >= 0; }
  void release();
  /// The lock file of `stored_file`: `<stored_file>.lock`.
  static std::filesystem::path lock_path(const std::filesystem::path& stored_file);

 private:
  int fd_ = -1;
};

}  // namespace pivot::offsets

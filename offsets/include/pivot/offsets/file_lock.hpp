#pragma once
// An exclusive lock on a stored file for a read-modify-write (load, run,
// save): flock(2) on the folder that holds it (not on the file, whose inode
// every atomic save replaces, and not on a `.lock` file, which would be left
// behind or raced when removed). Advisory: every pivot command that loads
// and saves an offsets or parameter file takes it, so two runs that each do
// `#500 = #500 + 1` end at +2, and an `offsets set` made during a run waits
// for the run instead of being reverted by its save. Commands on stored
// files of one folder take turns. The lock goes with the process (close or
// crash) and leaves no file. No clock here: waiting is the caller's loop.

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
  /// What is locked for `stored_file`: the folder it is in.
  static std::filesystem::path lock_path(const std::filesystem::path& stored_file);

 private:
  int fd_ = -1;
};

}  // namespace pivot::offsets

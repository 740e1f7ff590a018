#include "pivot/interp/source.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace pivot::interp {

LineReader::~LineReader() {
  if (fd_ >= 0) ::close(fd_);
}

bool LineReader::open(const std::string& path) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) return false;
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || S_ISDIR(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    errno = EISDIR;
    return false;
  }
  size_ = st.st_size;
  path_ = path;
  if (!buf_) buf_ = std::make_unique<char[]>(kBufferSize);
  seek({0, 1});
#ifdef POSIX_FADV_SEQUENTIAL
  ::posix_fadvise(fd_, 0, 0, POSIX_FADV_SEQUENTIAL);
#endif
  return true;
}

void LineReader::seek(SourcePosition p) {
  // Reuse the buffer when the target is inside it (WHILE loops, short GOTOs).
  if (p.offset >= buf_offset_ && p.offset <= buf_offset_ + static_cast<int64_t>(end_)) {
    begin_ = static_cast<size_t>(p.offset - buf_offset_);
  } else {
    buf_offset_ = p.offset;
    begin_ = end_ = 0;
    eof_ = false;
  }
  offset_ = p.offset;
  line_ = p.line;
  lf_at_ = cr_at_ = kNoLf;
}

bool LineReader::fill() {
  // Move the unread tail to the front, then read more behind it.
  if (begin_ > 0) {
    std::memmove(buf_.get(), buf_.get() + begin_, end_ - begin_);
    end_ -= begin_;
    buf_offset_ += static_cast<int64_t>(begin_);
    begin_ = 0;
  }
  if (end_ == kBufferSize) return false;
  for (;;) {
    ssize_t n = ::pread(fd_, buf_.get() + end_, kBufferSize - end_, buf_offset_ + static_cast<int64_t>(end_));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) eof_ = true;
    end_ += static_cast<size_t>(n);
    return true;
  }
}

// A block ends at LF, CR or CR LF (Fanuc reads LF, CR and EOB alike; a file
// from an old control may use CR alone). The positions of the next LF and of
// the next CR in the buffer are remembered, so that a CR-only file is not
// scanned again for LF once per line, nor an LF-only file for CR.
LineReader::Status LineReader::next(std::string_view& line) {
  if (fd_ < 0) return Status::IoError;
  for (;;) {
    const char* buf = buf_.get();
    const char* start = buf + begin_;
    const auto find_next = [&](size_t& at, char c) {  // at: the remembered position of the next c
      if (at >= begin_ && at <= end_) return;
      const char* p = static_cast<const char*>(std::memchr(start, c, end_ - begin_));
      at = p ? static_cast<size_t>(p - buf) : end_;
    };
    find_next(lf_at_, '\n');
    find_next(cr_at_, '\r');
    const char* lf = lf_at_ < end_ ? buf + lf_at_ : nullptr;
    const char* cr = cr_at_ < end_ && (!lf || cr_at_ < lf_at_) ? buf + cr_at_ : nullptr;  // a CR before the LF
    const char* eol = cr ? cr : lf;
    // A CR that ends the buffer may be the first half of CR LF: read on first.
    const bool cr_undecided = cr && cr + 1 == buf + end_ && !eof_ && !(begin_ == 0 && end_ == kBufferSize);
    if (eol && !cr_undecided) {
      line = std::string_view(start, static_cast<size_t>(eol - start));
      last_ = {offset_, line_};
      size_t used = static_cast<size_t>(eol - start) + 1;
      if (eol == cr && cr + 1 < buf + end_ && cr[1] == '\n') ++used;
      begin_ += used;
      offset_ += static_cast<int64_t>(used);
      ++line_;
      return Status::Ok;
    }
    if (eof_ && !cr_undecided) {
      if (begin_ == end_) return Status::End;
      line = std::string_view(start, end_ - begin_);  // last line without a terminator
      last_ = {offset_, line_};
      offset_ += static_cast<int64_t>(end_ - begin_);
      begin_ = end_;
      ++line_;
      return Status::Ok;
    }
    if (begin_ == 0 && end_ == kBufferSize) return Status::TooLong;
    lf_at_ = cr_at_ = kNoLf;
    if (!fill()) return (end_ == kBufferSize) ? Status::TooLong : Status::IoError;
  }
}

}  // namespace pivot::interp

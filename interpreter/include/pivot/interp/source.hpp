#pragma once
// Streaming line reader over an NC file: a fixed buffer, so memory does not
// grow with the program. Remembers byte offsets so that GOTO, WHILE and M99
// can seek back without holding the program in memory.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace pivot::interp {

struct SourcePosition {
  int64_t offset = 0;  // byte offset of the start of a line
  int line = 1;        // its 1-based line number
};

class LineReader {
 public:
  static constexpr size_t kBufferSize = 1 << 18;  // also the longest line accepted

  LineReader() = default;
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  /// Open `path`; false (with errno set) if it cannot be opened.
  bool open(const std::string& path);
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  int64_t size() const { return size_; }

  enum class Status { Ok, End, TooLong, IoError };
  /// The next line without its terminator (LF, CR or CR LF); valid until the next call.
  Status next(std::string_view& line);
  /// Position of the line the next call to next() returns.
  SourcePosition position() const { return {offset_, line_}; }
  /// Position of the line last returned by next().
  SourcePosition last_position() const { return last_; }
  void seek(SourcePosition p);
  /// Bytes consumed so far (for progress).
  int64_t consumed() const { return offset_; }

 private:
  bool fill();
  int fd_ = -1;
  std::string path_;
  std::unique_ptr<char[]> buf_;
  size_t begin_ = 0, end_ = 0;  // valid bytes [begin_, end_) in buf_
  int64_t buf_offset_ = 0;      // file offset of buf_[0]
  int64_t offset_ = 0;          // file offset of buf_[begin_]
  int64_t size_ = 0;
  int line_ = 1;
  SourcePosition last_;
  bool eof_ = false;
  static constexpr size_t kNoLf = static_cast<size_t>(-1);
  size_t lf_at_ = kNoLf;  // buffer index of the next LF at or after begin_ (end_: none), kNoLf: unknown
  size_t cr_at_ = kNoLf;  // the same for CR
};

}  // namespace pivot::interp

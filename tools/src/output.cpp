#include "pivot/app/output.hpp"

#include <ostream>

#include <fmt/format.h>

#include <cmath>

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <string>

namespace pivot::app {
namespace {

// The temporary files being written, for the SIGINT/SIGTERM handler: an
// interrupted run must not leave a hidden partial file behind. A run can
// have several outputs open at once (trace, DPRNT file, programmed path),
// so every live one has a slot; a slot's path is written while its flag is
// 0 and the flag set last (a release store), so the handler only reads
// complete paths. The flags are lock-free atomics, which a signal handler
// may read; the threads of `pivot regress` claim and free slots under one
// mutex (ThreadSanitizer found the free without it).
constexpr int kTempSlots = 16;
char g_temp_path[kTempSlots][4096] = {};
std::atomic<int> g_temp_set[kTempSlots] = {};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler reads the flags");
std::mutex g_temp_claim;

extern "C" void remove_temp_and_exit(int sig) {
  for (int k = 0; k < kTempSlots; ++k)
    if (g_temp_set[k].load(std::memory_order_acquire)) ::unlink(g_temp_path[k]);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

/// A free slot holding `path`, or -1 (no slot free or the path too long:
/// that temp file is then left to the next save's clean-up).
int track_temp(const std::string& path) {
  if (path.size() >= sizeof g_temp_path[0]) return -1;
  const std::lock_guard<std::mutex> hold(g_temp_claim);  // outputs opened from several threads take distinct slots
  for (int k = 0; k < kTempSlots; ++k)
    if (!g_temp_set[k].load(std::memory_order_relaxed)) {
      std::memcpy(g_temp_path[k], path.c_str(), path.size() + 1);
      g_temp_set[k].store(1, std::memory_order_release);
      return k;
    }
  return -1;
}

void untrack_temp(int& slot) {
  if (slot >= 0) {
    const std::lock_guard<std::mutex> hold(g_temp_claim);
    g_temp_set[slot].store(0, std::memory_order_release);
  }
  slot = -1;
}

}  // namespace

void install_interrupt_cleanup() {
  ::signal(SIGINT, remove_temp_and_exit);
  ::signal(SIGTERM, remove_temp_and_exit);
  ::signal(SIGHUP, remove_temp_and_exit);
}

AtomicOutput::~AtomicOutput() { abandon(); }

bool AtomicOutput::open(const std::filesystem::path& target, std::string& error) {
  static std::atomic<int> counter{0};
  target_ = target;
  std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string name = ".";  // += : GCC 12 warns (-Wrestrict) on "literal" + std::string
  name += target.filename().string();
  name += ".tmp.";
  name += std::to_string(::getpid());
  name += ".";
  name += std::to_string(counter++);
  temp_ = dir / name;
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
  untrack_temp(slot_);
  slot_ = track_temp(temp_.string());
  return true;
}

void AtomicOutput::write(std::string_view s) {
  if (!file_ || failed_) return;
  if (std::fwrite(s.data(), 1, s.size(), file_) != s.size()) {
    failed_ = true;
    errno_ = errno;  // reported by commit(): the first failure, not a later one
  }
}

bool AtomicOutput::commit(std::string& error) {
  untrack_temp(slot_);
  if (!file_) {
    error = "output not open";
    return false;
  }
  bool ok = !failed_ && std::fflush(file_) == 0 && ::fsync(::fileno(file_)) == 0;
  int saved = failed_ && errno_ != 0 ? errno_ : errno;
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
  untrack_temp(slot_);
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
    ::unlink(temp_.c_str());
  }
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}

namespace {

std::string without_negative_zero(std::string s) {
  if (!s.empty() && s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

}  // namespace

std::string json_fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "null";
  return without_negative_zero(fmt::format("{:.{}f}", v, decimals));
}

std::string json_general(double v, int digits) {
  if (!std::isfinite(v)) return "null";
  return without_negative_zero(fmt::format("{:.{}g}", v, digits));
}

bool write_output_file(const std::filesystem::path& target, std::string_view text, std::ostream& err) {
  AtomicOutput o;
  std::string e;
  if (!o.open(target, e)) {
    err << target.string() << ": error: " << e << '\n';
    return false;
  }
  o.write(text);
  if (!o.commit(e)) {
    err << target.string() << ": error: " << e << '\n';
    return false;
  }
  return true;
}

}  // namespace pivot::app

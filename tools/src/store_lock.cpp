#include "pivot/app/store_lock.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <ostream>
#include <string>
#include <thread>

namespace pivot::app {

double lock_timeout_s() {
  if (const char* v = std::getenv("PIVOT_LOCK_TIMEOUT_S")) {
    char* end = nullptr;
    const double t = std::strtod(v, &end);
    if (end != v && *end == '\0' && t >= 0 && t < 1e7) return t;
  }
  return 300.0;
}

bool lock_stores(const std::vector<std::filesystem::path>& files, std::vector<offsets::FileLock>& held,
                 std::ostream& err) {
  // The folder is what is locked (offsets::FileLock): one lock per folder,
  // taken in path order so that two commands never deadlock.
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> order;  // (folder, a file in it)
  for (const std::filesystem::path& f : files) {
    std::error_code ec;
    const std::filesystem::path c = std::filesystem::weakly_canonical(f, ec);
    order.emplace_back(offsets::FileLock::lock_path(ec ? std::filesystem::absolute(f) : c), f);
  }
  std::sort(order.begin(), order.end());
  order.erase(std::unique(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first == b.first; }),
              order.end());
  const double timeout = lock_timeout_s();
  for (const auto& [folder, f] : order) {
    offsets::FileLock lock;
    std::string error;
    const auto start = std::chrono::steady_clock::now();
    bool noted = false;
    for (;;) {
      const offsets::FileLock::Status st = lock.try_acquire(folder / "x", error);
      if (st == offsets::FileLock::Status::Acquired) break;
      if (st == offsets::FileLock::Status::Error) {
        err << f.string() << ": error: " << error << '\n';
        held.clear();
        return false;
      }
      const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (waited >= timeout) {
        err << f.string() << ": error: still in use by another pivot command after " << timeout << " s (lock on folder "
            << folder.string() << "); nothing was changed (PIVOT_LOCK_TIMEOUT_S sets the wait)\n";
        held.clear();
        return false;
      }
      if (!noted && waited > 0.5) {
        err << f.string() << ": note: in use by another pivot command; waiting\n";
        noted = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    held.push_back(std::move(lock));
  }
  return true;
}

}  // namespace pivot::app

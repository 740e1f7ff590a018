#pragma once
// Exclusive locks on the stored files of one command (offsets, parameters)
// for its whole load -> run -> save, so concurrent pivot commands serialise
// instead of losing each other's updates (offsets::FileLock; README
// "Reliability"). tools/ owns the waiting: it reads the clock.

#include <filesystem>
#include <iosfwd>
#include <vector>

#include "pivot/offsets/file_lock.hpp"

namespace pivot::app {

/// How long a command waits for another pivot process to finish with a file
/// (seconds): PIVOT_LOCK_TIMEOUT_S, default 300.
double lock_timeout_s();

/// Lock every file in `files` (in a fixed order, so two commands never
/// deadlock), waiting up to lock_timeout_s() for each; prints one note to
/// `err` when it has to wait. False (with the reason on `err`) on a
/// time-out or an error; the locks taken so far are released then.
bool lock_stores(const std::vector<std::filesystem::path>& files, std::vector<offsets::FileLock>& held,
                 std::ostream& err);

}  // namespace pivot::app

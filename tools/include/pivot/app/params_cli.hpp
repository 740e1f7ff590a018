#pragma once
// `pivot params ...`: show, set, unlock, lock, diff, log and check-pivots on
// a parameter file (pivot/params/store.hpp). The commands are a function of
// a request, so tests drive exactly what the CLI does; the CLI11 wiring is
// three calls for main():
//
//   pivot::app::add_params_commands(app);                    // before parse
//   ...
//   if (pivot::app::params_command_parsed())                 // after parse
//     return pivot::app::run_params_command(std::cout, std::cerr);
//
// Exit codes: 0 ok, 1 input error (unreadable or corrupt file, refused
// write), 2 usage (bad option or assignment, unknown machine name),
// 3 check-pivots beyond --tol.

#include <iosfwd>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace pivot::app {

enum class ParamsAction { Show, Set, Unlock, Lock, Diff, Log, CheckPivots, Accept };

struct ParamsRequest {
  ParamsAction action = ParamsAction::Show;
  /// --params FILE (diff: the first file). A missing file is created from
  /// --machine (Store::from_machine, source "machine file") and saved.
  std::string params;
  std::string other;         // diff: the second file
  std::string machine;       // --machine: path or name (resolve_machine)
  std::string offsets;       // check-pivots --offsets: offsets file
  std::string work = "G54";  // check-pivots --work: work offset name
  double tol_mm = 0.005;     // check-pivots --tol (mm)
  int page = 0;              // show --page N: No. N..N+14 only (0: all)
  /// set: "19700=-299.998" (whole value; bit parameters as 8 digits, #0
  /// first) or "3401#0=1" (one bit). All are checked before any is saved.
  std::vector<std::string> assignments;
  /// Time stamp of new audit entries (ISO 8601 UTC); empty: the system clock.
  std::string time;
};

int run_params(const ParamsRequest& request, std::ostream& out, std::ostream& err);

/// The system clock as ISO 8601 UTC, e.g. "2026-12-13T21:40:00Z".
std::string utc_timestamp();

/// Adds `params` and its subcommands to `app`. The parsed options live in
/// this module until the next call.
void add_params_commands(CLI::App& app);
/// True when the last parse of that app selected `params ...`.
bool params_command_parsed();
/// Runs the parsed command (run_params with the parsed request).
int run_params_command(std::ostream& out, std::ostream& err);

}  // namespace pivot::app

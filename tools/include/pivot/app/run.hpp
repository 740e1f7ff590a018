#pragma once
// `pivot run` as a function, so that tests drive exactly what the CLI does.

#include <filesystem>
#include <iosfwd>
#include <optional>
#include <vector>

#include "pivot/kinematics/model.hpp"
#include "pivot/offsets/store.hpp"
#include <string>

#include "pivot/app/servo_cli.hpp"
#include "pivot/sim/trace.hpp"
#include "pivot/interp/controller.hpp"

namespace pivot::app {

struct RunRequest {
  std::filesystem::path program;
  std::string machine;                           // path or name; empty: the program's (MACHINE ..) comment
  std::optional<std::filesystem::path> offsets;  // offsets file (created if missing)
  bool save_offsets = true;                      // write the offsets back after the run
  /// Parameter file (P1970x page etc.); created from the machine file's
  /// nominal geometry if missing; saved back (with its audit log) after the
  /// run when save_offsets is set. Without it, parameters are at defaults
  /// and the P1970x belief is the nominal geometry.
  std::optional<std::filesystem::path> params;
  std::optional<std::filesystem::path> trace;
  /// Programmed contour beside the compensated tool-centre path (CSV, docs/cutter_comp.md).
  std::optional<std::filesystem::path> programmed;
  std::optional<std::filesystem::path> state_json;
  sim::TraceOptions trace_options;
  interp::Options controller;
  bool quiet = false;  // no summary on `out`
  /// Probing work cell (machines/setup.hpp): the machine with its true
  /// pivots, the touch probe that gives G31 its skip signal, the artefacts.
  /// Replaces `machine`.
  std::optional<std::filesystem::path> setup;
  /// Where POPEN/DPRNT/PCLOS output goes (written atomically at the end of
  /// the run, also after an alarm, like a punched tape); empty: discarded.
  std::optional<std::filesystem::path> dprnt;
  /// In-memory DPRNT capture (for errormap); lines are appended.
  std::vector<std::string>* dprnt_lines = nullptr;
  /// `pivot run --servo`: the trace's act_* through the machine's drives
  /// (its drives: section) with these options (docs/servo.md).
  std::optional<ServoDriveArgs> servo;
  /// --servo-ideal: the drives follow the reference exactly (no lag).
  bool servo_ideal = false;
  /// A run without a trace evaluates its summary on a second thread
  /// (sim::SummaryThread; the same figures) when the process may run on two
  /// or more cores; false (--one-thread): everything on the calling thread.
  bool summary_thread = true;
};

/// The cores this process may run on: its affinity mask (`taskset -c 0`
/// gives 1), else what the machine has; at least 1. Whether a run takes a
/// second thread, and `pivot regress`'s default --jobs.
unsigned usable_cores();

/// Exit codes: 0 ok, 1 input diagnostics (NC, YAML, offsets), 2 usage.
int run_program(const RunRequest& request, std::ostream& out, std::ostream& err);

/// Where a machine name is looked for, in this order (docs/tools.md):
/// the folder of `near` (the program or data file), its ../machines and
/// ../../machines; each folder of $PIVOT_MACHINE_PATH (':'-separated), then
/// $PIVOT_MACHINES (the older single folder); ./machines; the machines/
/// folder beside the executable (the build tree links it there); and
/// ../share/pivot/machines relative to the executable (an install prefix).
/// No source directory is compiled in.
std::vector<std::filesystem::path> machine_search_dirs(const std::filesystem::path& near);

/// Resolve a machine argument: an existing file path, else `<name>.yaml` in
/// machine_search_dirs(program). Empty result if not found.
std::filesystem::path resolve_machine(const std::string& name_or_path, const std::filesystem::path& program);

}  // namespace pivot::app

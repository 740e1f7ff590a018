#pragma once
// `pivot errormap`: the rotary-axis error-map experiment of SCIENCE.md §1 run
// on the virtual machine. For each programming mode and map the setup's
// programs (map<N>_<mode>.nc beside the setup file, written by pivot post
// --probe) run with the setup's touch probe against its sphere; their DPRNT
// probe logs (or logs from a real machine in the same form) are reduced to
// error vectors, distances from the map average, LSE eccentric circles and
// LSE location errors, compared between the G54 modes and the P1970x modes.
//
// Probe log (one line per probing cycle, as O9810 prints it with DPRNT):
//   b_deg,c_deg,x_mm,y_mm,z_mm,radius_mm[,t_s]
// the measured sphere centre in the mode's program frame (t_s: time of the
// cycle, seconds from the program start, optional); the first line is
// the reference measurement at B = C = 0. Program frames: dpp and rtdfo
// machine-parallel, rtcp the table-fixed workpiece frame, tw the G68.2
// feature frame of pivot post (kin::tool_axis_frame of the probe axis).
// The reduction is probe::reduce_map (probing/errormap.hpp); this is the
// orchestration: files, runs, JSON, plots.
//
// JSON (schema "pivot errormap v1"): see the top of tools/src/errormap.cpp.

#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace pivot::app {

struct ErrormapRequest {
  std::filesystem::path setup;
  std::vector<std::string> modes = {"dpp", "rtdfo", "rtcp", "tw"};
  std::vector<int> maps = {1, 2, 3, 4};
  std::optional<std::filesystem::path> json;
  std::optional<std::filesystem::path> plots_dir;
  /// Read the probe logs map<N>_<mode>.log from here instead of running.
  std::optional<std::filesystem::path> logs_in;
  /// Write the probe logs of the runs here.
  std::optional<std::filesystem::path> logs_out;
  /// Write per mode the measured centres as probe-sphere v1 CSV (machine
  /// coordinates) for pivot calibrate.
  std::optional<std::filesystem::path> probe_sphere_out;
  /// Keep the controller's files of the test (offsets: G54 + H; params:
  /// the P1970x page with its audit log) in this folder instead of a
  /// temporary one, so that a program can be rerun by hand.
  std::optional<std::filesystem::path> work_dir;
  bool quiet = false;
};

/// Exit codes: 0 ok, 1 input error (setup, program alarm, bad log), 2 usage.
int errormap_command(const ErrormapRequest& request, std::ostream& out, std::ostream& err);

void add_errormap_command(CLI::App& app);
/// After parse, when the errormap subcommand was given.
bool errormap_command_parsed();
int run_errormap_command(std::ostream& out, std::ostream& err);

}  // namespace pivot::app

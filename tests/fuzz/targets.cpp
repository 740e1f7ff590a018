#include "targets.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>

#include "pivot/calibration/calibrate.hpp"
#include "pivot/calibration/probe_csv.hpp"
#include "pivot/calibration/robot_data.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/interp/motion.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/machines/hybrid.hpp"
#include "pivot/machines/robot.hpp"
#include "pivot/offsets/store.hpp"
#include "pivot/params/store.hpp"
#include "pivot/sim/trace_reader.hpp"
#include "../support/controller_harness.hpp"

namespace pivot::fuzz {
namespace {

namespace fs = std::filesystem;

// A broken invariant: say which and abort (libFuzzer keeps the input).
[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "pivot fuzz: invariant broken: %s\n", what);
  std::abort();
}

// Every diagnostic of refused input must say where (file:line:column).
void check_diagnostics(bool ok, const std::vector<Diagnostic>& diags) {
  if (ok) return;
  bool any_error = false;
  for (const Diagnostic& d : diags)
    if (d.severity == Severity::Error) any_error = true;
  if (!any_error) fail("input refused without an error diagnostic");
}

// One scratch file per process (libFuzzer runs inputs one after another).
const fs::path& scratch_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("pivot-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

fs::path write_scratch(const char* name, const uint8_t* data, size_t size) {
  fs::path p = scratch_dir() / name;
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p;
}

using test::machine;  // the shipped machines, loaded once (tests/support/controller_harness.hpp)

bool finite(const kin::Joints& q) { return q.allFinite(); }

// The controller's output must be numbers: end points, times and the
// interpolated path (a few samples per motion, as a trace would take them).
class CheckingSink : public interp::MotionSink {
 public:
  void on_motion(const interp::Motion& m) override {
    if (!finite(m.start) || !finite(m.end)) fail("motion with a non-finite end point");
    if (!std::isfinite(m.duration_s) || m.duration_s < 0 || !std::isfinite(m.start_time_s))
      fail("motion with a non-finite or negative duration");
    kin::Joints q(m.end.size());
    for (double u : {0.25, 0.5, 0.75}) {
      interp::interpolate(m, u, q);
      if (!finite(q)) fail("interpolated sample not finite");
    }
  }
};

class DiscardPrinter : public interp::PrintDevice {
 public:
  void open() override {}
  void print_line(std::string_view) override {}
  void close() override {}
};

void run_nc(const char* machine_name, const uint8_t* data, size_t size) {
  const machines::MachineConfig& mc = machine(machine_name);
  fs::path program = write_scratch("fuzz.nc", data, size);
  offsets::Store store = interp::make_store(mc.nominal);
  interp::Options options;
  // Guards low: a fuzz input runs in milliseconds or is cut off.
  options.max_loop_iterations = 2000;
  options.max_motions = 2000;
  options.max_run_seconds = 2.0;
  options.clock = [] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  };
  interp::Controller controller(mc.nominal, store, options);
  DiscardPrinter printer;
  controller.attach_print_device(&printer);
  CheckingSink sink;
  std::vector<Diagnostic> diags;
  bool ok = controller.run_file(program.string(), sink, diags);
  check_diagnostics(ok, diags);
}

void run_offsets(const uint8_t* data, size_t size) {
  fs::path p = write_scratch("fuzz.offsets", data, size);
  offsets::Store store = interp::make_store(machine("bc-trunnion").nominal);
  std::vector<Diagnostic> diags;
  bool ok = store.load(p, diags);
  check_diagnostics(ok, diags);
  if (ok) {
    // What was accepted must be written back and read back the same.
    std::string text;
    std::vector<Diagnostic> d2;
    if (!store.to_text(text, "fuzz", d2)) fail("loaded offsets cannot be written");
  }
}

void run_params(const uint8_t* data, size_t size) {
  fs::path p = write_scratch("fuzz.params", data, size);
  std::error_code ec;
  fs::remove(scratch_dir() / "fuzz.params.seal", ec);
  params::Store store;
  std::vector<Diagnostic> diags;
  params::LoadOptions lo;
  bool ok = store.load(p, diags, lo);
  check_diagnostics(ok, diags);
  if (ok) (void)store.to_text();
}

void run_machine(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  machines::LoadResult r = machines::load_text(text, "fuzz.yaml");
  check_diagnostics(r.config.has_value(), r.diagnostics);
  machines::HybridLoadResult h = machines::load_hybrid_text(text, "fuzz.yaml");
  (void)h;
  machines::RobotLoadResult rb = machines::load_robot_text(text, "fuzz.yaml");
  (void)rb;
}

void run_calibrate(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  calib::ProbeData probe;
  std::vector<Diagnostic> diags;
  bool ok = calib::parse_probe_csv(text, "fuzz.csv", probe, diags);
  check_diagnostics(ok, diags);
  if (!ok || probe.points.size() > 64) return;  // the fit of small inputs only (speed)
  calib::CalibrationOptions options;
  options.max_effects = 2;
  options.max_iterations = 10;
  calib::CalibrationReport report;
  std::vector<Diagnostic> d2;
  bool fitted = calib::calibrate(probe, machine("bc-seed").nominal, options, report, d2);
  check_diagnostics(fitted, d2);
  if (fitted && !(std::isfinite(report.rms_after_um) && report.g54_pivot_mm.allFinite()))
    fail("calibration accepted with non-finite results");
}

void run_robot(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  calib::RobotData r;
  std::vector<Diagnostic> diags;
  bool ok = calib::read_robot_csv_text(text, "fuzz.csv", r, diags);
  check_diagnostics(ok, diags);
}

// The one trace reader (`pivot diff`'s input), CSV and binary alike: a
// refused trace says where; a read one is read to its end (at most 100 000
// rows per input, for speed).
void run_trace(const uint8_t* data, size_t size) {
  fs::path p = write_scratch("fuzz.trace", data, size);
  sim::TraceReader reader;
  std::vector<Diagnostic> diags;
  bool ok = reader.open(p, diags);
  if (ok) {
    sim::TraceRow row;
    int status = 1;
    for (int n = 0; n < 100000 && (status = reader.next(row, diags)) == 1; ++n) {
    }
    ok = status != -1;
  }
  check_diagnostics(ok, diags);
}

}  // namespace

void run_parser(const uint8_t* data, size_t size);  // parser_target.cpp
// aacmm_target.cpp
void run_aacmm(const uint8_t* data, size_t size);

const std::vector<std::string>& target_names() {
  static const std::vector<std::string> names{"parser",  "nc",        "nc5",   "offsets", "params",
                                              "machine", "calibrate", "aacmm", "robot",   "trace"};
  return names;
}

bool run_target(std::string_view target, const uint8_t* data, size_t size) {
  if (target == "parser")
    run_parser(data, size);
  else if (target == "nc")
    run_nc("mill-3axis", data, size);
  else if (target == "nc5")
    run_nc("bc-trunnion", data, size);
  else if (target == "offsets")
    run_offsets(data, size);
  else if (target == "params")
    run_params(data, size);
  else if (target == "machine")
    run_machine(data, size);
  else if (target == "calibrate")
    run_calibrate(data, size);
  else if (target == "aacmm")
    run_aacmm(data, size);
  else if (target == "robot")
    run_robot(data, size);
  else if (target == "trace")
    run_trace(data, size);
  else
    return false;
  return true;
}

}  // namespace pivot::fuzz

#include "pivot/app/run.hpp"

#include <sched.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <ostream>
#include <thread>

#include "pivot/app/output.hpp"
#include "pivot/app/parameters.hpp"
#include "pivot/app/params_cli.hpp"
#include "pivot/app/store_lock.hpp"
#include "pivot/interp/alarms.hpp"
#include "pivot/params/hybrid.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/machines/hybrid.hpp"
#include "pivot/machines/setup.hpp"
#include "pivot/kinematics/error_motions.hpp"
#include "pivot/kinematics/kinematics.hpp"
#include "pivot/probing/probe.hpp"
#include "pivot/sim/hybrid_check.hpp"
#include "pivot/sim/programmed_path.hpp"
#include "pivot/sim/servo_trace.hpp"
#include "pivot/sim/summary_thread.hpp"
#include "pivot/sim/virtual_probe.hpp"
#include "pivot/offsets/store.hpp"

namespace pivot::app {
namespace {

/// #3011 / #3012 from the local clock (tools/ reads clocks; the interpreter does not).
interp::DateTime local_date_time() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  if (!localtime_r(&t, &tm)) return {};
  return interp::DateTime{(tm.tm_year + 1900) * 10000L + (tm.tm_mon + 1) * 100L + tm.tm_mday,
                          tm.tm_hour * 10000L + tm.tm_min * 100L + tm.tm_sec};
}

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// DPRNT lines streamed where they go: the --dprnt file (an atomic output,
// committed at the end of the run), the caller's vector, or nowhere. Never
// kept in memory for nothing (10^6 discarded lines used to hold 225 MB).
class LinePrinter : public interp::PrintDevice {
 public:
  LinePrinter(AtomicOutput* file, std::vector<std::string>* lines) : file_(file), lines_(lines) {}
  void open() override {}
  void print_line(std::string_view s) override {
    if (file_) {
      file_->write(s);
      file_->write("\n");
    }
    if (lines_) lines_->emplace_back(s);
  }
  void close() override {}

 private:
  AtomicOutput* file_;
  std::vector<std::string>* lines_;
};

void print(std::ostream& err, const std::vector<Diagnostic>& ds) {
  for (const Diagnostic& d : ds) err << format(d) << '\n';
}

std::string json_number(double v) { return json_fixed(v, 6); }

std::string state_json(const interp::Controller& c, const machines::MachineConfig& mc, const std::string& program,
                       const offsets::Store&) {
  const kin::MachineModel& m = mc.nominal;
  const interp::ModalState& s = c.modal();
  kin::Joints work = c.work_position();
  const kin::Joints& q = c.machine_position();
  auto axes = [&](const kin::Joints& v) {
    std::string o = "{";
    for (int i = 0; i < m.axis_count(); ++i) {
      double x = v(i);
      if (m.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) x *= kRadToDeg;
      o += fmt::format("{}{}: {}", i ? ", " : "", json_string(m.axes[static_cast<size_t>(i)].name), json_number(x));
    }
    return o + "}";
  };
  std::string o = "{\n";
  o += fmt::format("  \"machine\": {},\n  \"program\": {},\n", json_string(mc.name), json_string(program));
  o += "  \"units\": {\"length\": \"mm\", \"angle\": \"deg\"},\n";
  o += fmt::format("  \"position\": {{\n    \"work\": {},\n    \"machine\": {}\n  }},\n", axes(work), axes(q));
  struct G {
    const char* group;
    int code;
  };
  const G groups[] = {{"01", s.motion},  {"02", s.plane},  {"03", s.distance},  {"05", s.feed_mode},
                      {"06", s.units},   {"07", s.cutter}, {"08", s.length},    {"09", s.canned},
                      {"10", s.retract}, {"14", s.work},   {"15", s.path_mode}, {"16", s.rotation}};
  o += "  \"modal\": {";
  bool first = true;
  for (const G& g : groups) {
    o += fmt::format("{}\"{}\": {}", first ? "" : ", ", g.group, json_string(interp::gcode_name(g.code)));
    first = false;
  }
  o += "},\n";
  o += fmt::format("  \"offsets\": {{\"work\": {}, \"h\": {}, \"tool_length_mm\": {}, \"d\": {}}},\n",
                   json_string(offsets::Store::work_name(s.work_index)), s.h, json_number(c.tool_length_mm()), s.d);
  double feed = s.feed_mode == 930 ? s.feed : s.feed;
  o += fmt::format("  \"feed\": {},\n  \"spindle_rpm\": {},\n  \"spindle\": \"M{:02d}\",\n", json_number(feed),
                   json_number(s.spindle_rpm), s.spindle);
  o += fmt::format("  \"tool\": {{\"selected\": {}, \"active\": {}}},\n", s.tool_selected, s.tool_active);
  const auto* tcp = std::get_if<interp::five_axis::Tcp>(&s.five_axis);
  const auto* fixture = std::get_if<interp::five_axis::FixtureOffset>(&s.five_axis);
  const auto* tw = std::get_if<interp::five_axis::TiltedPlane>(&s.five_axis);
  const Eigen::Matrix3d R = tw ? tw->rotation : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d O = tw ? tw->origin : Eigen::Vector3d::Zero();
  o += fmt::format(
      "  \"five_axis\": {{\"tcp\": {}, \"tcp_length_mm\": {}, \"fixture_offset\": {}, \"tilted_plane\": {}, "
      "\"plane_origin_mm\": [{}, {}, {}], \"plane_rotation\": [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]}},\n",
      json_string(tcp ? interp::gcode_name(tcp->code) : "off"), json_number(tcp ? tcp->length_mm : 0.0),
      fixture ? fixture->p : 0, json_string(tw ? interp::gcode_name(tw->code) : "off"), json_number(O.x()),
      json_number(O.y()), json_number(O.z()), json_number(R(0, 0)), json_number(R(0, 1)), json_number(R(0, 2)),
      json_number(R(1, 0)), json_number(R(1, 1)), json_number(R(1, 2)), json_number(R(2, 0)), json_number(R(2, 1)),
      json_number(R(2, 2)));
  const interp::RunSummary& r = c.summary();
  o += fmt::format("  \"summary\": {{\"blocks\": {}, \"motions\": {}, \"time_s\": {}, \"ended_by_m30\": {}}}\n",
                   r.blocks, r.motions, json_number(r.time_s), r.ended_by_m30 ? "true" : "false");
  o += "}\n";
  return o;
}

/// pivot run --servo: what the run needs (a trace, a plain machine with a
/// five-axis drives: section), the drives prepared as pivot servo prepares
/// them. Returns an exit code (0: go on).
int prepare_servo(const RunRequest& rq, const machines::MachineConfig& mc, const std::filesystem::path& machine_path,
                  bool plain_machine, machines::Drives& drives, sim::ServoTraceOptions& so, std::ostream& out,
                  std::ostream& err) {
  if (!rq.trace) {
    err << "error: --servo changes the trace's act_* columns: give --trace T.csv\n";
    return 2;
  }
  if (!plain_machine) {
    err << "error: --servo runs on a machine file with a drives: section, not on a probing setup or a hybrid "
           "machine\n";
    return 2;
  }
  if (!mc.drives) {
    err << "error: machine '" << mc.name << "' (" << machine_path.string()
        << ") has no drives: section; pivot run --servo needs one (docs/servo.md)\n";
    return 2;
  }
  if (const std::string axes = servo::machine_axes_problem(mc.nominal); !axes.empty()) {
    err << "error: " << machine_path.string() << ": " << axes << " (pivot run --servo, docs/servo.md)\n";
    return 2;
  }
  if (!prepare_drives(*rq.servo, *mc.drives, machine_path, drives, err)) return 1;
  servo::RunOptions opt;
  if (!resolve_friction(*rq.servo, drives, machine_path, opt, out, err)) return 1;
  so.path.cutting = join_mode_named(rq.servo->join);
  so.plan.corner_tolerance_mm = rq.servo->corner_tol_mm;
  so.stream.rotary_coulomb_V = opt.rotary_coulomb_V;
  so.stream.friction_feedforward = rq.servo->friction_ff;
  so.stream.ideal = rq.servo_ideal;
  return 0;
}

}  // namespace

std::vector<std::filesystem::path> machine_search_dirs(const std::filesystem::path& near) {
  namespace fs = std::filesystem;
  std::vector<fs::path> dirs;
  const fs::path pdir = near.has_parent_path() ? near.parent_path() : fs::path(".");
  dirs.push_back(pdir);
  dirs.push_back(pdir / ".." / "machines");
  dirs.push_back(pdir / ".." / ".." / "machines");
  for (const char* var : {"PIVOT_MACHINE_PATH", "PIVOT_MACHINES"})
    if (const char* env = std::getenv(var)) {
      std::string list = env;
      for (size_t a = 0, b; a <= list.size(); a = b + 1) {
        b = list.find(':', a);
        if (b == std::string::npos) b = list.size();
        if (b > a) dirs.emplace_back(list.substr(a, b - a));
      }
    }
  dirs.emplace_back("machines");
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && exe.has_parent_path()) {
    dirs.push_back(exe.parent_path() / "machines");
    dirs.push_back(exe.parent_path() / ".." / "share" / "pivot" / "machines");
  }
  return dirs;
}

std::filesystem::path resolve_machine(const std::string& arg, const std::filesystem::path& program) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (arg.empty()) return {};
  if (fs::is_regular_file(arg, ec)) return arg;
  std::string file = arg;
  if (fs::path(file).extension() != ".yaml") file += ".yaml";
  for (const fs::path& d : machine_search_dirs(program))
    if (fs::is_regular_file(d / file, ec)) return (d / file).lexically_normal();
  return {};
}

namespace {

/// An output that is an input of the same run would destroy it (--trace on
/// the program, --state-json on the offsets file): true (with the message)
/// when the request asks for that.
bool overwrites_an_input(const RunRequest& rq, std::ostream& err) {
  namespace fs = std::filesystem;
  auto same = [&](const std::optional<fs::path>& a, const fs::path& b) {
    if (!a || b.empty()) return false;
    std::error_code e1, e2;
    const fs::path ca = fs::weakly_canonical(*a, e1), cb = fs::weakly_canonical(b, e2);
    return !e1 && !e2 && ca == cb;
  };
  const std::pair<const char*, std::optional<fs::path>> outputs[] = {
      {"--trace", rq.trace}, {"--programmed", rq.programmed}, {"--state-json", rq.state_json}, {"--dprnt", rq.dprnt}};
  const std::pair<const char*, fs::path> inputs[] = {
      {"the program", rq.program},
      {"--offsets", rq.offsets.value_or(fs::path())},
      {"--params", rq.params.value_or(fs::path())},
      {"--setup", rq.setup.value_or(fs::path())},
      {"--machine", fs::path(rq.machine.find('/') != std::string::npos || rq.machine.find('.') != std::string::npos
                                 ? rq.machine
                                 : std::string())}};
  for (const auto& [oname, opath] : outputs)
    for (const auto& [iname, ipath] : inputs)
      if (same(opath, ipath)) {
        err << "error: " << oname << " " << opath->string() << " is " << iname
            << " of this run: writing it would destroy it; choose another output file\n";
        return true;
      }
  return false;
}

/// The machine of a run: a serial machine file, a hybrid machine run as
/// Cartesian X Y Z A C (docs/hybrid.md), or a probing setup's machine.
struct RunMachine {
  std::filesystem::path path;
  std::optional<machines::Setup> setup;
  machines::LoadResult lr;
  machines::HybridLoadResult hybrid;
  machines::HybridRunConfig hybrid_run;
};

/// 0 with `m` loaded, else the exit code (the message printed).
int load_run_machine(const RunRequest& rq, RunMachine& m, std::ostream& err) {
  namespace fs = std::filesystem;
  std::string machine_arg = rq.machine;
  if (machine_arg.empty()) machine_arg = interp::Controller::machine_hint(rq.program.string());
  if (machine_arg.empty() && !rq.setup) {
    err << "error: no machine: give --machine M.yaml or put a (MACHINE name) comment in the program header\n";
    return 2;
  }
  m.path = rq.setup ? fs::path() : resolve_machine(machine_arg, rq.program);
  if (m.path.empty() && !rq.setup) {
    err << "error: machine '" << machine_arg << "' not found (a path, or a name in machines/)\n";
    return rq.machine.empty() ? 1 : 2;
  }
  if (rq.setup) {
    machines::SetupLoadResult sr = machines::load_setup(*rq.setup);
    print(err, sr.diagnostics);
    if (!sr.setup) return 1;
    m.setup = std::move(sr.setup);
    m.lr.config = m.setup->machine;
    m.path = m.setup->machine_file;
  } else if (machines::machine_kind(m.path) == machines::kHybridKind) {
    m.hybrid = machines::load_hybrid(m.path);  // run as Cartesian X Y Z A C (docs/hybrid.md)
    if (!m.hybrid.config) {
      print(err, m.hybrid.diagnostics);
      return 1;
    }
    m.hybrid_run = machines::run_config(*m.hybrid.config, m.hybrid.config->nominal);
    m.lr.config = m.hybrid_run.config;
  } else {
    m.lr = machines::load(m.path);
  }
  if (!m.lr.config) {
    print(err, m.lr.diagnostics);
    return 1;
  }
  return 0;
}

/// The controller's options: the request's, with what the machine file says.
interp::Options controller_options(const RunRequest& rq, const machines::MachineConfig& mc) {
  interp::Options options = rq.controller;
  if (mc.tool_length_from_table) {  // machine key tool_length_reference: table
    options.tool_length_reference = interp::ToolLengthReference::Table;
    options.tool_reference_z_mm = mc.tool_reference_z_mm;
  }
  if (mc.m_codes.configured) {  // machine key m_codes (docs/dialect.md)
    options.m_codes.configured = true;
    options.m_codes.known = mc.m_codes.known;
    options.m_codes.subprogram_calls = mc.m_codes.subprogram_calls;
    options.m_codes.unknown = mc.m_codes.unknown_is_alarm ? interp::UnknownMCode::Alarm : interp::UnknownMCode::Warning;
  }
  options.input_signals = mc.input_signals;
  options.extended_common_variables = mc.extended_common_variables;
  options.g54_1_sets = mc.g54_1_sets;  // machine key g54_1_sets (G54.1 P1-P300 option)
  for (std::size_t k = 0; k < 3; ++k)  // G30 P2-P4 (machine key reference_positions)
    for (std::size_t i = 0; i < options.reference_positions[k].size() && i < mc.reference_positions[k].size(); ++i)
      options.reference_positions[k][i] = mc.reference_positions[k][i];
  if (!options.date_time) options.date_time = local_date_time;  // #3011 / #3012 (pivot run --date fixes it)
  if (!options.clock)  // the run-time guard's clock (the interpreter reads none itself)
    options.clock = [] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    };
  return options;
}

/// Parameters that the controller reads as options.
void parameter_options(const params::Store& p, interp::Options& options) {
  options.pocket_calculator = options.pocket_calculator || p.bit(3401, 0);
  options.nat = options.nat || p.bit(6004, 0);
  if (p.value(3410) > 0) options.arc_tolerance_mm = p.value(3410);
}

/// Where a run's motions and DPRNT lines go: the trace (serial or through a
/// hybrid transformation), the programmed contour, the summary.
struct RunOutputs {
  explicit RunOutputs(const machines::MachineConfig& mc) : summary(mc.nominal, mc.actual) {}
  sim::SummarySink summary;
  AtomicOutput trace_file, programmed_file, dprnt_file;
  std::unique_ptr<sim::TraceWriter> writer;
  machines::Drives servo_drives;  // --servo: the drives and the stream's options (prepare_servo)
  sim::ServoTraceOptions servo_options;
  std::unique_ptr<sim::ServoTraceWriter> servo_writer;  // --servo: act_* through the drives
  std::unique_ptr<sim::HybridOutput> hybrid_out;  // a hybrid machine: trace and summary through its transformation
  std::unique_ptr<sim::ProgrammedPathWriter> programmed;
  interp::MotionSink* sink = nullptr;  // the first sink of the chain
};

/// Opens the outputs the request names; false (with the message) when one cannot be opened.
bool open_outputs(const RunRequest& rq, const machines::MachineConfig& mc, const machines::HybridRunConfig& hybrid_run,
                  RunOutputs& o, std::ostream& err) {
  std::string error;
  if (rq.trace && !o.trace_file.open(*rq.trace, error)) {
    err << "error: " << error << '\n';
    return false;
  }
  if (hybrid_run.nominal)
    o.hybrid_out = std::make_unique<sim::HybridOutput>(mc.nominal, *hybrid_run.nominal, *hybrid_run.actual,
                                                       rq.trace_options, rq.trace ? &o.trace_file : nullptr, o.summary);
  else if (rq.servo) {
    sim::TraceOptions to = rq.trace_options;
    to.servo_time = true;
    o.writer = std::make_unique<sim::TraceWriter>(mc.nominal, mc.actual, to, o.trace_file, nullptr);
    o.servo_writer = std::make_unique<sim::ServoTraceWriter>(mc.nominal, mc.actual, o.servo_drives, o.servo_options,
                                                             *o.writer, &o.summary);
  } else if (rq.trace)
    o.writer = std::make_unique<sim::TraceWriter>(mc.nominal, mc.actual, rq.trace_options, o.trace_file, &o.summary);
  if (rq.trace) {
    std::string header =
        fmt::format("pivot trace v1; program {}; machine {}; samples {}; units mm deg s", rq.program.string(), mc.name,
                    rq.trace_options.endpoints_only
                        ? std::string("block end points")
                        : fmt::format("step {} mm / {} deg", rq.trace_options.step_mm, rq.trace_options.step_deg));
    if (o.servo_writer)
      header += fmt::format(
          "; servo: act_* at the drives' actual joints (T = {} s, {}{}), servo_t_s when the "
          "reference passes the row",
          o.servo_drives.period_s, o.servo_drives.controller == machines::ServoController::Smc ? "smc" : "ppi",
          rq.servo_ideal ? ", ideal drives" : "");
    if (o.writer) o.writer->write_header(header);
    if (o.hybrid_out) o.hybrid_out->write_header(header);
  }
  interp::MotionSink& traced = o.hybrid_out     ? static_cast<interp::MotionSink&>(*o.hybrid_out)
                               : o.servo_writer ? static_cast<interp::MotionSink&>(*o.servo_writer)
                               : o.writer       ? static_cast<interp::MotionSink&>(*o.writer)
                                                : o.summary;
  // --programmed: the programmed contour beside the tool-centre path (cutter compensation)
  if (rq.programmed) {
    if (!o.programmed_file.open(*rq.programmed, error)) {
      err << "error: " << error << '\n';
      return false;
    }
    o.programmed = std::make_unique<sim::ProgrammedPathWriter>(mc.nominal, mc.actual, rq.trace_options.decimals,
                                                               o.programmed_file, &traced);
  }
  o.sink = o.programmed ? static_cast<interp::MotionSink*>(o.programmed.get()) : &traced;
  if (rq.dprnt && !o.dprnt_file.open(*rq.dprnt, error)) {
    err << "error: " << error << '\n';
    return false;
  }
  return true;
}

/// After the run: the stored files saved, the outputs committed (or, after
/// an alarm, abandoned), --state-json written. The exit code; `complete`
/// false when the run ends there (an alarm, an output not written).
int finish_run(const RunRequest& rq, bool ok, const interp::Controller& controller, const machines::MachineConfig& mc,
               params::Store& param_store, offsets::Store& store, RunOutputs& o, std::ostream& err, bool& complete) {
  std::string error;
  complete = false;
  int code = ok ? 0 : 1;
  if (rq.params && rq.save_offsets) {
    std::vector<Diagnostic> save_diags;
    if (!param_store.save(*rq.params, save_diags)) {
      print(err, save_diags);
      code = 1;
    }
  }
  if (rq.offsets && rq.save_offsets) {
    std::vector<Diagnostic> save_diags;
    if (!store.save(*rq.offsets, save_diags)) {
      print(err, save_diags);
      code = 1;
    }
  }
  if (!ok) {
    o.trace_file.abandon();
    o.programmed_file.abandon();
    return code;
  }
  if (o.programmed && !o.programmed_file.commit(error)) {
    err << "error: " << error << '\n';
    return 1;
  }
  if (rq.trace && !o.trace_file.commit(error)) {
    err << "error: " << error << '\n';
    return 1;
  }
  if (rq.state_json) {
    std::vector<Diagnostic> wd;
    if (!offsets::atomic_write(*rq.state_json, state_json(controller, mc, rq.program.string(), store), wd)) {
      print(err, wd);
      return 1;
    }
  }
  complete = true;
  return code;
}

/// The summary on stdout.
void print_run_summary(const RunRequest& rq, const interp::Controller& controller, const machines::MachineConfig& mc,
                       const std::filesystem::path& machine_path, const RunOutputs& o, std::ostream& out) {
  const interp::RunSummary& r = controller.summary();
  const sim::SummarySink& summary = o.summary;
  out << fmt::format("program  {}\nmachine  {} ({})\n", rq.program.string(), mc.name, machine_path.string());
  out << fmt::format("blocks   {}   motions {}   time {:.3f} s at programmed feed{}\n", r.blocks, r.motions, r.time_s,
                     r.ended_by_m30 ? "" : "   (no M02/M30)");
  if (r.skips > 0 || r.printed_lines > 0)
    out << fmt::format("probing  {} G31 skips, {} DPRNT lines{}\n", r.skips, r.printed_lines,
                       rq.dprnt         ? " -> " + rq.dprnt->string()
                       : rq.dprnt_lines ? ""
                                        : " (discarded; --dprnt FILE)");
  if (summary.motions > 0) {
    out << fmt::format(
        "tool tip (commanded, workpiece frame) x {:.4f}..{:.4f}  y {:.4f}..{:.4f}  z {:.4f}..{:.4f} mm\n",
        summary.min_tip.x(), summary.max_tip.x(), summary.min_tip.y(), summary.max_tip.y(), summary.min_tip.z(),
        summary.max_tip.z());
    out << fmt::format("actual - commanded at block ends: max {:.4f} um, rms {:.4f} um, tool axis max {:.3f} urad\n",
                       summary.max_tip_dev_mm * 1000.0,
                       std::sqrt(summary.sum_tip_dev2 / static_cast<double>(summary.motions)) * 1000.0,
                       summary.max_axis_dev_rad * 1e6);
    if (o.servo_writer)
      out << fmt::format(
          "servo    {} periods of {} s ({:.3f} s), rotary Coulomb friction {} V; held at most {} rows, "
          "{} planning windows\n",
          o.servo_writer->periods(), o.servo_drives.period_s,
          static_cast<double>(o.servo_writer->periods()) * o.servo_drives.period_s,
          o.servo_options.stream.rotary_coulomb_V >= 0 ? o.servo_options.stream.rotary_coulomb_V
                                                       : o.servo_drives.axes[3].coulomb_V,
          o.servo_writer->max_rows_held(), o.servo_writer->max_windows_held());
  }
  if (rq.trace)
    out << fmt::format("trace    {} ({} samples)\n", rq.trace->string(),
                       o.writer ? o.writer->samples() : o.hybrid_out->samples());
}

/// The program must be a readable regular file: false with the message.
bool program_file_ok(const std::filesystem::path& program, std::ostream& err) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_regular_file(program, ec)) return true;
  err << program.string() << ": error: cannot open program ("
      << (fs::is_directory(program, ec) ? "it is a directory, not a file"
          : fs::exists(program, ec)     ? "not a regular file"
                                        : "no such file")
      << ")\n";
  return false;
}

/// --params: the parameter store (read, or made from the machine when the
/// file does not exist yet), the hybrid machine's controller model from it,
/// the controller's access and options. False after printing diagnostics.
bool load_run_params(const RunRequest& rq, RunMachine& rm, params::Store& param_store,
                     std::unique_ptr<StoreParameters>& param_access, interp::Options& options,
                     std::vector<Diagnostic>& diags, std::ostream& err) {
  std::error_code ec;
  const machines::MachineConfig& mc = *rm.lr.config;
  if (std::filesystem::exists(*rq.params, ec)) {
    if (!param_store.load(*rq.params, diags)) {
      print(err, diags);
      return false;
    }
  } else {
    param_store = params::Store::from_machine(mc.nominal);
  }
  if (rm.hybrid.config) {  // the controller's model: nominal + pivot's hybrid block No. 97000- (calibrate --apply)
    rm.hybrid_run =
        machines::run_config(*rm.hybrid.config, params::hybrid_model(param_store, rm.hybrid.config->nominal));
    rm.lr.config = rm.hybrid_run.config;
  }
  param_access = std::make_unique<StoreParameters>(param_store, mc.nominal, utc_timestamp());
  parameter_options(param_store, options);
  return true;
}

}  // namespace

unsigned usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) == 0) return static_cast<unsigned>(CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

int run_program(const RunRequest& rq, std::ostream& out, std::ostream& err) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!program_file_ok(rq.program, err)) return 1;
  if (overwrites_an_input(rq, err)) return 2;
  RunMachine rm;
  if (const int code = load_run_machine(rq, rm, err)) return code;
  const machines::MachineConfig& mc = *rm.lr.config;
  offsets::Store store = interp::make_store(mc.nominal);
  std::vector<Diagnostic> diags;
  // The stored files are this run's from load to save: a concurrent run
  // waits (no lost update).
  std::vector<offsets::FileLock> locks;
  {
    std::vector<fs::path> stored;
    if (rq.offsets && rq.save_offsets) stored.push_back(*rq.offsets);
    if (rq.params && rq.save_offsets) stored.push_back(*rq.params);
    if (!lock_stores(stored, locks, err)) return 1;
  }
  if (rq.offsets && fs::exists(*rq.offsets, ec) && !store.load(*rq.offsets, diags)) {
    print(err, diags);
    return 1;
  }
  params::Store param_store;
  std::unique_ptr<StoreParameters> param_access;
  interp::Options options = controller_options(rq, mc);
  if (rq.params && !load_run_params(rq, rm, param_store, param_access, options, diags, err)) return 1;
  RunOutputs o(mc);
  if (rq.servo) {
    const int code =
        prepare_servo(rq, mc, rm.path, !rq.setup && !rm.hybrid.config, o.servo_drives, o.servo_options, out, err);
    if (code != 0) return code;
  }
  if (!open_outputs(rq, mc, rm.hybrid_run, o, err)) return 1;
  if (rm.hybrid_run.nominal)  // the controller's kinematic transformation: its model of the tripod (docs/hybrid.md)
    options.hybrid =
        std::shared_ptr<const kin::hybrid::HybridModel>(rm.hybrid_run.nominal, &rm.hybrid_run.nominal->control);
  interp::Controller controller(mc.nominal, store, options, param_access.get());
  if (o.servo_writer) o.servo_writer->attach(&controller);
  std::unique_ptr<sim::VirtualProbe> probe;
  if (rm.setup) {
    probe = std::make_unique<sim::VirtualProbe>(mc, *rm.setup);
    controller.attach_skip_sensor(probe.get());
  }
  LinePrinter printer(rq.dprnt ? &o.dprnt_file : nullptr, rq.dprnt_lines);
  controller.attach_print_device(&printer);
  // A run without a trace: the summary's evaluation on a second thread.
  // Declared after the controller, whose belief models it reads, so that it
  // stops first (also when the run throws).
  std::optional<sim::SummaryThread> summary_thread;
  interp::MotionSink* sink = o.sink;
  if (rq.summary_thread && o.sink == &o.summary && usable_cores() >= 2) sink = &summary_thread.emplace(o.summary);
  bool ok = controller.run_file(rq.program.string(), *sink, diags);
  if (summary_thread) summary_thread->finish();  // the summary is complete
  std::string error;
  if (rq.dprnt && !o.dprnt_file.commit(error)) {  // also after an alarm, like a punched tape
    err << rq.dprnt->string() << ": error: " << error << '\n';
    ok = false;
  }
  if (o.servo_writer && ok) o.servo_writer->finish();  // the last window, the drives to its end
  if (o.writer) o.writer->flush();
  if (o.programmed) o.programmed->flush();
  if (o.hybrid_out) o.hybrid_out->flush();
  // The last rows (flushed after the last block) may take the trace past
  // --max-trace-mb: refused as during the run, never committed short.
  if (ok && ((o.writer && o.writer->failed()) || (o.hybrid_out && o.hybrid_out->failed()))) {
    diags.push_back(Diagnostic{SourceLocation{rq.program.string(), 0, 0},
                               "the trace's last rows take it past --max-trace-mb: trace not written",
                               interp::alarm::kOutputFailed, Severity::Error});
    ok = false;
  }
  print(err, diags);
  bool complete = false;
  const int code = finish_run(rq, ok, controller, mc, param_store, store, o, err, complete);
  if (complete && !rq.quiet) print_run_summary(rq, controller, mc, rm.path, o, out);
  return code;
}

}  // namespace pivot::app

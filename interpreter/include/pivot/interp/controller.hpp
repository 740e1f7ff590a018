#pragma once
// The controller: modal state machine plus program flow (GOTO, WHILE,
// M98/M99, G65) over a streamed NC file. Executes block by block; each block
// is a transaction (checked whole, then state changes and motion goes out).

#include <Eigen/Core>
#include <array>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/interp/block.hpp"
#include "pivot/interp/devices.hpp"
#include "pivot/interp/dialect.hpp"
#include "pivot/interp/five_axis_mode.hpp"
#include "pivot/interp/motion.hpp"
#include "pivot/interp/parameters.hpp"
#include "pivot/interp/source.hpp"
#include "pivot/kinematics/hybrid.hpp"
#include "pivot/kinematics/model.hpp"
#include "pivot/offsets/store.hpp"

namespace pivot::interp {

/// How the H value relates to the physical tool (machine YAML key
/// `tool_length_reference`, docs/interpreter.md "Tool length").
enum class ToolLengthReference {
  /// H is the tool's length from the spindle gauge line to its tip (the
  /// physical length; Fanuc's "tool length measured off the machine").
  GaugeLine,
  /// H is the machine Z of the gauge line with the tip touching a reference
  /// surface (the table or the part's Z zero): negative on most machines.
  /// The physical length is H - Options::tool_reference_z_mm.
  Table
};

/// Controller parameters. Where FANUC.md marks a behaviour uncertain it is a
/// documented option here rather than a constant in the code.
struct Options {
  /// No. 3401#0 DPI ("pocket calculator"): a value without a decimal point
  /// means mm / inch / deg / s instead of least input increments.
  bool pocket_calculator = false;
  double increment_mm = 0.001;     // IS-B least input increment, metric
  double increment_inch = 0.0001;  // IS-B, inch
  double increment_deg = 0.001;    // IS-B, rotary axes
  /// Block skip switches /1 .. /9 (index 1..9; "/" alone is /1).
  std::array<bool, 10> block_skip{};
  bool optional_stop = false;  // M01 (no effect on the motion; reported)
  /// Allowed difference of start and end radius of an arc (No. 3410), mm.
  double arc_tolerance_mm = 0.02;
  /// Hang guard: backward jumps (WHILE repeats, backward GOTO, M99 in the
  /// main program) allowed per run before alarm PV0002.
  long max_loop_iterations = 10'000'000;
  int max_call_depth = 10;   // M98 + G65 nesting (Fanuc 0i/16i: 10)
  int max_macro_levels = 4;  // G65 local-variable levels below main
  /// Warn when a G54-pivot mode (DPP, G54.2) and a P1970x mode (G43.4/5,
  /// G68.2) run on one machine whose stored pivots differ by more (mm).
  double pivot_mismatch_tol_mm = 0.005;
  /// No. 6004#0 NAT: 0 -> ATAN in 0..360 and ASIN in 270..90 (Fanuc
  /// default), 1 -> ATAN in -180..180 and ASIN in -90..90.
  bool nat = false;
  /// G31 that reaches its end point without a skip signal: true -> alarm
  /// PV0010 (a probing cycle must not go on with a stale #5061); false ->
  /// Fanuc's plain behaviour, the move ends at its end point and #5061-
  /// hold that point.
  bool skip_alarm_without_signal = true;
  /// Directories searched for M98/G65 programs not found in the same file:
  /// files O<n>.nc, O<n>.NC, O<n>, <n>.nc (after the program's own folder).
  std::vector<std::string> program_path;
  /// Tool length convention (see ToolLengthReference). For Table:
  /// `tool_reference_z_mm` = machine Z of the gauge line when it would touch
  /// the reference surface itself (a tool of zero length), mm.
  ToolLengthReference tool_length_reference = ToolLengthReference::GaugeLine;
  double tool_reference_z_mm = 0.0;
  /// Run guards besides max_loop_iterations, 0 = off. `max_motions`: motions
  /// emitted per run before alarm PV0014. `max_run_seconds`: time a run may
  /// take before alarm PV0013, measured only through `clock` (monotonic
  /// seconds; the interpreter never reads a clock itself), read about every
  /// 1024 blocks; without a clock there is no time limit.
  long max_motions = 0;
  double max_run_seconds = 120.0;
  /// A plain positioning block (G00 / G01 with axis words and F, in the
  /// plainest modal state: interpreter/src/plain.cpp) takes the short path
  /// of prepare(); false sends every block through the general steps. Both
  /// give the same motions and alarms (tests/interpreter/plain_test.cpp
  /// runs programs both ways); the switch exists for that comparison.
  bool plain_fast_path = true;
  std::function<double()> clock;
  /// Cutter compensation (docs/cutter_comp.md): G41 / G42 with D0 is alarm
  /// PS0030 (a Fanuc control compensates by 0 instead: false); more blocks
  /// without motion in the plane than No. 19625 allows is alarm PS0041
  /// (true) instead of Fanuc's perpendicular vector and a warning (false).
  bool cutter_comp_d0_alarm = true;
  bool cutter_comp_lookahead_alarm = false;
  /// A canned cycle under G41 / G42: true -> the compensation is ignored for
  /// the cycle (the held element ends on its perpendicular vector, the holes
  /// are drilled at their programmed positions, the next move in the plane
  /// after the cycle starts the compensation up again) as a Fanuc control is
  /// believed to do [U]; false -> alarm PV0031 (pivot's earlier refusal).
  bool cycle_ignores_cutter_comp = true;
  /// Called about every 65536 blocks with (bytes read, file size) of the
  /// main program. Must not throw.
  std::function<void(int64_t, int64_t)> progress;
  /// The dialect (docs/dialect.md): the machine's M codes (machine key
  /// `m_codes`), the #3011/#3012 date source (injected; none: 0), the input
  /// interface signals UI000-UI031, UI100-, UI200-, UI300- (#1000-#1035,
  /// machine key `interface_signals`), the #100000-#199999 extended common
  /// variables (machine key `extended_common_variables`), and whether a
  /// #3006 message stop resumes (warning) instead of ending the run.
  MCodeTable m_codes;
  DateTimeSource date_time;
  std::array<uint32_t, 4> input_signals{};
  bool extended_common_variables = false;
  bool resume_after_message_stop = false;
  /// G54.1 P1-P48 (48) or P1-P300 (300, the 300-set option; machine key
  /// `g54_1_sets`): a higher P, in G54.1, G10 L20 or #14001-, is an alarm.
  int g54_1_sets = 48;
  // Canned cycles read their parameters from the parameter page
  // (ParameterAccess): No. 5114 / 5115 (G73 / G83 d), 5101#0 FXY, #4 RD1,
  // #5 RD2, 5200#0 (docs/cycles.md, "Parameters").
  /// A hybrid (parallel) machine (docs/hybrid.md): the controller's
  /// kinematic transformation, its model of the machine. The controller's
  /// MachineModel is then the Cartesian X Y Z A C of
  /// kin::hybrid::cartesian_model; every motion is checked through this
  /// model's IK to the leg lengths at the block (alarm PV0006 outside the
  /// workspace), carries its drive positions (Motion::drives_*), and G43.4 /
  /// G43.5 / G68.2 + G53.1 place the tool tip and axis through it. Null: a
  /// serial machine.
  std::shared_ptr<const kin::hybrid::HybridModel> hybrid;
  /// G30 P2 / P3 / P4: the 2nd, 3rd and 4th reference positions, No. 1241,
  /// 1242, 1243 (machine coordinates per axis, mm / rad; machine key
  /// `reference_positions`, docs/dialect.md). Unset: machine zero.
  std::array<std::array<double, offsets::kMaxAxes>, 3> reference_positions{};
};

/// Canned-cycle data (group 09), kept from block to block until G80 or a
/// group-01 code clears it (docs/cycles.md). Levels are absolute program
/// (or, under G68.2, feature-frame) coordinates along the drilling axis.
struct CycleState {
  bool levels = false;  // the initial level is set (cycle mode entered)
  double initial = 0.0;
  bool has_r = false, has_z = false;
  double r = 0.0, z = 0.0;  // R level and hole bottom (mm)
  double q = 0.0;           // G73/G83 depth of cut, G76/G87 shift (mm)
  double dwell_s = 0.0;     // P
  bool rigid = false;       // M29 given: G84 / G74 are rigid tapping
};

/// Modal state with Fanuc G codes stored as code*10 (G54.1 -> 541).
/// The programmable coordinate transforms of the program frame
/// (docs/dialect.md): G50.1 / G51.1 mirror image (mirror.cpp), G50 / G51
/// scaling (scaling.cpp), G15 / G16 polar coordinate input (polar.cpp).
/// Centres are program coordinates (mm, rad) per machine axis.
struct ProgramTransforms {
  uint32_t mirror_axes = 0;  // bit i: axis i mirrored (G51.1)
  std::array<double, offsets::kMaxAxes> mirror_centre{};
  bool scaling = false;                           // G51
  std::array<double, offsets::kMaxAxes> scale{};  // factor per axis (1 on the axes G51 leaves alone)
  std::array<double, offsets::kMaxAxes> scale_centre{};
  bool polar = false;            // G16
  double polar_radius_mm = 0.0;  // the last polar radius and angle (about the work origin)
  double polar_angle_rad = 0.0;
};

struct ModalState {
  int motion = 0;       // 01: 0 10 20 30
  int plane = 170;      // 02
  int distance = 900;   // 03
  int feed_mode = 940;  // 05
  int units = 210;      // 06
  int cutter = 400;     // 07
  int length = 490;     // 08
  int canned = 800;     // 09
  int retract = 980;    // 10
  int work = 540;       // 14
  int path_mode = 640;  // 15
  int rotation = 690;   // 16
  /// G09 (group 00, one shot): exact stop at the end of this block only;
  /// false again from the next block on.
  bool exact_stop_block = false;
  /// G05.1 Q1 (AI contour control, look-ahead) until G05.1 Q0; the G61 /
  /// G64 state of group 15 is kept underneath (docs/servo.md, "Segment joins").
  bool ai_contour = false;
  int work_index = offsets::kG54;
  int h = 0, d = 0;
  double feed = 0.0;  // as programmed, mm/min (G94), mm/rev (G95) or 1/min (G93)
  double spindle_rpm = 0.0;
  int spindle = 5;  // 3, 4, 5
  int tool_selected = 0, tool_active = 0;
  int last_m = -1;
  // G68 in-plane rotation
  int rot_a = -1, rot_b = -1;  // plane axis indices
  double rot_ca = 0, rot_cb = 0, rot_angle = 0;
  // The five-axis mode with its own data (five_axis_mode.hpp): DPP, G54.2,
  // G43.4/G43.5 or G68.2. Query it through interp::programming_mode(modal)
  // (modes.hpp) unless a mode's data is needed.
  five_axis::Mode five_axis;
  int g10_l52 = 0;               // 52 / 50 while programmable parameter input is on (until G11)
  CycleState cycle;              // group 09 data (cycles.cpp)
  ProgramTransforms transforms;  // G51.1 mirror, G51 scaling, G16 polar (docs/dialect.md)
};

/// "G01" style name of a code*10 value ("G54.1").
std::string gcode_name(int code10);

struct RunSummary {
  long blocks = 0;  // blocks executed (incl. macro statements)
  long motions = 0;
  double time_s = 0.0;  // at programmed feed / rapid rates
  bool ended_by_m30 = false;
  long skips = 0;          // G31 blocks executed
  long printed_lines = 0;  // DPRNT lines
};

/// An empty offsets store with the axes of `machine` (names, rotary or not):
/// the store a Controller on that machine reads and writes.
offsets::Store make_store(const kin::MachineModel& machine);

class Controller {
 public:
  /// `machine` is the controller's (nominal) model; `store` the offsets it
  /// reads and writes. Both must outlive the controller.
  Controller(const kin::MachineModel& machine, offsets::Store& store, Options options = {},
             ParameterAccess* parameters = nullptr);
  ~Controller();

  /// Execute the program in `path` from its start to M02/M30 (or the end of
  /// the file). Stops at the first alarm: returns false with diagnostics;
  /// state changes of blocks executed before the alarm stay (like a real
  /// control), the failing block changes nothing.
  bool run_file(const std::string& path, MotionSink& sink, std::vector<Diagnostic>& diagnostics);

  /// Execute one already parsed NC block that contains no program-flow
  /// statement (GOTO, WHILE, M98/M99, G65): all or nothing.
  [[nodiscard]] bool execute(const Block& b, const std::string& file, MotionSink& sink,
                             std::vector<Diagnostic>& diagnostics);

  const ModalState& modal() const;
  const kin::Joints& machine_position() const;
  /// Absolute position per axis in the workpiece coordinate system (mm, rad).
  kin::Joints work_position() const;
  /// Physical tool length the controller assumes now (gauge line to tip,
  /// mm): the signed G43/G44 offset, less tool_reference_z_mm under
  /// ToolLengthReference::Table; the TCP length under G43.4/G43.5; 0 under G49.
  double tool_length_mm() const;
  const RunSummary& summary() const;
  const kin::MachineModel& machine() const;
  /// Origin of the workpiece frame per axis in machine coordinates: active
  /// work offset + external offset + G52 + G92 (mm, rad), computed from the
  /// offsets store each time (no cache to go stale).
  kin::Joints work_origin() const;
  /// The skip signal source for G31 (none: G31 never triggers) and the
  /// POPEN/DPRNT device (none: DPRNT output is discarded, counted in the
  /// summary). Both must outlive the run.
  void attach_skip_sensor(SkipSensor* s);
  void attach_print_device(PrintDevice* d);
  /// Where M98/G65 programs not in the calling file are looked up (none:
  /// the built-in search of Options::program_path, see FileProgramLibrary).
  /// Must outlive the run.
  void attach_program_library(ProgramLibrary* l);
  /// Machine header comment of the last program, e.g. "(MACHINE bc-trunnion)".
  static std::string machine_hint(const std::string& program_path);

 private:
  // Description (machine, store, options) and state (modal, position,
  // work frame, macro, flow, five-axis, devices) live in the Impl as values
  // (interpreter/src/controller_impl.hpp).
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivot::interp

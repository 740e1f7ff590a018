#pragma once
// Internal to interpreter/src: the controller's implementation, shared by
// the phase files (docs/interpreter.md):
//   words.cpp         words, G-code table, units        (STEP 1 of prepare)
//   macro.cpp         Macro B expressions, system variables
//   decode.cpp        prepare(): modal decode, the block's checks, dispatch
//   plan.cpp          motion planning (G00-G03, limits, feed, time), commit
//   modes/*.cpp       the five-axis modes: dpp, fixture_offset (G54.2),
//                     tcp (G43.4/G43.5), tilted_plane (G68.2 family)
//   flow.cpp          program flow: GOTO, WHILE, M98/M99, G65, run_file
//   program_library.cpp  subprogram file search (the default ProgramLibrary)
//   devices.cpp       G31 skip, POPEN/DPRNT/PCLOS
//   controller.cpp    construction, public accessors, execute()
// A block is a transaction: prepare() reads state and fills a BlockPlan,
// commit() applies it. Nothing here prints, reads a clock or exits.

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <unordered_map>

#include "pivot/interp/alarms.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/interp/macro_calls.hpp"
#include "pivot/interp/gcodes.hpp"
#include "pivot/interp/modes.hpp"
#include "pivot/interp/twp.hpp"
#include "pivot/kinematics/arc.hpp"
#include "pivot/kinematics/euler.hpp"
#include "pivot/kinematics/hybrid_transform.hpp"
#include "pivot/kinematics/kinematics.hpp"
#include "pivot/kinematics/pivot.hpp"
#include "cutter_comp.hpp"

namespace pivot::interp {
namespace detail {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDeg = kPi / 180.0;
inline constexpr double kInch = 25.4;

using offsets::MacroValue;

struct Value {
  double v = 0.0;
  bool null = false;
};

enum class Group : int8_t {
  None = -1,
  G00 = 0,
  G01 = 1,
  G02 = 2,
  G03 = 3,
  G05 = 5,
  G06 = 6,
  G07 = 7,
  G08 = 8,
  G09 = 9,
  G10 = 10,
  G14 = 14,
  G15 = 15,
  G16 = 16
};

struct GInfo {
  int code10;
  int group;
  bool supported;
};

// Every G code pivot knows. Codes a real Fanuc M control has but pivot does
// not simulate are listed as unsupported so that the alarm can say so.
inline constexpr GInfo kGCodes[] = {
    {0, 1, true},
    {10, 1, true},
    {20, 1, true},
    {30, 1, true},
    {40, 0, true},
    {51, 0, true},
    {90, 0, true},
    {100, 0, true},
    {110, 0, true},
    {170, 2, true},
    {180, 2, true},
    {190, 2, true},
    {200, 6, true},
    {210, 6, true},
    {280, 0, true},
    {390, 0, true},  // G39 corner circular interpolation (corner_arc.cpp)
    {520, 0, true},
    {530, 0, true},
    {650, 0, true},
    {920, 0, true},
    {900, 3, true},
    {910, 3, true},
    {930, 5, true},
    {940, 5, true},
    {950, 5, true},
    {400, 7, true},
    {430, 8, true},
    {440, 8, true},
    {490, 8, true},
    {800, 9, true},
    {730, 9, true},
    {740, 9, true},
    {760, 9, true},
    {810, 9, true},
    {820, 9, true},
    {830, 9, true},
    {840, 9, true},
    {850, 9, true},
    {860, 9, true},
    {870, 9, true},
    {880, 9, true},
    {890, 9, true},
    {980, 10, true},
    {990, 10, true},
    {540, 14, true},
    {550, 14, true},
    {560, 14, true},
    {570, 14, true},
    {580, 14, true},
    {590, 14, true},
    {541, 14, true},
    {610, 15, true},
    {620, 15, true},
    {630, 15, true},
    {640, 15, true},
    {680, 16, true},
    {690, 16, true},
    {434, 8, true},
    {435, 8, true},
    {542, 23, true},
    {682, 16, true},
    {683, 16, true},
    {684, 16, true},
    {531, 0, true},
    {536, 0, true},
    {300, 0, true},   // G30 2nd-4th reference position (reference.cpp)
    {500, 11, true},  // G50 / G51 scaling (scaling.cpp)
    {510, 11, true},
    {501, 22, true},  // G50.1 / G51.1 programmable mirror image (mirror.cpp)
    {511, 22, true},
    {150, 17, true},  // G15 / G16 polar coordinates (polar.cpp)
    {160, 17, true},
    // known Fanuc codes not simulated (yet)
    {50, 0, false},
    {71, 0, false},
    {101, 0, false},
    {121, 0, false},
    {130, 0, false},
    {220, 0, false},
    {230, 0, false},
    {270, 0, false},
    {290, 0, false},
    {310, 0, true},
    {330, 0, false},
    {410, 7, true},
    {420, 7, true},
    {431, 8, false},
    {450, 0, false},
    {460, 0, false},
    {470, 0, false},
    {480, 0, false},
    {600, 0, false},
    {660, 0, false},
    {661, 0, false},
    {670, 0, false},
};

inline const GInfo* find_g(int code10) {
  for (const GInfo& g : kGCodes)
    if (g.code10 == code10) return &g;
  return nullptr;
}

inline bool is_axis_letter(char c) {
  return c == 'X' || c == 'Y' || c == 'Z' || c == 'A' || c == 'B' || c == 'C' || c == 'U' || c == 'V' || c == 'W';
}

// Letters a Fanuc M control accepts at all (anything else is PS0009).
inline bool is_known_letter(char c) { return c >= 'A' && c <= 'Z' && c != 'G' && c != 'N' && c != 'O'; }

inline double round_half_away(double v) { return v < 0 ? -std::floor(-v + 0.5) : std::floor(v + 0.5); }

/// The largest magnitude of an NC word (15 digits, like a literal), and of a
/// value converted to an integer (macro operators, #3000, GOTO, #3901).
inline constexpr double kMaxWordValue = 1e15;
/// `v` rounded to an integer when |v| < kMaxWordValue (no undefined
/// double -> integer conversion); false for larger or non-finite values.
inline bool to_integer(double v, long long& out) {
  const double r = round_half_away(v);
  if (!(std::abs(r) < kMaxWordValue)) return false;
  out = static_cast<long long>(r);
  return true;
}
/// A number for a message: %g, so 1e304 does not print 305 digits.
inline std::string format_value(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct ResolvedWord {
  char letter;
  double value;      // as written or evaluated; not unit-scaled
  bool has_decimal;  // literal with '.', or an expression (counts as decimal)
  bool from_expr;
  int column;
};

/// A word's value as the user wrote it ("1." or "1500"), for messages.
inline std::string written(const ResolvedWord& w) {
  char buf[40];
  std::snprintf(buf, sizeof buf, w.has_decimal ? "%.6g" : "%.0f", w.value);
  std::string s = buf;
  if (w.has_decimal && s.find('.') == std::string::npos && s.find('e') == std::string::npos) s += '.';
  return s;
}

/// One value of a tool offset (G10 L10-L13, #2001-, #10001-#13999): the
/// one encoding both the G10 writer and the system variables use.
enum class ToolField : uint8_t { HGeometry, HWear, DGeometry, DWear };
inline double& tool_field(offsets::ToolOffset& t, ToolField f) {
  switch (f) {
    case ToolField::HGeometry:
      return t.h_geometry_mm;
    case ToolField::HWear:
      return t.h_wear_mm;
    case ToolField::DGeometry:
      return t.d_geometry_mm;
    case ToolField::DWear:
      break;
  }
  return t.d_wear_mm;
}
inline double tool_field(const offsets::ToolOffset& t, ToolField f) {
  return tool_field(const_cast<offsets::ToolOffset&>(t), f);
}
/// Tool offset system variables (memory C): #(base + n) is `field` of offset n.
struct ToolVariables {
  int base;
  int count;
  ToolField field;
};
inline constexpr ToolVariables kToolVariables[] = {
    {2000, std::min(200, offsets::kMaxTools), ToolField::HWear},
    {2200, std::min(200, offsets::kMaxTools), ToolField::HGeometry},
    {10000, offsets::kMaxTools, ToolField::HWear},
    {11000, offsets::kMaxTools, ToolField::HGeometry},
    {12000, offsets::kMaxTools, ToolField::DWear},
    {13000, offsets::kMaxTools, ToolField::DGeometry},
};
// Extended common variables (30i option) and the wide G54.1 P1-P300 range.
inline constexpr int kExtendedFirst = 100000, kExtendedLast = 199999;
inline constexpr int kG541WideFirst = 14001, kG541WideLast = 19988;
inline constexpr int kG541NarrowSets = 48;  // #7001-#7960: G54.1 P1-P48 (both options)
inline const ToolVariables* tool_variable(int n) {
  for (const ToolVariables& t : kToolVariables)
    if (n > t.base && n <= t.base + t.count) return &t;
  return nullptr;
}

// The workpiece frame's programmable shifts (G52 local, G92 set). The work
// and external offsets are read from the store when an origin is needed.
struct WorkFrame {
  std::array<double, offsets::kMaxAxes> g52{}, g92{};
};

// One block, fully evaluated and checked; nothing applied yet.
struct BlockPlan {
  /// Planned by the short path (Controller::Impl::plain_block): only axis
  /// words, G00 / G01 and F, so no program-flow word to look for.
  bool plain = false;
  /// `modal`, `q` and `frame` equal the controller's modal state, machine
  /// position and work frame: commit() leaves them so (the controller writes
  /// those three nowhere else, the constructor aside), and prepare() then
  /// need not copy them. prepare() clears it, so a block that ends in an
  /// alarm leaves it false.
  bool state_current = false;
  ModalState modal;
  kin::Joints q;
  WorkFrame frame;
  int motion_count = 0;
  std::array<Motion, 2> motions;
  // deferred store writes (G10)
  struct WorkWrite {
    int index;
    int axis;
    double value;
  };
  std::array<WorkWrite, offsets::kMaxAxes> work_writes{};
  int work_write_count = 0;
  struct ToolWrite {
    int n;
    ToolField field;
    double value;
  };
  bool has_tool_write = false;
  ToolWrite tool_write{};
  bool end_program = false;  // M02 / M30
  bool m30 = false;
  double dwell_s = 0.0;
  bool skip_set = false;  // G31: skip position to store
  kin::Joints skip_work;  // in program coordinates (#5061-)
  // cutter compensation (cutter_comp.cpp): its next state and what it releases
  CutterCompState comp;
  CompOutput comp_out;
  /// A canned-cycle block: its motions are generated again from this at
  /// commit and streamed to the sink (cycles.cpp), so a cycle of any number
  /// of holes and pecks needs no storage.
  struct CycleRun {
    bool active = false;
    kin::Joints q_start;             // machine axes at the block start
    Eigen::Vector3d start{0, 0, 0};  // program (feature) point of the tip at the start
    Eigen::Vector3d hole{0, 0, 0};   // first hole (program point, plane axes used)
    Eigen::Vector3d step{0, 0, 0};   // G91: added for each further hole
    long holes = 0;                  // K
    long motions = 0;                // counted in prepare
    bool polar = false;              // G16 K repeats: hole k at polar_angle + k * polar_step (rad)
    double polar_radius = 0.0, polar_angle = 0.0, polar_step = 0.0;
  } cycle;
};

// ---- the Impl's state groups (values: a reset is an assignment) ----

/// Macro B variables the controller owns (common / persistent ones live in
/// the offsets store): locals per G65 level, the #3001 timer offset, #3901.
struct MacroState {
  std::vector<std::array<Value, 33>> locals;  // level 0 (main) .. max_macro_levels
  int level = 0;
  double timer_offset_ms = 0.0;
  double timer2_offset_h = 0.0;  // #3002
  long parts = 0;
  double single_block_control = 0.0, feed_hold_control = 0.0;  // #3003 / #3004 (no effect on a batch run)
  std::array<uint32_t, 4> output_signals{};                    // UO000-UO031, UO100-, UO200-, UO300- (#1100-#1135)
  std::unordered_map<int, Value> extended;                     // #100000-#199999 (set ones only)
};

struct Loop {
  int id;
  SourcePosition start;  // the WHILE line
  int64_t end_offset = -1;
};
struct Frame {
  std::unique_ptr<LineReader> reader;
  const std::string* file = nullptr;
  SourcePosition program_start;  // first line after the O line (or file start)
  long program_number = -1;
  long repeat = 1;         // remaining executions incl. the current one
  bool macro = false;      // G65: owns a local-variable level
  bool by_m_code = false;  // called by an M code (No. 6071-): that M code is ordinary inside
  bool by_g_code = false;  // called by a G code (No. 6050-): every G code is ordinary inside
  std::vector<Loop> loops;
};
// GOTO / M99 P targets, exact key: (file, program start, N)
struct SeqKey {
  const std::string* file;
  int64_t start;
  long n;
  bool operator==(const SeqKey&) const = default;
};
struct SeqHash {
  size_t operator()(const SeqKey& k) const {
    size_t h = std::hash<const void*>()(k.file);
    h ^= std::hash<int64_t>()(k.start) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    h ^= std::hash<long>()(k.n) + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    return h;
  }
};
// (calling file, -1, program number) -> where the call goes: found once per pair
struct Found {
  const std::string* file;
  SourcePosition pos;
};

/// Program flow: the call stack of open programs, interned file names, the
/// subprogram and sequence-number caches, the run guards.
struct FlowState {
  std::vector<Frame> frames;
  long loop_count = 0;
  // Interned file names: one stable string per distinct file for the whole
  // controller life (Motion::file points here); a call does not add one.
  std::deque<std::string> files;
  std::unordered_map<std::string, const std::string*> file_ids;
  // Open readers of finished calls, per interned file: the next call of a
  // program in that file reuses one (and its buffer) instead of opening it.
  std::unordered_map<const std::string*, std::vector<std::unique_ptr<LineReader>>> idle_readers;
  // file -> program number -> position after its O line
  std::unordered_map<const std::string*, std::unordered_map<long, SourcePosition>> program_index;
  std::unordered_map<SeqKey, SourcePosition, SeqHash> goto_cache;
  std::unordered_map<SeqKey, Found, SeqHash> call_cache;
  FileProgramLibrary file_library;
  ProgramLibrary* library = nullptr;  // attached; else file_library
  std::vector<int> warned_m_codes;    // unknown M codes already warned about (m_codes unknown: warning)
  long since_clock = 0;               // blocks since the clock was last read
  double run_start_s = 0.0;
};

/// The five-axis modes' beliefs (README "Programming modes").
struct FiveAxisState {
  ParameterAccess* params = nullptr;
  std::unique_ptr<DefaultParameters> default_params;
  // DPP / RTDFO belief: the nominal model with every table rotary line moved
  // through the active work offset point (one pivot, SCIENCE.md eq. 10).
  kin::MachineModel g54_model;
  kin::PoseCache g54_pose;  // of g54_model, rebuilt with it (Motion::belief_pose)
  Eigen::Vector3d g54_point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool used_g54_mode = false, used_p1970x_mode = false, warned_mismatch = false;
  // G68.2 P2 / P3 collect their points over several blocks
  std::array<Eigen::Vector3d, 4> tw_points{};
  int tw_points_seen = 0;
};

/// G31 and POPEN/DPRNT: the skip position in program coordinates (#5061-),
/// the skip signal source and the print device.
struct DeviceState {
  kin::Joints skip_work;
  SkipSensor* skip_sensor = nullptr;
  PrintDevice* printer = nullptr;
  bool print_open = false;
};

}  // namespace detail
using namespace detail;

// ------------------------------------------------------------------------
struct Controller::Impl {
  Impl(const kin::MachineModel& m, offsets::Store& s, Options o) : machine(m), store(s), options(std::move(o)) {}

  // ---- description: fixed for the controller's life ----
  const kin::MachineModel& machine;
  offsets::Store& store;
  const Options options;

  // ---- state, grouped in values ----
  ModalState modal;
  kin::Joints q_machine;  // machine axis positions (mm, rad)
  RunSummary summary;
  WorkFrame frame;       // G52 / G92; the work offsets are read from the store
  double time_s = 0.0;   // program time at programmed feeds (#3001, Motion::start_time_s)
  MacroState vars;       // Macro B locals, #3001 offset, #3901
  FlowState flow;        // call stack, loops, file ids, caches, run guards
  FiveAxisState five;    // beliefs of the five-axis modes
  DeviceState dev;       // G31 skip position and sensor, DPRNT device
  CutterCompState comp;  // G41 / G42: the held motion and the offset in force

  // ---- cutter compensation (cutter_comp.cpp), STEP 11 of prepare ----
  bool cutter_comp(BlockPlan& p);
  bool flush_cutter_comp(MotionSink& sink);  // end of the program: release what is held
  bool emit_comp(CompOutput& out, const Motion& m);
  bool release_prev(CutterCompState& s, CompOutput& out, const Eigen::Vector2d& end, int column,
                    const CompSettings& cs);
  bool release_perpendicular(CutterCompState& s, CompOutput& out, int column, const CompSettings& cs);
  bool comp_corner_arc(BlockPlan& p, CutterCompState& s, CompOutput& out, const CompSettings& cs, int column, int side,
                       double r);
  /// The block's compensation plane: the machine axes pa, pb, or in a tilted
  /// working plane the feature plane (comp_frame.cpp); alarms when it cannot be.
  bool comp_frame(const BlockPlan& p, int pa, int pb, int column, CompFrame& f);
  CompSuspend comp_suspend(const BlockPlan& p, int pa, int pb) const;  // comp_suspend.cpp
  void cycle_after_comp(BlockPlan& p, CutterCompState& s) const;
  bool cycle_first_position(const BlockPlan& p, kin::Joints& q) const;  // cycles.cpp
  double unscaled(const ModalState& m, int axis, double mm) const;      // cycles.cpp: Q, d under G51
  bool corner_arc_direction(const ModalState& m, int pa, int pb, Eigen::Vector2d& dir) const;

  // machine axis indices of X, Y, Z (-1 if absent) and of every letter
  int ax = -1, ay = -1, az = -1;
  std::array<int8_t, 26> axis_of_letter{};
  /// Per machine axis, from the description: the stroke check_limits()
  /// allows (the stored limits widened by 1e-9; -inf / +inf on a continuous
  /// axis) and whether it is rotary, set at construction.
  struct AxisTable {
    std::array<double, kin::kMaxAxes> lo{}, hi{};
    std::array<bool, kin::kMaxAxes> rotary{};
  } axis_table;
  /// What a word's letter is to plain_block() (plain.cpp), per letter A-Z:
  /// the index of the machine axis it addresses (is_axis_letter and on the
  /// machine), or one of these; set at construction.
  static constexpr int8_t kPlainG = -1, kPlainF = -2, kPlainOther = -3;
  std::array<int8_t, 26> plain_letter{};

  // ---- devices (devices.cpp) ----
  bool finish_skip(BlockPlan& p, int column);
  bool dprnt(const Block& b);

  // ---- a hybrid machine's kinematic transformation (modes/hybrid.cpp) ----
  /// The controller's model of a hybrid machine (Options::hybrid), or null.
  const kin::hybrid::HybridModel* hybrid() const { return options.hybrid.get(); }
  /// The tool pose (table frame; axis tip -> holder) at the axes q with a
  /// tool of length L: FK of the serial model `bel`, or on a hybrid machine
  /// the transformation's (q = its Cartesian X Y Z A C).
  kin::ToolPose tip_pose(const kin::MachineModel& bel, const kin::Joints& q, double L) const;
  /// Hybrid machine: the Cartesian axes q that put the tip of a tool of
  /// length L at `tip` (table = base frame), with the rotaries of q kept
  /// (axis_to_holder null) or solved for that tool axis (tip -> holder).
  /// PV0006 at `column` when the legs cannot reach it.
  bool hybrid_place(const Eigen::Vector3d& tip, double L, const Eigen::Vector3d* axis_to_holder, kin::Joints& q,
                    int column);
  /// The same without the alarm: the status of the placement (q unchanged unless Ok).
  kin::hybrid::HybridStatus place_hybrid(const Eigen::Vector3d& tip, double L, const Eigen::Vector3d* axis_to_holder,
                                         kin::Joints& q) const;
  /// Hybrid machine: samples the planned motion `mo` at 1 mm / 1 deg through
  /// the transformation's IK (PV0006 at the block for the first pose outside
  /// the legs' or the wrist's strokes, a passive joint's range, or without a
  /// closure) and fills its drive positions. No-op on a serial machine (one
  /// test inline: the serial path pays nothing more).
  bool check_workspace(Motion& mo, int column) { return !hybrid() || check_hybrid_workspace(mo, column); }
  bool check_hybrid_workspace(Motion& mo, int column);
  static constexpr double kWorkspaceStepMm = 1.0, kWorkspaceStepDeg = 1.0;

  // ---- five-axis modes (modes/*.cpp) ----
  const kin::MachineModel& p1970x() const { return five.params->p1970x_model(); }
  Eigen::Vector3d active_pivot(const ModalState& m) const {
    const offsets::AxisValues& w = store.work(m.work_index);
    const offsets::AxisValues& e = store.work(offsets::kExternal);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    if (ax >= 0) p.x() = w[static_cast<size_t>(ax)] + e[static_cast<size_t>(ax)];
    if (ay >= 0) p.y() = w[static_cast<size_t>(ay)] + e[static_cast<size_t>(ay)];
    if (az >= 0) p.z() = w[static_cast<size_t>(az)] + e[static_cast<size_t>(az)];
    return p;
  }
  // DPP / RTDFO (modes/dpp.cpp): the G54-pivot belief and the check that a
  // program mixing G54-pivot and P1970x modes sees one pivot.
  void refresh_g54_model(const ModalState& m);
  void note_dpp_motion(const BlockPlan& p, const kin::Joints& target, int column);
  void check_mode_mix(const ModalState& m, int column);
  /// The model the control computes with in the active mode (its traits'
  /// belief: the P1970x page for RTCP / TW, the G54-pivot model for DPP / RTDFO).
  const kin::MachineModel& belief(const ModalState& m) const {
    return kin::traits(programming_mode(m)).belief == kin::BeliefModel::P1970x ? p1970x() : five.g54_model;
  }
  /// The physical tool length (gauge line to tip) the controller assumes: the
  /// commanded tip is FK at this length, so it equals the programmed point
  /// for any sign of H.
  /// Largest rotary-axis travel of a motion (deg): feed time of TCP / G54.2 moves.
  double max_rotary_travel_deg(const Motion& mo) const {
    double deg = 0.0;
    for (int i = 0; i < mo.end.size(); ++i)
      if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
        deg = std::max(deg, std::abs(mo.end(i) - mo.start(i)) / kDeg);
    return deg;
  }
  double length_for(const ModalState& m) const {
    if (const five_axis::Tcp* t = std::get_if<five_axis::Tcp>(&m.five_axis)) return t->length_mm;
    return tool_offset(az, m) - reference_shift(m);
  }
  Eigen::Vector3d xyz(const kin::Joints& p) const {
    return Eigen::Vector3d(ax >= 0 ? p(ax) : 0.0, ay >= 0 ? p(ay) : 0.0, az >= 0 ? p(az) : 0.0);
  }
  bool has_table_rotaries() const {
    for (int i : machine.table_chain)
      if (machine.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) return true;
    return false;
  }
  // The mode interface (one overload per mode, chosen by std::visit in
  // STEP 10; no virtual call per block): plan a motion of group 01 from the
  // block's words in the mode's programming frame (modes/<mode>.cpp).
  struct ModeWords {
    const ResolvedWord* const* axis_word;
    const ResolvedWord *i, *j, *k, *r;
    int column;
  };
  bool plan_in_mode(BlockPlan& p, five_axis::Tcp& t, const ModeWords& w);
  bool plan_in_mode(BlockPlan& p, five_axis::TiltedPlane& tw, const ModeWords& w);
  bool plan_in_mode(BlockPlan& p, five_axis::FixtureOffset& f, const ModeWords& w);
  // The mode's start (decode.cpp STEP 6 / 8): a new value for ModalState.
  five_axis::Tcp start_tcp(const BlockPlan& p, int code, const ModalState& m) const;
  bool start_fixture(BlockPlan& p, int n);

  bool setup_tw(BlockPlan& p, int code, const ResolvedWord* const* axis_word, const ResolvedWord* const* by_letter,
                int column);
  bool plan_g53_1(BlockPlan& p, bool hold_tip, int column);
  bool plan_g53_1_hybrid(BlockPlan& p, five_axis::TiltedPlane& tw, bool hold_tip, int column);
  /// A tool-tip motion of a mode from p.q to `target` along `path`, its
  /// tip travel `tip_dist` (mm) giving the feed time (modes/five_axis.cpp).
  bool finish_tip_motion(BlockPlan& p, MotionKind kind, const kin::Joints& target, double tip_dist, Path path,
                         int column);
  /// The block's axis words in a tip mode: X Y Z move the programmed tip
  /// `prog` (G90 / G91), the other axes go to `target` (machine axes).
  /// True when a rotary axis word was given.
  bool tip_words(const BlockPlan& p, const ResolvedWord* const* axis_word, Eigen::Vector3d& prog,
                 kin::Joints& target) const;
  /// G54.2 Pn's fixture frame: the fixture point and its reference angles.
  path::FixtureOffset fixture_frame(const ModalState& m, int n) const;

  // Interned file names (and TAG names): one stable string per distinct name
  // for the whole controller life (Motion::file, Motion::tag point here); a
  // call does not add one.
  const std::string* intern(const std::string& path) {
    auto it = flow.file_ids.find(path);
    if (it != flow.file_ids.end()) return it->second;
    flow.files.push_back(path);
    return flow.file_ids.emplace(path, &flow.files.back()).first->second;
  }
  const std::string* current_file = nullptr;
  std::vector<ResolvedWord> words;  // reused per block
  bool feed_in_block = false;       // F written in the block being planned (G93)
  std::vector<Diagnostic>* diags = nullptr;
  /// The sink of the run_file() / execute() in progress: told (sync) before
  /// a belief model that passed motions refer to changes in place.
  MotionSink* run_sink = nullptr;
  void before_belief_change() {
    if (run_sink) run_sink->sync();
  }
  int current_line = 0;
  long current_n = -1;
  long current_o = -1;
  const std::string* current_tag = nullptr;  // interned, see Motion::tag
  int current_tag_line = 0;

  // ---- diagnostics ----
  bool alarm(int column, const char* code, std::string msg) {
    diags->push_back(Diagnostic{SourceLocation{current_file ? *current_file : std::string(), current_line, column},
                                std::move(msg), code, Severity::Error});
    return false;
  }
  /// A newcomer's first run (docs/dialect.md): after an overtravel with the
  /// work offset and H still zero, say so and point to --offsets; after an
  /// overtravel or an arc end point off the circle in a program that wrote
  /// lengths without a decimal point, point to No. 3401#0 (dialect.cpp).
  std::string newcomer_hint(bool overtravel) const;
  bool saw_plain_length = false;  // a literal axis / I J K / R word without '.' (not pocket mode)
  void warn(int column, std::string msg) {
    diags->push_back(Diagnostic{SourceLocation{current_file ? *current_file : std::string(), current_line, column},
                                std::move(msg), "", Severity::Warning});
  }

  // ---- units ----
  bool inch(const ModalState& m) const { return m.units == g::kG20; }
  double unit_mm(const ModalState& m) const { return inch(m) ? kInch : 1.0; }

  /// The point incremental words add to: the tip where it is, i.e. the
  /// program position under the tool offset in force before this block
  /// (a change of H / G43 / G44 / G49 then moves the gauge line by the
  /// change of offset, Fanuc's rule).
  kin::Joints incremental_base(const ModalState& m, const kin::Joints& q, const WorkFrame& f) const {
    if (m.length == modal.length && m.h == modal.h) return program_position(m, q, f);
    ModalState before = m;
    before.length = modal.length;
    before.h = modal.h;
    return program_position(before, q, f);
  }

  /// Length word -> mm with the decimal-point rule.
  double length_mm(const ResolvedWord& w, const ModalState& m) const {
    double v = w.value;
    if (!w.has_decimal && !options.pocket_calculator) v *= inch(m) ? options.increment_inch : options.increment_mm;
    return v * unit_mm(m);
  }
  double angle_rad(const ResolvedWord& w) const {
    double v = w.value;
    if (!w.has_decimal && !options.pocket_calculator) v *= options.increment_deg;
    return v * kDeg;
  }
  double axis_value(int axis, const ResolvedWord& w, const ModalState& m) const {
    return axis_table.rotary[static_cast<size_t>(axis)] ? angle_rad(w) : length_mm(w, m);
  }

  // ---- frames ----
  // Work-frame origin per axis: work offset + external + G52 + G92, read
  // from the store each time (a few additions; nothing to keep in sync).
  double origin(int axis, const ModalState& m, const WorkFrame& f) const {
    const size_t a = static_cast<size_t>(axis);
    return store.work(m.work_index)[a] + store.work(offsets::kExternal)[a] + f.g52[a] + f.g92[a];
  }
  kin::Joints origins(const ModalState& m, const WorkFrame& f) const {
    const offsets::AxisValues& w = store.work(m.work_index);
    const offsets::AxisValues& e = store.work(offsets::kExternal);
    kin::Joints o(machine.axis_count());
    for (int i = 0; i < o.size(); ++i) {
      const size_t a = static_cast<size_t>(i);
      o(i) = w[a] + e[a] + f.g52[a] + f.g92[a];
    }
    return o;
  }
  /// The signed length offset G43 (+H) / G44 (-H) adds to Z; 0 under G49.
  double tool_offset(int axis, const ModalState& m) const {
    if (axis != az || m.length == g::kG49 || m.h == 0) return 0.0;
    double l = store.tool(m.h).length_mm();
    return m.length == g::kG44 ? -l : l;
  }
  /// Under ToolLengthReference::Table the H value includes the distance of
  /// the reference surface: the part of it that is not tool (mm, along Z).
  double reference_shift(const ModalState& m) const {
    if (options.tool_length_reference != ToolLengthReference::Table || m.length == g::kG49 || m.h == 0) return 0.0;
    return options.tool_reference_z_mm;
  }
  /// Tool length from H for the TCP modes: H (+ No. 19666) less the reference part.
  double tcp_length(const ModalState& m) const {
    const double ref = options.tool_length_reference == ToolLengthReference::Table ? options.tool_reference_z_mm : 0.0;
    return store.tool(m.h).length_mm() - ref + five.params->value(19666);
  }
  // machine -> work (per axis, no rotation)
  double to_work(int axis, double q, const ModalState& m, const WorkFrame& f) const {
    return q - origin(axis, m, f) - tool_offset(axis, m);
  }
  /// Program (work) coordinates of every axis -> machine coordinates.
  kin::Joints to_machine(const kin::Joints& w, const ModalState& m, const WorkFrame& f) const {
    kin::Joints q = w + origins(m, f);
    if (az >= 0) q(az) += tool_offset(az, m);
    return q;
  }
  double to_machine(int axis, double w, const ModalState& m, const WorkFrame& f) const {
    return w + origin(axis, m, f) + tool_offset(axis, m);
  }
  /// The workpiece frame's origin in the table frame (mm), where the
  /// commanded tip is measured from.
  Eigen::Vector3d work_origin(const ModalState& m, const WorkFrame& f) const {
    const kin::Joints all = origins(m, f);
    Eigen::Vector3d o = xyz(all);
    if (az >= 0) o.z() += reference_shift(m);
    return o;
  }
  // ---- programmable transforms (mirror.cpp, scaling.cpp, polar.cpp) ----
  // Program frame -> work frame: mirror image (G51.1), scaling (G51), then
  // the G68 rotation [U: the order, docs/dialect.md]; and back.
  void mirror(const ModalState& m, kin::Joints& p) const;               // self-inverse
  void scale(const ModalState& m, kin::Joints& p, bool inverse) const;  // about the G51 centre
  // The tests inline, the transforms out of line: a program without them pays three tests.
  void program_to_work(const ModalState& m, kin::Joints& p) const {
    if (m.transforms.mirror_axes) mirror(m, p);
    if (m.transforms.scaling) scale(m, p, false);
    rotate(m, p, 1.0);
  }
  void work_to_program(const ModalState& m, kin::Joints& p) const {
    rotate(m, p, -1.0);
    if (m.transforms.scaling) scale(m, p, true);
    if (m.transforms.mirror_axes) mirror(m, p);
  }
  /// The factor the transforms put on a length along `axis` (mirror -1,
  /// scale), and whether they reverse arcs and G41 / G42 in the plane (pa, pb).
  double axis_factor(const ModalState& m, int axis) const;
  /// The machine axes (a, b) of the plane of group 02: G17 X Y, G18 Z X, G19 Y Z (-1: not on the machine).
  std::pair<int, int> plane_axes(const ModalState& m) const {
    return m.plane == g::kG17 ? std::pair{ax, ay} : m.plane == g::kG18 ? std::pair{az, ax} : std::pair{ay, az};
  }
  /// The same plane in a frame's own coordinates (0 X, 1 Y, 2 Z): a, b and the normal n.
  struct PlaneIndices {
    int a, b, n;
  };
  static PlaneIndices plane_indices(int plane) {
    return plane == g::kG17 ? PlaneIndices{0, 1, 2} : plane == g::kG18 ? PlaneIndices{2, 0, 1} : PlaneIndices{1, 2, 0};
  }
  /// Path length of a tool-tip arc (its mean radius times the sweep, with the rise).
  static double tip_arc_length(const path::TipArc& t) {
    return std::hypot(0.5 * (t.radius_start + t.radius_end) * std::abs(t.sweep), t.rise);
  }
  /// A five-axis mode cannot start while a transform is on (transforms.cpp).
  static const char* transform_clash(const ModalState& m) {
    const ProgramTransforms& t = m.transforms;
    return t.mirror_axes || t.scaling || t.polar
               ? "a five-axis mode cannot start while mirror image (G51.1), scaling (G51) or polar coordinates "
                 "(G16) are on; cancel them with G50.1 / G50 / G15 first"
               : nullptr;
  }
  bool plane_flipped(const ModalState& m, int pa, int pb) const {
    return (axis_factor(m, pa) < 0) != (axis_factor(m, pb) < 0);
  }
  // G68: program frame -> work frame in the rotation plane
  void rotate(const ModalState& m, kin::Joints& p, double sign) const {
    if (m.rotation != g::kG68) return;
    double a = p(m.rot_a) - m.rot_ca, b = p(m.rot_b) - m.rot_cb;
    double ca = std::cos(sign * m.rot_angle), sa = std::sin(sign * m.rot_angle);
    p(m.rot_a) = m.rot_ca + ca * a - sa * b;
    p(m.rot_b) = m.rot_cb + sa * a + ca * b;
  }
  kin::Joints program_position(const ModalState& m, const kin::Joints& q, const WorkFrame& f) const {
    kin::Joints p(q.size());
    const kin::Joints o = origins(m, f);
    for (int i = 0; i < q.size(); ++i) p(i) = q(i) - o(i);
    if (az >= 0) p(az) -= tool_offset(az, m);
    work_to_program(m, p);
    if (const Eigen::Vector3d* tip = five_axis::prog_tip(m.five_axis)) {
      if (ax >= 0) p(ax) = tip->x();
      if (ay >= 0) p(ay) = tip->y();
      if (az >= 0) p(az) = tip->z();
    }
    return p;
  }

  // ---- macro variables ----
  Value read_var(int n, int column, bool& ok);
  bool write_var(int n, Value v, int column);
  std::optional<Value> read_signal(int n) const;  // #1000-#1035, #1100-#1135
  bool write_signal(int n, Value v, int column);
  std::string extended_range_problem(int n) const;
  bool eval(const Block& b, int32_t node, Value& out);
  bool eval_index(const Block& b, int32_t node, int column, int& n) {
    Value v;
    if (!eval(b, node, v)) return false;
    double r = round_half_away(v.v);
    if (v.null || std::abs(r) > 1e8) return alarm(column, alarm::kVariableOutOfRange, "variable number out of range");
    n = static_cast<int>(r);
    return true;
  }

  // ---- block execution ----
  // prepare() in steps (decode.cpp): each says whether the block goes on.
  enum class Step { Next, Done, Alarm };
  static Step done(bool ok) { return ok ? Step::Done : Step::Alarm; }
  struct Decoded {
    const ResolvedWord* by_letter[26] = {};
    const ResolvedWord* axis_word[kin::kMaxAxes] = {};
    int group_code[24] = {};  // code x 10 per modal group, -1 = not in the block
    int group_col[24] = {};
    int g0 = -1, g0_col = 0;  // the group 00 code
    int m_codes[3] = {}, m_cols[3] = {};
    int m_count = 0;
    bool is_g65 = false;
    bool p_used = false;    // P belongs to G54.1 / M98 / M99
    bool any_axis = false;  // an axis word is left for motion
    const ResolvedWord* word(char letter) const { return by_letter[letter - 'A']; }
    /// A code of groups 22 (G50.1 / G51.1), 11 (G50 / G51) or 17 (G15 / G16) in the block (STEP 8b).
    bool any_transform_code() const { return group_code[22] >= 0 || group_code[11] >= 0 || group_code[17] >= 0; }
  };
  Decoded decoded;  // reused per block
  /// G-code macro call (No. 6050-6059): the program the block's G code calls
  /// (O9010-O9019) as G65 does, or -1; its G word (decode.cpp, flow.cpp).
  long g_call_program = -1;
  const ResolvedWord* g_call_word = nullptr;
  /// The codes of No. 6050-6059 (G) and No. 6080-6089 (M-code calls,
  /// m_code_calls.cpp: the same call by an M word; g_call_by_m says which
  /// word made it), read at the run start and after G10 L52; the one lookup
  /// `pivot check` uses too (macro_calls.hpp).
  MacroCallCodes call_codes;
  bool any_g_call = false, any_m_call = false;
  bool g_call_by_m = false;
  void refresh_g_calls();  // both tables (m_code_calls.cpp)
  long m_code_call(double m) const;
  long g_code_call(double g) const {
    if (!any_g_call || (!flow.frames.empty() && flow.frames.back().by_g_code)) return -1;  // ordinary inside
    return call_codes.g_program(g);
  }
  // The codes a mode refuses while it is on (STEP 5, modes/<mode>.cpp): what
  // is refused and the column of the first such code, or nullptr.
  const char* refused_code(const five_axis::Tcp& t, const Decoded& d, int& column) const;
  Step parameter_input(const Block& b, Decoded& d, BlockPlan& p);
  Step decode(const Block& b, Decoded& d, BlockPlan& p);
  /// prepare()'s short path (plain.cpp): Done when it planned the block,
  /// Alarm when planning raised one, Next (nothing changed) when the block
  /// needs the general steps. It reads the block's words itself (literals
  /// only), before resolve_words(), which it leaves to the general steps.
  Step plain_block(const Block& b, BlockPlan& p);
  Step modal_groups(const Block& b, Decoded& d, BlockPlan& p);
  Step check_mode_refusals(const Block& b, Decoded& d, BlockPlan& p);
  Step five_axis_modes(const Block& b, Decoded& d, BlockPlan& p);
  Step feed_spindle_tool_m(const Block& b, Decoded& d, BlockPlan& p);
  Step plane_definitions(const Block& b, Decoded& d, BlockPlan& p);
  Step group0(const Block& b, Decoded& d, BlockPlan& p);
  // STEP 8b: G50.1/G51.1, G50/G51, G15/G16; a block without them pays one test inline.
  Step transforms(const Block& b, Decoded& d, BlockPlan& p) {
    return d.any_transform_code() ? transform_codes(b, d, p) : Step::Next;
  }
  Step transform_codes(const Block& b, Decoded& d, BlockPlan& p);  // transforms.cpp
  Step mirror_codes(Decoded& d, BlockPlan& p);                     // mirror.cpp
  Step scaling_codes(Decoded& d, BlockPlan& p);                    // scaling.cpp
  Step polar_codes(Decoded& d, BlockPlan& p);                      // polar.cpp
  /// G16: the block's plane words as radius and angle (polar.cpp): rewrites
  /// prog's plane axes; `base` is the program position the block starts from.
  bool polar_point(const Decoded& d, BlockPlan& p, const kin::Joints& base, kin::Joints& prog) {
    return !p.modal.transforms.polar || polar_point_on(d, p, base, prog);  // G15: nothing to do
  }
  bool polar_point_on(const Decoded& d, BlockPlan& p, const kin::Joints& base, kin::Joints& prog);
  Step reference_return(Decoded& d, BlockPlan& p);  // G28 / G30 P2-P4 (reference.cpp)
  Step corner_arc(Decoded& d, BlockPlan& p);        // G39 (corner_arc.cpp)
  // ---- canned cycles (cycles.cpp) ----
  bool cycle_modal(const Decoded& d, ModalState& m);          // STEP 4: cancel, G80, M29, G28 check
  Step plan_cycle(const Block& b, Decoded& d, BlockPlan& p);  // STEP 10 in cycle mode
  void emit_cycle(const BlockPlan& p, MotionSink& sink);      // commit
  bool cycle_target(const BlockPlan& p, const Eigen::Vector3d& prog, kin::Joints& q, Eigen::Vector3d& tip) const;
  void make_cycle_motion(Motion& mo, const BlockPlan& p, MotionKind kind, const kin::Joints& from,
                         const kin::Joints& to, const Eigen::Vector3d& tip_from, const Eigen::Vector3d& tip_to,
                         double dist_mm, double dwell_s) const;
  template <class Emit>
  bool walk_cycle(const BlockPlan& p, int column, Emit&& emit);
  bool plan_block_motion(const Block& b, Decoded& d, BlockPlan& p);
  /// An integer word (no decimal point unless from an expression) in lo..hi.
  bool int_word(const ResolvedWord* w, const char* what, long lo, long hi, long& out) {
    if (w->has_decimal && !w->from_expr)
      return alarm(w->column, alarm::kIllegalDecimal, std::string(what) + " takes no decimal point");
    double r = round_half_away(w->value);
    if (r < lo || r > hi)
      return alarm(w->column, alarm::kIllegalOffsetNumber,
                   std::string(what) + std::to_string(static_cast<long>(r)) + " out of range " + std::to_string(lo) +
                       ".." + std::to_string(hi));
    out = static_cast<long>(r);
    return true;
  }
  bool g54_1_number(const ResolvedWord* pw, const char* what, long& pn);  // work_sets.cpp
  bool resolve_words(const Block& b);
  bool prepare(const Block& b, BlockPlan& plan);
  void commit(BlockPlan& plan, MotionSink& sink);
  bool plan_motion(BlockPlan& p, int kind, const kin::Joints& target, const ResolvedWord* i_w, const ResolvedWord* j_w,
                   const ResolvedWord* k_w, const ResolvedWord* r_w, int column);
  /// Soft limits at q; `where` (e.g. " (on the arc, at 90 deg)") follows the limit in the message.
  bool check_limits(const kin::Joints& q, int column, const std::string& where = {}) {
    return within_stroke(q) || stroke_alarm(q, column, where);
  }
  bool stroke_alarm(const kin::Joints& q, int column, const std::string& where);  // plan.cpp: the message
  /// Inside the stroke (what check_limits checks), without a message: lets a
  /// caller build its `where` only for the alarm.
  bool within_stroke(const kin::Joints& q) const {
    for (int i = 0; i < q.size(); ++i) {
      const auto a = static_cast<size_t>(i);
      if (q(i) > axis_table.hi[a] || q(i) < axis_table.lo[a]) return false;
    }
    return true;
  }
  bool check_arc_limits(const kin::Joints& target, int pa, int pb, double ca, double cb, double rs, double re,
                        double a0, double sweep, int column);
  /// Options::max_motions: alarm PV0014 when `more` motions would pass the
  /// limit (counted as they are executed, summary.motions).
  bool motion_guard(long more) {
    return options.max_motions <= 0 || summary.motions + more <= options.max_motions || motion_limit_alarm();
  }
  bool motion_limit_alarm();  // plan.cpp: out of line, so the test above inlines
  /// Soft limits along a tool-tip path (the paths other than Joint / Arc), plan.cpp.
  bool check_path_limits(const Motion& mo, int column);
  double rapid_time(const kin::Joints& a, const kin::Joints& b) const {
    double t = 0.0;
    for (int i = 0; i < a.size(); ++i)
      t = std::max(t, std::abs(b(i) - a(i)) / machine.axes[static_cast<size_t>(i)].rapid_per_s);
    return t;
  }
  void fill_motion(Motion& mo, MotionKind kind, const kin::Joints& from, const kin::Joints& to,
                   const BlockPlan& p) const {
    mo.kind = kind;
    mo.file = current_file;
    mo.line = current_line;
    mo.n_number = current_n;
    mo.tag = current_tag;
    mo.tag_line = current_tag_line;
    mo.start = from;
    mo.end = to;
    mo.feed_mm_per_min = 0;
    mo.tool_length_mm = length_for(p.modal);
    mo.physical_tool_length_mm = physical_length(p.modal, mo.tool_length_mm);
    mo.work_origin_mm = work_origin(p.modal, p.frame);
    mo.belief = &belief(p.modal);
    mo.belief_pose = mo.belief == &five.g54_model ? &five.g54_pose : nullptr;
    mo.path = path::Joint{};
    mo.hybrid = hybrid();
    mo.exact_stop_block = p.modal.exact_stop_block;
    mo.path_mode = p.modal.path_mode;
  }
  /// The length of the tool in the spindle (Motion::physical_tool_length_mm):
  /// the applied length, except under G44, where H is the tool's length but
  /// the control subtracts it.
  double physical_length(const ModalState& m, double applied) const {
    if (m.length != g::kG44 || m.h == 0 || az < 0) return applied;
    return store.tool(m.h).length_mm() - reference_shift(m);
  }

  // ---- program flow ----
  // Open readers of finished calls, per interned file: the next call of a
  // program in that file reuses one (and its buffer) instead of opening it.
  void release(Frame& f) {
    if (f.reader) flow.idle_readers[f.file].push_back(std::move(f.reader));
  }
  // file -> program number -> position after its O line
  // run guards
  bool check_clock(int column) {
    if (!options.clock || options.max_run_seconds <= 0 || ++flow.since_clock < 1024) return true;
    flow.since_clock = 0;
    const double t = options.clock() - flow.run_start_s;
    if (t > options.max_run_seconds)
      return alarm(column, alarm::kRunTimeLimit,
                   "run-time limit of " + std::to_string(options.max_run_seconds) +
                       " s reached (Options::max_run_seconds, pivot run --max-seconds)");
    return true;
  }

  bool open_frame(const std::string* file, long program, Frame& f, int column);
  bool find_program(long number, const std::string*& file, SourcePosition& pos);
  const std::unordered_map<long, SourcePosition>* index_file(const std::string* file);
  bool find_sequence(Frame& f, long n, SourcePosition& out);
  bool skip_to_end(Frame& f, int id, int column);
  bool count_loop(int column) {
    if (++flow.loop_count > options.max_loop_iterations)
      return alarm(column, alarm::kLoopLimit,
                   "loop-iteration limit of " + std::to_string(options.max_loop_iterations) +
                       " reached (Options::max_loop_iterations, pivot run --max-loops)");
    return true;
  }
  bool call(const Block& b, long program, long repeat, bool macro, int column);
  bool ret(long seq, int column);
  bool flow_goto(long n, int column);
};

}  // namespace pivot::interp

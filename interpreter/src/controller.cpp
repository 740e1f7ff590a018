// Modal state machine and program flow. The execution of one NC block is
// split in two: `prepare` evaluates and checks everything into a BlockPlan
// without touching state; `commit` applies the plan and emits its motion.
// An alarm in `prepare` therefore leaves the controller exactly as it was.

#include "pivot/interp/controller.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <limits>
#include <optional>

#include "pivot/interp/alarms.hpp"
#include "pivot/interp/twp.hpp"
#include "pivot/kinematics/kinematics.hpp"

namespace pivot::interp {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr double kInch = 25.4;

using offsets::MacroValue;

struct Value {
  double v = 0.0;
  bool null = false;
};

enum class Group : int8_t { None = -1, G00 = 0, G01 = 1, G02 = 2, G03 = 3, G05 = 5, G06 = 6,
                            G07 = 7, G08 = 8, G09 = 9, G10 = 10, G14 = 14, G15 = 15, G16 = 16 };

struct GInfo {
  int code10;
  int group;
  bool supported;
};

// Every G code pivot knows. Codes a real Fanuc M control has but pivot does
// not simulate are listed as unsupported so that the alarm can say so.
constexpr GInfo kGCodes[] = {
    {0, 1, true},    {10, 1, true},   {20, 1, true},   {30, 1, true},   {40, 0, true},
    {90, 0, true},   {100, 0, true},  {110, 0, true},  {170, 2, true},  {180, 2, true},
    {190, 2, true},  {200, 6, true},  {210, 6, true},  {280, 0, true},  {520, 0, true},
    {530, 0, true},  {650, 0, true},  {920, 0, true},  {900, 3, true},  {910, 3, true},
    {930, 5, true},  {940, 5, true},  {950, 5, true},  {400, 7, true},  {430, 8, true},
    {440, 8, true},  {490, 8, true},  {800, 9, true},  {980, 10, true}, {990, 10, true},
    {540, 14, true}, {550, 14, true}, {560, 14, true}, {570, 14, true}, {580, 14, true},
    {590, 14, true}, {541, 14, true}, {610, 15, true}, {620, 15, true}, {630, 15, true},
    {640, 15, true}, {680, 16, true}, {690, 16, true},
    {434, 8, true},  {435, 8, true},  {542, 23, true}, {682, 16, true}, {683, 16, true},
    {684, 16, true}, {531, 0, true},  {536, 0, true},
    // known Fanuc codes not simulated (yet)
    {50, 0, false},  {51, 0, false},  {71, 0, false},  {101, 0, false}, {121, 0, false},
    {130, 0, false}, {150, 0, false}, {160, 0, false}, {220, 0, false}, {230, 0, false},
    {270, 0, false}, {290, 0, false}, {300, 0, false}, {310, 0, true}, {330, 0, false},
    {410, 7, false}, {420, 7, false}, {431, 8, false},
    {450, 0, false}, {460, 0, false}, {470, 0, false}, {480, 0, false}, {500, 0, false},
    {510, 0, false}, {511, 0, false},
    {600, 0, false}, {660, 0, false}, {661, 0, false}, {670, 0, false}, {730, 9, false}, {740, 9, false}, {760, 9, false},
    {810, 9, false}, {820, 9, false}, {830, 9, false}, {840, 9, false}, {850, 9, false},
    {860, 9, false}, {870, 9, false}, {880, 9, false}, {890, 9, false},
};

const GInfo* find_g(int code10) {
  for (const GInfo& g : kGCodes)
    if (g.code10 == code10) return &g;
  return nullptr;
}

bool is_axis_letter(char c) {
  return c == 'X' || c == 'Y' || c == 'Z' || c == 'A' || c == 'B' || c == 'C' || c == 'U' ||
         c == 'V' || c == 'W';
}

// Letters a Fanuc M control accepts at all (anything else is PS0009).
bool is_known_letter(char c) {
  return c >= 'A' && c <= 'Z' && c != 'G' && c != 'N' && c != 'O';
}

double round_half_away(double v) { return v < 0 ? -std::floor(-v + 0.5) : std::floor(v + 0.5); }

struct ResolvedWord {
  char letter;
  double value;       // as written or evaluated; not unit-scaled
  bool has_decimal;   // literal with '.', or an expression (counts as decimal)
  bool from_expr;
  int column;
};

/// A word's value as the user wrote it ("1." or "1500"), for messages.
std::string written(const ResolvedWord& w) {
  char buf[40];
  std::snprintf(buf, sizeof buf, w.has_decimal ? "%.6g" : "%.0f", w.value);
  std::string s = buf;
  if (w.has_decimal && s.find('.') == std::string::npos && s.find('e') == std::string::npos) s += '.';
  return s;
}


// The workpiece frame's programmable shifts (G52 local, G92 set). The work
// and external offsets are read from the store when an origin is needed.
struct WorkFrame {
  std::array<double, offsets::kMaxAxes> g52{}, g92{};
};

// One block, fully evaluated and checked; nothing applied yet.
struct BlockPlan {
  ModalState modal;
  kin::Joints q;
  WorkFrame frame;
  int motion_count = 0;
  std::array<Motion, 2> motions;
  // deferred store writes (G10)
  struct WorkWrite { int index; int axis; double value; };
  std::array<WorkWrite, offsets::kMaxAxes> work_writes{};
  int work_write_count = 0;
  struct ToolWrite { int n; int which; double value; };  // which: 0 hg 1 hw 2 dg 3 dw
  bool has_tool_write = false;
  ToolWrite tool_write{};
  bool end_program = false;  // M02 / M30
  bool m30 = false;
  double dwell_s = 0.0;
  bool skip_set = false;     // G31: skip position to store
  kin::Joints skip_work;     // in program coordinates (#5061-)
};

}  // namespace

// ------------------------------------------------------------------------
struct Controller::Impl {
  Controller& c;
  explicit Impl(Controller& owner) : c(owner) {}

  // machine axis indices of X, Y, Z (-1 if absent) and of every letter
  int ax = -1, ay = -1, az = -1;
  std::array<int8_t, 26> axis_of_letter{};

  WorkFrame frame;
  double time_s = 0.0;
  double timer_offset_ms = 0.0;
  long parts = 0;
  long loop_count = 0;

  // macro locals: level 0 (main) .. max_macro_levels
  std::vector<std::array<Value, 33>> locals;
  int level = 0;

  // G31: the skip position in program coordinates (#5061-), the skip
  // signal source and the DPRNT device
  kin::Joints skip_work;
  SkipSensor* skip_sensor = nullptr;
  PrintDevice* printer = nullptr;
  bool print_open = false;
  bool finish_skip(BlockPlan& p, int column);
  bool dprnt(const Block& b);

  // ---- five-axis state (README "Programming modes") ----
  ParameterAccess* params = nullptr;
  std::unique_ptr<DefaultParameters> default_params;
  // DPP / RTDFO belief: the nominal model with every table rotary line moved
  // through the active work offset point (one pivot, SCIENCE.md eq. 10).
  kin::MachineModel g54_model;
  Eigen::Vector3d g54_point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool used_g54_mode = false, used_p1970x_mode = false, warned_mismatch = false;
  // G68.2 P2 / P3 collect their points over several blocks
  std::array<Eigen::Vector3d, 4> tw_points{};
  int tw_points_seen = 0;

  const kin::MachineModel& p1970x() const { return params->p1970x_model(); }
  Eigen::Vector3d active_pivot(const ModalState& m) const {
    const offsets::AxisValues& w = c.store_.work(m.work_index);
    const offsets::AxisValues& e = c.store_.work(offsets::kExternal);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    if (ax >= 0) p.x() = w[static_cast<size_t>(ax)] + e[static_cast<size_t>(ax)];
    if (ay >= 0) p.y() = w[static_cast<size_t>(ay)] + e[static_cast<size_t>(ay)];
    if (az >= 0) p.z() = w[static_cast<size_t>(az)] + e[static_cast<size_t>(az)];
    return p;
  }
  void refresh_g54_model(const ModalState& m) {
    Eigen::Vector3d p = active_pivot(m);
    if (p == g54_point) return;
    g54_point = p;
    g54_model = c.machine_;
    for (int i : g54_model.table_chain)
      if (g54_model.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
        g54_model.axes[static_cast<size_t>(i)].point = p;
  }
  const kin::MachineModel& belief(const ModalState& m) const {
    return (m.tcp || m.tw) ? p1970x() : g54_model;
  }
  /// The physical tool length (gauge line to tip) the controller assumes: the
  /// commanded tip is FK at this length, so it equals the programmed point
  /// for any sign of H.
  double length_for(const ModalState& m) const {
    return m.tcp ? m.tcp_length_mm : tool_offset(az, m) - reference_shift(m);
  }
  Eigen::Vector3d xyz(const kin::Joints& p) const {
    return Eigen::Vector3d(ax >= 0 ? p(ax) : 0.0, ay >= 0 ? p(ay) : 0.0, az >= 0 ? p(az) : 0.0);
  }
  bool has_table_rotaries() const {
    for (int i : c.machine_.table_chain)
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) return true;
    return false;
  }
  /// The single point the P1970x page implies both table rotary lines pass
  /// through (closest point of the first line to the second).
  Eigen::Vector3d p1970x_pivot() const {
    const kin::MachineModel& b = p1970x();
    std::array<int, 2> r{-1, -1};
    int n = 0;
    for (int i : b.table_chain)
      if (b.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary && n < 2) r[static_cast<size_t>(n++)] = i;
    if (n < 2) return n == 1 ? b.axes[static_cast<size_t>(r[0])].point : Eigen::Vector3d::Zero();
    const kin::Axis& a1 = b.axes[static_cast<size_t>(r[0])];
    const kin::Axis& a2 = b.axes[static_cast<size_t>(r[1])];
    Eigen::Vector3d d1 = a1.direction.normalized(), d2 = a2.direction.normalized(), w = a1.point - a2.point;
    double bb = d1.dot(d2), den = 1.0 - bb * bb;
    if (den < 1e-12) return a1.point;
    double t = (bb * d2.dot(w) - d1.dot(w)) / den;
    Eigen::Vector3d on1 = a1.point + t * d1;
    double s2 = d2.dot(on1 - a2.point);
    Eigen::Vector3d on2 = a2.point + s2 * d2;
    // the C line gives x/y, the B line the coordinate along C (SCIENCE.md eq. 10)
    return on2 + d2 * d2.dot(on1 - on2);
  }
  void check_mode_mix(const ModalState& m, int column) {
    if (warned_mismatch || !used_g54_mode || !used_p1970x_mode) return;
    warned_mismatch = true;
    Eigen::Vector3d d = active_pivot(m) - p1970x_pivot();
    if (d.norm() <= c.options_.pivot_mismatch_tol_mm) return;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "G54-pivot and P1970x modes on one machine, but the stored pivots differ: %s - P1970x = "
                  "(%.1f, %.1f, %.1f) um (tolerance %.1f um; pivot params check-pivots)",
                  offsets::Store::work_name(m.work_index).c_str(), d.x() * 1000, d.y() * 1000, d.z() * 1000,
                  c.options_.pivot_mismatch_tol_mm * 1000);
    warn(column, buf);
  }
  bool plan_tcp(BlockPlan& p, const ResolvedWord* const* axis_word, const ResolvedWord* iw,
                const ResolvedWord* jw, const ResolvedWord* kw, int column);
  bool plan_tw(BlockPlan& p, const ResolvedWord* const* axis_word, const ResolvedWord* iw,
               const ResolvedWord* jw, const ResolvedWord* kw, const ResolvedWord* rw, int column);
  bool plan_fixture(BlockPlan& p, const ResolvedWord* const* axis_word, int column);
  bool setup_tw(BlockPlan& p, int code, const ResolvedWord* const* axis_word, const ResolvedWord* const* by_letter,
                int column);
  bool plan_g53_1(BlockPlan& p, bool hold_tip, int column);
  bool finish_tip_motion(BlockPlan& p, MotionKind kind, const kin::Joints& target, const Eigen::Vector3d& tip_start,
                         const Eigen::Vector3d& tip_end, PathMode path, int column);

  // Interned file names: one stable string per distinct file for the whole
  // controller life (Motion::file points here); a call does not add one.
  std::deque<std::string> files;
  std::unordered_map<std::string, const std::string*> file_ids;
  const std::string* intern(const std::string& path) {
    auto it = file_ids.find(path);
    if (it != file_ids.end()) return it->second;
    files.push_back(path);
    return file_ids.emplace(path, &files.back()).first->second;
  }
  const std::string* current_file = nullptr;
  std::vector<ResolvedWord> words;  // reused per block
  bool feed_in_block = false;       // F written in the block being planned (G93)
  std::vector<Diagnostic>* diags = nullptr;
  int current_line = 0;
  long current_n = -1;
  long current_o = -1;

  // ---- diagnostics ----
  bool alarm(int column, const char* code, std::string msg) {
    diags->push_back(Diagnostic{SourceLocation{current_file ? *current_file : std::string(),
                                               current_line, column},
                                std::move(msg), code, Severity::Error});
    return false;
  }
  void warn(int column, std::string msg) {
    diags->push_back(Diagnostic{SourceLocation{current_file ? *current_file : std::string(),
                                               current_line, column},
                                std::move(msg), "", Severity::Warning});
  }

  // ---- units ----
  bool inch(const ModalState& m) const { return m.units == 200; }
  double unit_mm(const ModalState& m) const { return inch(m) ? kInch : 1.0; }

  /// The point incremental words add to: the tip where it is, i.e. the
  /// program position under the tool offset in force before this block
  /// (a change of H / G43 / G44 / G49 then moves the gauge line by the
  /// change of offset, Fanuc's rule).
  kin::Joints incremental_base(const ModalState& m, const kin::Joints& q, const WorkFrame& f) const {
    if (m.length == c.modal_.length && m.h == c.modal_.h) return program_position(m, q, f);
    ModalState before = m;
    before.length = c.modal_.length;
    before.h = c.modal_.h;
    return program_position(before, q, f);
  }

  /// Length word -> mm with the decimal-point rule.
  double length_mm(const ResolvedWord& w, const ModalState& m) const {
    double v = w.value;
    if (!w.has_decimal && !c.options_.pocket_calculator)
      v *= inch(m) ? c.options_.increment_inch : c.options_.increment_mm;
    return v * unit_mm(m);
  }
  double angle_rad(const ResolvedWord& w) const {
    double v = w.value;
    if (!w.has_decimal && !c.options_.pocket_calculator) v *= c.options_.increment_deg;
    return v * kDeg;
  }
  double axis_value(int axis, const ResolvedWord& w, const ModalState& m) const {
    return c.machine_.axes[static_cast<size_t>(axis)].type == kin::AxisType::Rotary
               ? angle_rad(w)
               : length_mm(w, m);
  }

  // ---- frames ----
  // Work-frame origin per axis: work offset + external + G52 + G92, read
  // from the store each time (a few additions; nothing to keep in sync).
  double origin(int axis, const ModalState& m, const WorkFrame& f) const {
    const size_t a = static_cast<size_t>(axis);
    return c.store_.work(m.work_index)[a] + c.store_.work(offsets::kExternal)[a] + f.g52[a] + f.g92[a];
  }
  kin::Joints origins(const ModalState& m, const WorkFrame& f) const {
    kin::Joints o(c.machine_.axis_count());
    for (int i = 0; i < o.size(); ++i) o(i) = origin(i, m, f);
    return o;
  }
  /// The signed length offset G43 (+H) / G44 (-H) adds to Z; 0 under G49.
  double tool_offset(int axis, const ModalState& m) const {
    if (axis != az || m.length == 490 || m.h == 0) return 0.0;
    double l = c.store_.tool(m.h).length_mm();
    return m.length == 440 ? -l : l;
  }
  /// Under ToolLengthReference::Table the H value includes the distance of
  /// the reference surface: the part of it that is not tool (mm, along Z).
  double reference_shift(const ModalState& m) const {
    if (c.options_.tool_length_reference != ToolLengthReference::Table || m.length == 490 || m.h == 0) return 0.0;
    return c.options_.tool_reference_z_mm;
  }
  /// Tool length from H for the TCP modes: H (+ No. 19666) less the reference part.
  double tcp_length(const ModalState& m) const {
    const double ref = c.options_.tool_length_reference == ToolLengthReference::Table
                           ? c.options_.tool_reference_z_mm : 0.0;
    return c.store_.tool(m.h).length_mm() - ref + params->value(19666);
  }
  // machine -> work (per axis, no rotation)
  double to_work(int axis, double q, const ModalState& m,
                 const WorkFrame& f) const {
    return q - origin(axis, m, f) - tool_offset(axis, m);
  }
  double to_machine(int axis, double w, const ModalState& m,
                    const WorkFrame& f) const {
    return w + origin(axis, m, f) + tool_offset(axis, m);
  }
  /// The workpiece frame's origin in the table frame (mm), where the
  /// commanded tip is measured from.
  Eigen::Vector3d work_origin(const ModalState& m, const WorkFrame& f) const {
    Eigen::Vector3d o = Eigen::Vector3d::Zero();
    if (ax >= 0) o.x() = origin(ax, m, f);
    if (ay >= 0) o.y() = origin(ay, m, f);
    if (az >= 0) o.z() = origin(az, m, f) + reference_shift(m);
    return o;
  }
  // G68: program frame -> work frame in the rotation plane
  void rotate(const ModalState& m, kin::Joints& p, double sign) const {
    if (m.rotation != 680) return;
    double a = p(m.rot_a) - m.rot_ca, b = p(m.rot_b) - m.rot_cb;
    double ca = std::cos(sign * m.rot_angle), sa = std::sin(sign * m.rot_angle);
    p(m.rot_a) = m.rot_ca + ca * a - sa * b;
    p(m.rot_b) = m.rot_cb + sa * a + ca * b;
  }
  kin::Joints program_position(const ModalState& m, const kin::Joints& q, const WorkFrame& f) const {
    kin::Joints p(q.size());
    for (int i = 0; i < q.size(); ++i) p(i) = to_work(i, q(i), m, f);
    rotate(m, p, -1.0);
    if (m.tcp || m.tw || m.fixture) {
      if (ax >= 0) p(ax) = m.prog_tip.x();
      if (ay >= 0) p(ay) = m.prog_tip.y();
      if (az >= 0) p(az) = m.prog_tip.z();
    }
    return p;
  }

  // ---- macro variables ----
  Value read_var(int n, int column, bool& ok);
  bool write_var(int n, Value v, int column);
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
  bool resolve_words(const Block& b);
  bool prepare(const Block& b, BlockPlan& plan);
  void commit(BlockPlan& plan, MotionSink& sink);
  bool plan_motion(BlockPlan& p, int kind, const kin::Joints& target, const ResolvedWord* i_w,
                   const ResolvedWord* j_w, const ResolvedWord* k_w, const ResolvedWord* r_w,
                   int column);
  bool check_limits(const kin::Joints& q, int column);
  double rapid_time(const kin::Joints& a, const kin::Joints& b) const {
    double t = 0.0;
    for (int i = 0; i < a.size(); ++i)
      t = std::max(t, std::abs(b(i) - a(i)) / c.machine_.axes[static_cast<size_t>(i)].rapid_per_s);
    return t;
  }
  void fill_motion(Motion& mo, MotionKind kind, const kin::Joints& from, const kin::Joints& to,
                   const BlockPlan& p) const {
    mo.kind = kind;
    mo.file = current_file;
    mo.line = current_line;
    mo.n_number = current_n;
    mo.start = from;
    mo.end = to;
    mo.plane_a = mo.plane_b = -1;
    mo.sweep = 0;
    mo.feed_mm_per_min = 0;
    mo.tool_length_mm = length_for(p.modal);
    mo.work_origin_mm = work_origin(p.modal, p.frame);
    mo.belief = &belief(p.modal);
    mo.path = PathMode::Joint;
  }

  // ---- program flow ----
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
    long repeat = 1;               // remaining executions incl. the current one
    bool macro = false;            // G65: owns a local-variable level
    std::vector<Loop> loops;
  };
  std::vector<Frame> frames;
  // Open readers of finished calls, per interned file: the next call of a
  // program in that file reuses one (and its buffer) instead of opening it.
  std::unordered_map<const std::string*, std::vector<std::unique_ptr<LineReader>>> idle_readers;
  void release(Frame& f) {
    if (f.reader) idle_readers[f.file].push_back(std::move(f.reader));
  }
  // file -> program number -> position after its O line
  std::unordered_map<const std::string*, std::unordered_map<long, SourcePosition>> program_index;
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
  std::unordered_map<SeqKey, SourcePosition, SeqHash> goto_cache;
  // (calling file, -1, program number) -> where the call goes: found once per pair
  struct Found { const std::string* file; SourcePosition pos; };
  std::unordered_map<SeqKey, Found, SeqHash> call_cache;
  FileProgramLibrary file_library;
  ProgramLibrary* library = nullptr;  // attached; else file_library
  // run guards
  long since_clock = 0;
  double run_start_s = 0.0;
  bool check_clock(int column) {
    if (!c.options_.clock || c.options_.max_run_seconds <= 0 || ++since_clock < 1024) return true;
    since_clock = 0;
    const double t = c.options_.clock() - run_start_s;
    if (t > c.options_.max_run_seconds)
      return alarm(column, alarm::kRunTimeLimit,
                   "run-time limit of " + std::to_string(c.options_.max_run_seconds) +
                       " s reached (Options::max_run_seconds, pivot run --max-seconds)");
    return true;
  }

  bool open_frame(const std::string* file, long program, Frame& f, int column);
  bool find_program(long number, const std::string*& file, SourcePosition& pos);
  const std::unordered_map<long, SourcePosition>* index_file(const std::string* file);
  bool find_sequence(Frame& f, long n, SourcePosition& out);
  bool skip_to_end(Frame& f, int id, int column);
  bool count_loop(int column) {
    if (++loop_count > c.options_.max_loop_iterations)
      return alarm(column, alarm::kLoopLimit,
                   "loop-iteration limit of " + std::to_string(c.options_.max_loop_iterations) +
                       " reached (Options::max_loop_iterations, pivot run --max-loops)");
    return true;
  }
  bool call(const Block& b, long program, long repeat, bool macro, int column);
  bool ret(long seq, int column);
  bool flow_goto(long n, int column);
};

// ------------------------------------------------------------------------
// Macro variables

Value Controller::Impl::read_var(int n, int column, bool& ok) {
  ok = true;
  const ModalState& m = c.modal_;
  auto axis_var = [&](int base, auto&& f) -> std::optional<Value> {
    if (n > base && n <= base + c.machine_.axis_count()) return Value{f(n - base - 1), false};
    return std::nullopt;
  };
  auto in_units = [&](int axis, double v) {
    return c.machine_.axes[static_cast<size_t>(axis)].type == kin::AxisType::Rotary ? v / kDeg
                                                                                   : v / unit_mm(m);
  };
  if (n == 0) return Value{0, true};
  if (n >= 1 && n <= 33) return locals[static_cast<size_t>(level)][static_cast<size_t>(n - 1)];
  if ((n >= offsets::kCommonFirst && n <= offsets::kCommonLast) ||
      (n >= offsets::kPersistFirst && n <= offsets::kPersistLast)) {
    MacroValue mv = c.store_.common(n);
    return Value{mv.value, mv.null};
  }
  auto tool_var = [&](int base, int which) -> std::optional<Value> {
    if (n > base && n <= base + offsets::kMaxTools) {
      const offsets::ToolOffset& t = c.store_.tool(n - base);
      double v = which == 0 ? t.h_wear_mm : which == 1 ? t.h_geometry_mm : which == 2 ? t.d_wear_mm : t.d_geometry_mm;
      return Value{v / unit_mm(m), false};
    }
    return std::nullopt;
  };
  if (n > 2000 && n <= 2200) return *tool_var(2000, 0);
  if (n > 2200 && n <= 2400) return *tool_var(2200, 1);
  for (int k = 0; k < 4; ++k)
    if (auto v = tool_var(10000 + 1000 * k, k)) return *v;
  if (n == 3000) return Value{0, true};
  if (n == 3001) return Value{time_s * 1000.0 + timer_offset_ms, false};
  if (n == 3002) return Value{time_s / 3600.0, false};
  if (n == 3901) return Value{static_cast<double>(parts), false};
  if (n > 4000 && n <= 4030) {
    int g = n - 4000;
    int code = -1;
    switch (g) {
      case 1: code = m.motion; break;
      case 2: code = m.plane; break;
      case 3: code = m.distance; break;
      case 5: code = m.feed_mode; break;
      case 6: code = m.units; break;
      case 7: code = m.cutter; break;
      case 8: code = m.length; break;
      case 9: code = m.canned; break;
      case 10: code = m.retract; break;
      case 14: code = m.work; break;
      case 15: code = m.path_mode; break;
      case 16: code = m.rotation; break;
      default: break;
    }
    if (code < 0) return Value{0, true};
    return Value{code / 10.0, false};
  }
  switch (n) {
    case 4107: return Value{static_cast<double>(m.d), false};
    case 4109: return Value{inch(m) && m.feed_mode == 940 ? m.feed / kInch : m.feed, false};
    case 4111: return Value{static_cast<double>(m.h), false};
    case 4113: return m.last_m < 0 ? Value{0, true} : Value{static_cast<double>(m.last_m), false};
    case 4114: return current_n < 0 ? Value{0, true} : Value{static_cast<double>(current_n), false};
    case 4115: return current_o < 0 ? Value{0, true} : Value{static_cast<double>(current_o), false};
    case 4119: return Value{m.spindle_rpm, false};
    case 4120: return Value{static_cast<double>(m.tool_selected), false};
    case 4130:
      return Value{m.work == 541 ? static_cast<double>(m.work_index - offsets::kG541First + 1) : 0.0, false};
    default: break;
  }
  kin::Joints wp = program_position(m, c.q_, frame);
  if (auto v = axis_var(5000, [&](int a) { return in_units(a, wp(a)); })) return *v;
  if (auto v = axis_var(5020, [&](int a) { return in_units(a, c.q_(a)); })) return *v;
  if (auto v = axis_var(5040, [&](int a) { return in_units(a, wp(a)); })) return *v;
  if (auto v = axis_var(5060, [&](int a) { return in_units(a, skip_work(a)); })) return *v;
  if (auto v = axis_var(5080, [&](int a) { return in_units(a, tool_offset(a, m)); })) return *v;
  if (auto v = axis_var(5100, [&](int) { return 0.0; })) return *v;
  auto work_var = [&](int first, int index0, int count) -> std::optional<Value> {
    if (n < first || n >= first + 20 * count) return std::nullopt;
    int k = (n - first) / 20, a = (n - first) % 20;
    if (a >= c.machine_.axis_count()) return std::nullopt;
    return Value{in_units(a, c.store_.work(index0 + k)[static_cast<size_t>(a)]), false};
  };
  if (auto v = work_var(5201, offsets::kExternal, 7)) return *v;
  if (auto v = work_var(7001, offsets::kG541First, offsets::kG541Count)) return *v;
  ok = alarm(column, alarm::kVariableOutOfRange, "variable #" + std::to_string(n) + " does not exist");
  return Value{0, true};
}

bool Controller::Impl::write_var(int n, Value v, int column) {
  const ModalState& m = c.modal_;
  if (n == 0) return alarm(column, alarm::kWriteProtected, "variable #0 is always null and cannot be assigned");
  if (n >= 1 && n <= 33) {
    locals[static_cast<size_t>(level)][static_cast<size_t>(n - 1)] = v;
    return true;
  }
  if ((n >= offsets::kCommonFirst && n <= offsets::kCommonLast) ||
      (n >= offsets::kPersistFirst && n <= offsets::kPersistLast)) {
    c.store_.set_common(n, MacroValue{v.v, v.null});
    return true;
  }
  double mm = (v.null ? 0.0 : v.v) * unit_mm(m);
  auto tool_write = [&](int base, int which) {
    if (n <= base || n > base + offsets::kMaxTools) return false;
    offsets::ToolOffset& t = c.store_.tool(n - base);
    (which == 0 ? t.h_wear_mm : which == 1 ? t.h_geometry_mm : which == 2 ? t.d_wear_mm : t.d_geometry_mm) = mm;
    return true;
  };
  if (n > 2000 && n <= 2200) return tool_write(2000, 0);
  if (n > 2200 && n <= 2400) return tool_write(2200, 1);
  for (int k = 0; k < 4; ++k)
    if (tool_write(10000 + 1000 * k, k)) return true;
  if (n == 3001) {
    timer_offset_ms = (v.null ? 0.0 : v.v) - time_s * 1000.0;
    return true;
  }
  if (n == 3901) {
    parts = static_cast<long>(v.v);
    return true;
  }
  auto work_write = [&](int first, int index0, int count) -> int {
    if (n < first || n >= first + 20 * count) return 0;
    int k = (n - first) / 20, a = (n - first) % 20;
    if (a >= c.machine_.axis_count()) return 0;
    double val = v.null ? 0.0 : v.v;
    val = c.machine_.axes[static_cast<size_t>(a)].type == kin::AxisType::Rotary ? val * kDeg : val * unit_mm(m);
    c.store_.set_work(index0 + k, a, val);
    return 1;
  };
  if (work_write(5201, offsets::kExternal, 7) || work_write(7001, offsets::kG541First, offsets::kG541Count))
    return true;
  bool read_only = (n > 3001 && n < 3100) || (n > 4000 && n < 5200);
  if (read_only)
    return alarm(column, alarm::kWriteProtected, "variable #" + std::to_string(n) + " is read-only");
  return alarm(column, alarm::kVariableOutOfRange, "variable #" + std::to_string(n) + " does not exist");
}

bool Controller::Impl::eval(const Block& b, int32_t idx, Value& out) {
  const ExprNode& nd = b.nodes[static_cast<size_t>(idx)];
  Value x, y;
  auto arg = [&](int32_t i, Value& v) { return eval(b, i, v); };
  switch (nd.op) {
    case Op::Number: out = Value{nd.number, false}; return true;
    case Op::Var: {
      int n = 0;
      if (!eval_index(b, nd.a, nd.column, n)) return false;
      bool ok = true;
      out = read_var(n, nd.column, ok);
      return ok;
    }
    case Op::Neg:
      if (!arg(nd.a, x)) return false;
      out = Value{-x.v, false};
      if (x.null) out = Value{0, false};
      return true;
    default: break;
  }
  if (!arg(nd.a, x)) return false;
  bool binary = nd.b >= 0;
  if (binary && !arg(nd.b, y)) return false;
  double a = x.null ? 0.0 : x.v, bb = y.null ? 0.0 : y.v;
  auto domain = [&](const char* what) {
    return alarm(nd.column, alarm::kArgumentOutOfRange, std::string("argument out of range for ") + what);
  };
  auto ival = [](double v) { return static_cast<long long>(std::llround(v)); };
  double r = 0.0;
  switch (nd.op) {
    case Op::Add: r = a + bb; break;
    case Op::Sub: r = a - bb; break;
    case Op::Mul: r = a * bb; break;
    case Op::Div:
      if (bb == 0.0) return alarm(nd.column, alarm::kDivideByZero, "division by zero");
      r = a / bb;
      break;
    case Op::Mod:
      if (bb == 0.0) return alarm(nd.column, alarm::kDivideByZero, "MOD by zero");
      r = std::fmod(a, bb);
      break;
    case Op::And: r = static_cast<double>(ival(a) & ival(bb)); break;
    case Op::Or: r = static_cast<double>(ival(a) | ival(bb)); break;
    case Op::Xor: r = static_cast<double>(ival(a) ^ ival(bb)); break;
    case Op::Eq: r = (x.null || y.null) ? (x.null == y.null) : (a == bb); break;
    case Op::Ne: r = (x.null || y.null) ? (x.null != y.null) : (a != bb); break;
    case Op::Gt: r = a > bb; break;
    case Op::Ge: r = a >= bb; break;
    case Op::Lt: r = a < bb; break;
    case Op::Le: r = a <= bb; break;
    case Op::Sin: r = std::sin(a * kDeg); break;
    case Op::Cos: r = std::cos(a * kDeg); break;
    case Op::Tan:
      if (std::abs(std::cos(a * kDeg)) < 1e-15) return domain("TAN");
      r = std::tan(a * kDeg);
      break;
    case Op::Asin:
      if (a < -1.0 || a > 1.0) return domain("ASIN (|x| > 1)");
      r = std::asin(a) / kDeg;
      if (!c.options_.nat && r < 0) r += 360.0;
      break;
    case Op::Acos:
      if (a < -1.0 || a > 1.0) return domain("ACOS (|x| > 1)");
      r = std::acos(a) / kDeg;
      break;
    case Op::Atan:
    case Op::Atan2: {
      double yy = a, xx = nd.op == Op::Atan2 ? bb : 1.0;
      if (nd.op == Op::Atan2 && yy == 0.0 && xx == 0.0) return domain("ATAN[0]/[0]");
      r = std::atan2(yy, xx) / kDeg;
      if (!c.options_.nat && r < 0) r += 360.0;
      break;
    }
    case Op::Sqrt:
      if (a < 0) return domain("SQRT (negative)");
      r = std::sqrt(a);
      break;
    case Op::Abs: r = std::abs(a); break;
    case Op::Round: r = round_half_away(a); break;
    case Op::Fix: r = a < 0 ? -std::floor(-a) : std::floor(a); break;
    case Op::Fup: r = a < 0 ? -std::ceil(-a) : std::ceil(a); break;
    case Op::Ln:
      if (a <= 0) return domain("LN (x <= 0)");
      r = std::log(a);
      break;
    case Op::Exp: r = std::exp(a); break;
    case Op::Pow:
      if (a < 0 && bb != std::floor(bb)) return domain("POW (negative base with a non-integer exponent)");
      if (a == 0 && bb < 0) return alarm(nd.column, alarm::kDivideByZero, "POW[0, negative] divides by zero");
      r = std::pow(a, bb);
      break;
    case Op::Bin: {  // BCD -> binary
      long long v = ival(a), out_v = 0, mul = 1;
      while (v > 0) { out_v += (v & 0xF) * mul; mul *= 10; v >>= 4; }
      r = static_cast<double>(out_v);
      break;
    }
    case Op::Bcd: {  // binary -> BCD
      long long v = ival(a), out_v = 0;
      int shift = 0;
      while (v > 0) { out_v |= (v % 10) << shift; shift += 4; v /= 10; }
      r = static_cast<double>(out_v);
      break;
    }
    default: return alarm(nd.column, alarm::kIllegalExpression, "bad expression");
  }
  if (!std::isfinite(r)) return alarm(nd.column, alarm::kOverflow, "calculated value overflows");
  out = Value{r, false};
  return true;
}

// ------------------------------------------------------------------------
// Block preparation

bool Controller::Impl::resolve_words(const Block& b) {
  words.clear();
  for (const Word& w : b.words) {
    if (w.expr < 0) {
      words.push_back(ResolvedWord{w.letter, w.literal, w.has_decimal, false, w.column});
      continue;
    }
    Value v;
    if (!eval(b, w.expr, v)) return false;
    if (v.null) continue;  // a word whose value is null is dropped (Fanuc)
    words.push_back(ResolvedWord{w.letter, v.v, true, true, w.column});
  }
  return true;
}

bool Controller::Impl::check_limits(const kin::Joints& q, int column) {
  for (int i = 0; i < q.size(); ++i) {
    const kin::Axis& a = c.machine_.axes[static_cast<size_t>(i)];
    if (a.continuous) continue;
    bool rot = a.type == kin::AxisType::Rotary;
    double s = rot ? 1.0 / kDeg : 1.0;
    const char* unit = rot ? " deg" : " mm";
    if (q(i) > a.max + 1e-9)
      return alarm(column, alarm::kOvertravelPlus,
                   "+ overtravel: " + a.name + " " + std::to_string(q(i) * s) + unit + " beyond limit " +
                       std::to_string(a.max * s) + unit);
    if (q(i) < a.min - 1e-9)
      return alarm(column, alarm::kOvertravelMinus,
                   "- overtravel: " + a.name + " " + std::to_string(q(i) * s) + unit + " beyond limit " +
                       std::to_string(a.min * s) + unit);
  }
  return true;
}

bool Controller::Impl::plan_motion(BlockPlan& p, int kind, const kin::Joints& target,
                                   const ResolvedWord* i_w, const ResolvedWord* j_w,
                                   const ResolvedWord* k_w, const ResolvedWord* r_w, int column) {
  if (!check_limits(target, column)) return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count)];
  const kin::Joints from = p.q;
  // a DPP five-axis move: the linear axes position the tool with the table
  // turned, so the G54 pivot is in use (a rotary-only indexing move is not);
  // checked only until the first one is seen
  auto linear_moves = [&] {
    for (int i = 0; i < c.machine_.axis_count(); ++i)
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Linear && std::abs(target(i) - from(i)) > 1e-9)
        return true;
    return false;
  };
  if (!used_g54_mode && !p.modal.tw && !p.modal.tcp && has_table_rotaries() && linear_moves())
    for (int i : c.machine_.table_chain)
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary && std::abs(target(i)) > 1e-12) {
        used_g54_mode = true;  // a DPP five-axis move: the G54 pivot is in use
        check_mode_mix(p.modal, column);
        break;
      }
  MotionKind mk = kind == 0 ? MotionKind::Rapid : kind == 10 ? MotionKind::Linear
                 : kind == 20 ? MotionKind::ArcCw : MotionKind::ArcCcw;
  fill_motion(mo, mk, from, target, p);
  double lin2 = 0, rot2 = 0;
  if (mk == MotionKind::ArcCw || mk == MotionKind::ArcCcw) {
    int pa = p.modal.plane == 170 ? ax : p.modal.plane == 180 ? az : ay;
    int pb = p.modal.plane == 170 ? ay : p.modal.plane == 180 ? ax : az;
    if (pa < 0 || pb < 0)
      return alarm(column, alarm::kIllegalPlaneAxis, "the selected plane's axes are not on this machine");
    double sa = from(pa), sb = from(pb), ea = target(pa), eb = target(pb);
    double ca, cb;
    if (r_w) {
      double r = length_mm(*r_w, p.modal);
      double dx = ea - sa, dy = eb - sb, d = std::hypot(dx, dy);
      if (d < 1e-12) return true;  // R arc to its own start point: no motion (Fanuc)
      double h2 = r * r - 0.25 * d * d;
      if (h2 < -c.options_.arc_tolerance_mm * std::abs(r))
        return alarm(r_w->column, alarm::kArcRadiusTolerance,
                     "R" + written(*r_w) + " (" + std::to_string(std::abs(r)) +
                         " mm) is smaller than half the chord (" + std::to_string(d / 2) + " mm)");
      double h = std::sqrt(std::max(0.0, h2));
      bool ccw = mk == MotionKind::ArcCcw;
      double side = (ccw ? 1.0 : -1.0) * (r < 0 ? -1.0 : 1.0);
      ca = 0.5 * (sa + ea) + side * h * (-dy / d);
      cb = 0.5 * (sb + eb) + side * h * (dx / d);
    } else {
      auto off = [&](int axis) -> double {
        const ResolvedWord* w = axis == ax ? i_w : axis == ay ? j_w : k_w;
        return w ? length_mm(*w, p.modal) : 0.0;
      };
      auto present = [&](int axis) {
        return (axis == ax ? i_w : axis == ay ? j_w : k_w) != nullptr;
      };
      if (!present(pa) && !present(pb)) {
        static constexpr const char* kPlane[] = {"G17", "G18", "G19"};
        static constexpr const char* kLetters[] = {"I/J", "I/K", "J/K"};
        static constexpr const char* kName[] = {"XY", "ZX", "YZ"};
        int k = p.modal.plane == 170 ? 0 : p.modal.plane == 180 ? 1 : 2;
        const ResolvedWord* stray = i_w ? i_w : j_w ? j_w : k_w;
        return alarm(stray ? stray->column : column, alarm::kNoCircleRadius,
                     std::string("G02/G03 in ") + kPlane[k] + " needs " + kLetters[k] + " or R; " +
                         (stray ? std::string(1, stray->letter) + " is not in the " + kName[k] + " plane"
                                : std::string("none given")));
      }
      double oa = off(pa), ob = off(pb);
      if (p.modal.rotation == 680) {  // offsets are in the rotated program frame
        double cr = std::cos(p.modal.rot_angle), sr = std::sin(p.modal.rot_angle);
        double ra = cr * oa - sr * ob, rb = sr * oa + cr * ob;
        oa = ra;
        ob = rb;
      }
      ca = sa + oa;
      cb = sb + ob;
    }
    double rs = std::hypot(sa - ca, sb - cb), re = std::hypot(ea - ca, eb - cb);
    if (std::abs(rs - re) > c.options_.arc_tolerance_mm)
      return alarm(column, alarm::kArcRadiusTolerance,
                   "arc end point is not on the circle: start radius " + std::to_string(rs) +
                       " mm, end radius " + std::to_string(re) + " mm (tolerance " +
                       std::to_string(c.options_.arc_tolerance_mm) + " mm, No. 3410)");
    if (rs < 1e-9) return alarm(column, alarm::kArcRadiusTolerance, "arc radius is zero");
    double a0 = std::atan2(sb - cb, sa - ca), a1 = std::atan2(eb - cb, ea - ca);
    double sweep = a1 - a0;
    bool same = std::hypot(ea - sa, eb - sb) < 1e-9;
    if (mk == MotionKind::ArcCcw) {
      while (sweep <= 1e-12) sweep += 2 * kPi;
      if (same) sweep = 2 * kPi;
    } else {
      while (sweep >= -1e-12) sweep -= 2 * kPi;
      if (same) sweep = -2 * kPi;
    }
    mo.plane_a = pa;
    mo.plane_b = pb;
    mo.center_a = ca;
    mo.center_b = cb;
    mo.radius_start = rs;
    mo.radius_end = re;
    mo.start_angle = a0;
    mo.sweep = sweep;
    double arc = 0.5 * (rs + re) * std::abs(sweep);
    lin2 = arc * arc;
    for (int i = 0; i < target.size(); ++i) {
      if (i == pa || i == pb) continue;
      double d = target(i) - from(i);
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) rot2 += (d / kDeg) * (d / kDeg);
      else lin2 += d * d;
    }
  } else {
    for (int i = 0; i < target.size(); ++i) {
      double d = target(i) - from(i);
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) rot2 += (d / kDeg) * (d / kDeg);
      else lin2 += d * d;
    }
  }
  if (mk == MotionKind::Rapid) {
    mo.duration_s = rapid_time(from, target);
  } else {
    // Fanuc composite feed: rotary degrees count like millimetres (G94).
    double dist = std::sqrt(lin2 + rot2);
    double f = p.modal.feed;
    if (p.modal.feed_mode == 930) {
      if (f <= 0 || !feed_in_block) return alarm(column, alarm::kNoFeedrate, "G93 inverse-time feed needs F in every motion block");
      mo.duration_s = 60.0 / f;
      mo.feed_mm_per_min = dist * f;
    } else {
      double mm_min = p.modal.feed_mode == 950 ? f * p.modal.spindle_rpm : f;
      if (mm_min <= 0)
        return alarm(column, alarm::kNoFeedrate,
                     p.modal.feed_mode == 950 ? "G95 feed per revolution needs F and S > 0"
                                              : "cutting feed is zero: program F before G01/G02/G03");
      mo.feed_mm_per_min = mm_min;
      mo.duration_s = dist / mm_min * 60.0;
    }
  }
  p.q = target;
  ++p.motion_count;
  return true;
}

// ------------------------------------------------------------------------
// prepare: evaluate and check one NC block into `p` without changing state.

bool Controller::Impl::prepare(const Block& b, BlockPlan& p) {
  p.modal = c.modal_;
  p.q = c.q_;
  p.frame = frame;
  p.motion_count = 0;
  p.work_write_count = 0;
  p.has_tool_write = false;
  p.end_program = p.m30 = false;
  p.skip_set = false;
  if (!resolve_words(b)) return false;
  refresh_g54_model(c.modal_);
  if (c.modal_.g10_l52) {
    // Programmable parameter input: "N<no> R<value>" (a bit parameter takes
    // Q<bit> R0/1, or R<byte>) until G11.
    for (const ResolvedWord& w : words)
      if (w.letter == 'G' && std::lround(w.value * 10) == 110) {
        p.modal.g10_l52 = 0;
        return true;
      }
    const ResolvedWord* rw = nullptr;
    const ResolvedWord* qw = nullptr;
    for (const ResolvedWord& w : words) {
      if (w.letter == 'R') rw = &w;
      else if (w.letter == 'Q') qw = &w;
      else if (w.letter != 'P')
        return alarm(w.column, alarm::kIllegalG10, std::string("parameter input (G10 L52) takes N, R, Q, P; not ") + w.letter);
    }
    if (b.n_number < 0 || !rw)
      return alarm(b.n_column > 0 ? b.n_column : 1, alarm::kIllegalG10, "parameter input needs N<number> R<value> (end with G11)");
    std::string src = (current_file ? *current_file : std::string()) + ":" + std::to_string(current_line);
    int bitno = qw ? static_cast<int>(std::lround(qw->value)) : -1;
    std::string err = params->write(static_cast<int>(b.n_number), rw->value, bitno, src);
    if (!err.empty()) return alarm(b.n_column > 0 ? b.n_column : 1, alarm::kParameterInput, err);
    return true;
  }

  const ResolvedWord* by_letter[26] = {};
  const ResolvedWord* axis_word[kin::kMaxAxes] = {};
  int group_code[24];
  int group_col[24];
  std::fill(std::begin(group_code), std::end(group_code), -1);
  std::fill(std::begin(group_col), std::end(group_col), 0);
  int g0 = -1, g0_col = 0;
  int m_codes[3];
  int m_cols[3];
  int m_count = 0;
  bool is_g65 = false;
  for (const ResolvedWord& w : words)
    if (w.letter == 'G' && std::abs(w.value - 65.0) < 1e-9) is_g65 = true;

  for (const ResolvedWord& w : words) {
    if (is_g65 && (w.letter == 'N' || w.letter == 'O' || (w.letter == 'G' && std::abs(w.value - 65.0) > 1e-9)))
      return alarm(w.column, alarm::kIllegalArgument, std::string(1, w.letter) + " cannot be a G65 argument");
    if (w.letter == 'G') {
      double tenth = w.value * 10.0;
      int code10 = static_cast<int>(std::lround(tenth));
      if (w.value < 0 || std::abs(tenth - code10) > 1e-6)
        return alarm(w.column, alarm::kImproperGCode, "G" + std::to_string(w.value) + " is not a G code");
      const GInfo* g = find_g(code10);
      if (!g) return alarm(w.column, alarm::kImproperGCode, gcode_name(code10) + " is not a G code of this control");
      if (!g->supported)
        return alarm(w.column, alarm::kImproperGCode,
                     gcode_name(code10) + " is not available: pivot does not simulate it (see README)");
      if (g->group == 0) {
        if (g0 >= 0 && g0 != code10)
          return alarm(w.column, alarm::kImproperGCode,
                       gcode_name(g0) + " and " + gcode_name(code10) + " cannot share a block");
        g0 = code10;
        g0_col = w.column;
      } else {
        group_code[g->group] = code10;  // last one of a group is valid (Fanuc)
        group_col[g->group] = w.column;
      }
      continue;
    }
    if (w.letter == 'M') {
      if (w.has_decimal && !w.from_expr)
        return alarm(w.column, alarm::kIllegalDecimal, "M code takes no decimal point");
      if (w.value < 0) return alarm(w.column, alarm::kIllegalNegative, "M code cannot be negative");
      if (m_count == 3) return alarm(w.column, alarm::kTooManyMCodes, "more than three M codes in one block");
      m_cols[m_count] = w.column;
      m_codes[m_count++] = static_cast<int>(std::lround(w.value));
      continue;
    }
    if (!is_known_letter(w.letter))
      return alarm(w.column, alarm::kImproperAddress, std::string("address ") + w.letter + " is not allowed");
    if (is_axis_letter(w.letter)) {
      int axis = axis_of_letter[static_cast<size_t>(w.letter - 'A')];
      if (axis >= 0) {
        if (axis_word[axis] && !is_g65)
          return alarm(w.column, alarm::kDuplicateAddress,
                       std::string("address ") + w.letter + " appears twice in one block");
        axis_word[axis] = &w;
      } else if (!is_g65 && w.letter != 'A' && w.letter != 'B' && w.letter != 'C') {
        return alarm(w.column, alarm::kImproperAddress,
                     std::string("axis ") + w.letter + " is not on machine " + c.machine_.name);
      }
    }
    int li = w.letter - 'A';
    if (by_letter[li] && !is_g65)
      return alarm(w.column, alarm::kDuplicateAddress,
                   std::string("address ") + w.letter + " appears twice in one block");
    by_letter[li] = &w;
  }
  auto word = [&](char l) { return by_letter[l - 'A']; };
  feed_in_block = word('F') != nullptr;
  // A B C on a machine without that rotary: improper address (G65 args excepted).
  if (!is_g65)
    for (char l : {'A', 'B', 'C'})
      if (word(l) && axis_of_letter[static_cast<size_t>(l - 'A')] < 0)
        return alarm(word(l)->column, alarm::kImproperAddress,
                     std::string("axis ") + l + " is not on machine " + c.machine_.name);
  if (is_g65) return true;  // arguments only; the flow layer performs the call

  auto int_word = [&](const ResolvedWord* w, const char* what, long lo, long hi, long& out) {
    if (w->has_decimal && !w->from_expr)
      return alarm(w->column, alarm::kIllegalDecimal, std::string(what) + " takes no decimal point");
    double r = round_half_away(w->value);
    if (r < lo || r > hi)
      return alarm(w->column, alarm::kIllegalOffsetNumber,
                   std::string(what) + std::to_string(static_cast<long>(r)) + " out of range " +
                       std::to_string(lo) + ".." + std::to_string(hi));
    out = static_cast<long>(r);
    return true;
  };

  ModalState& m = p.modal;
  // Modal groups; units and distance mode first because the words depend on them.
  if (group_code[6] >= 0) m.units = group_code[6];
  if (group_code[3] >= 0) m.distance = group_code[3];
  if (group_code[2] >= 0) m.plane = group_code[2];
  if (group_code[5] >= 0) m.feed_mode = group_code[5];
  if (group_code[7] >= 0) m.cutter = group_code[7];
  if (group_code[9] >= 0) m.canned = group_code[9];
  if (group_code[10] >= 0) m.retract = group_code[10];
  if (group_code[15] >= 0) m.path_mode = group_code[15];
  if (group_code[1] >= 0) m.motion = group_code[1];

  bool p_used = false;
  if (group_code[14] >= 0) {
    int code = group_code[14];
    const ResolvedWord* pw = word('P');
    if (code == 540 && pw && g0 != 100 && g0 != 40) code = 541;  // G54 Pn alias of G54.1 Pn
    if (code == 541) {
      long pn = 1;
      if (pw && g0 != 100 && g0 != 40) {
        if (!int_word(pw, "G54.1 P", 1, offsets::kG541Count, pn)) return false;
        p_used = true;
      }
      m.work_index = offsets::g54_1(static_cast<int>(pn));
    } else {
      m.work_index = offsets::kG54 + (code - 540) / 10;
    }
    m.work = code;
  }
  if (const ResolvedWord* hw = word('H')) {
    long h = 0;
    if (!int_word(hw, "H", 0, offsets::kMaxTools, h)) return false;
    m.h = static_cast<int>(h);
  }
  if (const ResolvedWord* dw = word('D')) {
    long d = 0;
    if (!int_word(dw, "D", 0, offsets::kMaxTools, d)) return false;
    m.d = static_cast<int>(d);
  }
  const bool tcp_before = c.modal_.tcp != 0;
  if (tcp_before && group_code[8] != 490) {
    // Codes a conservative TCP control refuses while G43.4/G43.5 is on [U].
    int bad_col = 0;
    const char* what = nullptr;
    if (group_code[14] >= 0) { bad_col = group_col[14]; what = "a work coordinate change"; }
    if (group_code[16] >= 0) { bad_col = group_col[16]; what = "G68 / G68.2 / G69"; }
    if (group_code[23] >= 0) { bad_col = group_col[23]; what = "G54.2"; }
    if (g0 == 520 || g0 == 920 || g0 == 100 || g0 == 280 || g0 == 531 || g0 == 536) {
      bad_col = g0_col;
      what = g0 == 520 ? "G52" : g0 == 920 ? "G92" : g0 == 100 ? "G10" : g0 == 280 ? "G28" : "G53.1 / G53.6";
    }
    if (what)
      return alarm(bad_col, alarm::kFiveAxisConflict, std::string(what) + " is not allowed while tool centre point control (G43.4/G43.5) is on; cancel with G49 first");
  }
  if (group_code[8] >= 0) {
    int code = group_code[8];
    m.length = code;
    if (code == 434 || code == 435) {
      if (m.tw || (group_code[16] >= 0 && group_code[16] != 690))
        return alarm(group_col[8], alarm::kFiveAxisConflict, "G43.4/G43.5 cannot start while a tilted working plane (G68.2) is on");
      if (m.fixture)
        return alarm(group_col[8], alarm::kFiveAxisConflict, "G43.4/G43.5 cannot start while G54.2 is on; cancel it with G54.2 P0");
      if (code == 435 && (word('I') || word('J') || word('K')) && has_table_rotaries())
        return alarm(group_col[8], alarm::kFiveAxisConflict, "I J K in the G43.5 block itself need a tool-rotation (head/head) machine");
      if (code == 435 && params->bit(19696, 5))
        return alarm(group_col[8], alarm::kFiveAxisFormat, "G43.5 is not allowed with No. 19696#5 WKP = 1");
      if (m.h == 0) return alarm(group_col[8], alarm::kIllegalOffsetNumber, "G43.4/G43.5 needs an H offset number (H1..)");
      if (!c.modal_.tcp) {
        m.tcp = code;
        m.tcp_length_mm = tcp_length(m);
        m.tcp_origin = work_origin(m, p.frame);
        const kin::ToolPose tp = kin::tool_pose(p1970x(), p.q, m.tcp_length_mm);
        m.prog_tip = tp.tip - m.tcp_origin;
        if (params->bit(19696, 5))  // WKP = 1: the work frame does not turn with the table
          m.prog_tip = kin::machine_table<double>(p1970x(), p.q) * tp.tip - m.tcp_origin;
        m.tool_vector = tp.axis;
        used_p1970x_mode = true;
      } else {
        m.tcp = code;
        m.tcp_length_mm = tcp_length(m);
      }
    } else {
      m.tcp = 0;
    }
  } else if (m.tcp && word('H')) {
    m.tcp_length_mm = tcp_length(m);
  }
  if (group_code[23] >= 0) {  // G54.2 Pn: rotary table dynamic fixture offset
    const ResolvedWord* pw = word('P');
    long n = 0;
    if (!pw) return alarm(group_col[23], alarm::kIllegalOffsetNumber, "G54.2 needs P0..P8");
    if (!int_word(pw, "G54.2 P", 0, offsets::kFixtureCount, n)) return false;
    if (m.tw) return alarm(group_col[23], alarm::kFiveAxisConflict, "G54.2 cannot be used while G68.2 is on");
    m.fixture = static_cast<int>(n);
    if (n > 0) {
      used_g54_mode = true;
      Motion probe;
      BlockPlan tmp = p;
      tmp.modal = m;
      fill_motion(probe, MotionKind::Rapid, p.q, p.q, tmp);
      probe.belief = &g54_model;
      const offsets::AxisValues& fx = c.store_.work(offsets::fixture(static_cast<int>(n)));
      probe.fixture_ref = kin::Joints::Zero(c.machine_.axis_count());
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) probe.fixture_ref(i) = fx[static_cast<size_t>(i)];
      probe.fixture_point = active_pivot(m) + xyz(kin::Joints(Eigen::Map<const Eigen::VectorXd>(fx.data(), c.machine_.axis_count())));
      const Eigen::Vector3d tip_machine = kin::machine_table<double>(g54_model, p.q) *
                                          kin::tool_pose(g54_model, p.q, length_for(m)).tip;
      m.prog_tip = tip_machine - fixture_origin(probe, p.q);
    }
  }
  if (const ResolvedWord* fw = word('F')) {
    if (fw->value < 0) return alarm(fw->column, alarm::kIllegalNegative, "F cannot be negative");
    // F without a decimal point is whole mm/min (not an increment).
    m.feed = (m.feed_mode == 930) ? fw->value : fw->value * unit_mm(m);
  }
  if (const ResolvedWord* sw = word('S')) {
    if (sw->value < 0) return alarm(sw->column, alarm::kIllegalNegative, "S cannot be negative");
    m.spindle_rpm = sw->value;
  }
  if (const ResolvedWord* tw = word('T')) {
    long t = 0;
    if (!int_word(tw, "T", 0, 99999999, t)) return false;
    m.tool_selected = static_cast<int>(t);
  }

  // Program flow M codes are handled by the caller; others change state here.
  bool flow_m = false;
  for (int k = 0; k < m_count; ++k) {
    int mc = m_codes[k];
    m.last_m = mc;
    switch (mc) {
      case 2: case 30: p.end_program = true; p.m30 = mc == 30; break;
      case 3: case 4: case 5: m.spindle = mc; break;
      case 6: m.tool_active = m.tool_selected; break;
      case 98: case 99: flow_m = true; break;
      default: break;  // M00/M01/M08/M09 and machine M codes: no motion effect
    }
    (void)m_cols[k];
  }
  if (flow_m) p_used = true;  // P and L belong to M98/M99
  (void)p_used;

  if (group_code[16] == 682 || group_code[16] == 683 || group_code[16] == 684) {
    if (!setup_tw(p, group_code[16], axis_word, by_letter, group_col[16])) return false;
    return true;  // the block only defines the plane
  }
  if (group_code[16] >= 0) {
    if (group_code[16] == 690) {
      m.rotation = 690;
      m.tw = 0;
      m.tw_rotation.setIdentity();
      m.tw_origin.setZero();
    } else {
      int pa = m.plane == 170 ? ax : m.plane == 180 ? az : ay;
      int pb = m.plane == 170 ? ay : m.plane == 180 ? ax : az;
      if (pa < 0 || pb < 0)
        return alarm(group_col[16], alarm::kIllegalPlaneAxis, "G68 plane axes are not on this machine");
      const ResolvedWord* rw = word('R');
      kin::Joints cur = program_position(m, p.q, p.frame);
      m.rot_a = pa;
      m.rot_b = pb;
      m.rot_ca = axis_word[pa] ? length_mm(*axis_word[pa], m) : cur(pa);
      m.rot_cb = axis_word[pb] ? length_mm(*axis_word[pb], m) : cur(pb);
      // position the centre in the work frame of the current (unrotated) program frame
      m.rot_angle = rw ? angle_rad(*rw) : 0.0;
      m.rotation = 680;
      axis_word[pa] = axis_word[pb] = nullptr;  // the centre, not a motion
    }
  }

  bool any_axis = false;
  for (int i = 0; i < c.machine_.axis_count(); ++i) any_axis = any_axis || axis_word[i];

  // ---- group 00 ----
  switch (g0) {
    case 40: {  // dwell: P ms (no decimal) or X/U seconds
      double s = 0.0;
      if (const ResolvedWord* pw = word('P')) {
        if (pw->has_decimal && !pw->from_expr)
          return alarm(pw->column, alarm::kIllegalDecimal, "G04 P is in milliseconds and takes no decimal point");
        s = pw->value / 1000.0;
      } else if (const ResolvedWord* xw = word('X') ? word('X') : word('U')) {
        s = (xw->has_decimal || c.options_.pocket_calculator) ? xw->value : xw->value * 0.001;
      }
      if (s < 0) return alarm(g0_col, alarm::kIllegalNegative, "dwell time cannot be negative");
      Motion& mo = p.motions[0];
      fill_motion(mo, MotionKind::Dwell, p.q, p.q, p);
      mo.duration_s = s;
      p.motion_count = 1;
      return true;
    }
    case 90: case 110: break;  // G09 exact stop, G11: no effect here
    case 531: case 536: return plan_g53_1(p, g0 == 536, g0_col);
    case 100: {
      const ResolvedWord* lw = word('L');
      const ResolvedWord* pw = word('P');
      if (!lw) return alarm(g0_col, alarm::kIllegalG10, "G10 needs L (2, 20, 1, 10-13)");
      long l = 0;
      if (!int_word(lw, "G10 L", 0, 99, l)) return false;
      bool inc = m.distance == 910;
      if (l == 52 || l == 50) {  // programmable parameter input until G11
        m.g10_l52 = static_cast<int>(l);
        return true;
      }
      if (l == 21) {  // G54.2 fixture offset data: vector (linear) + reference angles (rotary)
        long pn = 0;
        if (!pw) return alarm(g0_col, alarm::kIllegalG10, "G10 L21 needs P1..P8 (fixture offset set)");
        if (!int_word(pw, "G10 L21 P", 1, offsets::kFixtureCount, pn)) return false;
        int index = offsets::fixture(static_cast<int>(pn));
        for (int i = 0; i < c.machine_.axis_count(); ++i) {
          if (!axis_word[i]) continue;
          double v = axis_value(i, *axis_word[i], m);
          if (inc) v += c.store_.work(index)[static_cast<size_t>(i)];
          p.work_writes[static_cast<size_t>(p.work_write_count++)] = {index, i, v};
        }
        return true;
      }
      if (l == 2 || l == 20) {
        long pn = 0;
        if (!pw) return alarm(g0_col, alarm::kIllegalG10, "G10 L" + std::to_string(l) + " needs P");
        if (l == 2 && !int_word(pw, "G10 L2 P", 0, 6, pn)) return false;
        if (l == 20 && !int_word(pw, "G10 L20 P", 1, offsets::kG541Count, pn)) return false;
        int index = l == 2 ? static_cast<int>(pn) : offsets::g54_1(static_cast<int>(pn));
        for (int i = 0; i < c.machine_.axis_count(); ++i) {
          if (!axis_word[i]) continue;
          double v = axis_value(i, *axis_word[i], m);
          if (std::abs(v) > 99999.0)
            return alarm(axis_word[i]->column, alarm::kIllegalOffsetValue, "work offset value out of range");
          if (inc) v += c.store_.work(index)[static_cast<size_t>(i)];
          p.work_writes[static_cast<size_t>(p.work_write_count++)] = {index, i, v};
        }
        return true;
      }
      if (l == 1 || (l >= 10 && l <= 13)) {
        long pn = 0;
        if (!pw) return alarm(g0_col, alarm::kIllegalG10, "G10 L" + std::to_string(l) + " needs P (offset number)");
        if (!int_word(pw, "offset number P", 1, offsets::kMaxTools, pn)) return false;
        const ResolvedWord* rw = word('R');
        if (!rw) return alarm(g0_col, alarm::kIllegalG10, "G10 L" + std::to_string(l) + " needs R (offset value)");
        double v = length_mm(*rw, m);
        if (std::abs(v) > 9999.0) return alarm(rw->column, alarm::kIllegalOffsetValue, "offset value out of range");
        int which = l == 1 ? 0 : static_cast<int>(l - 10);
        const offsets::ToolOffset& t = c.store_.tool(static_cast<int>(pn));
        double old = which == 0 ? t.h_geometry_mm : which == 1 ? t.h_wear_mm : which == 2 ? t.d_geometry_mm : t.d_wear_mm;
        if (inc) v += old;
        p.has_tool_write = true;
        p.tool_write = {static_cast<int>(pn), which, v};
        return true;
      }
      return alarm(lw->column, alarm::kIllegalG10,
                   "G10 L" + std::to_string(l) + " is not supported (L2, L20, L1, L10-L13)");
    }
    case 520: {  // local coordinate system: always absolute values
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) p.frame.g52[static_cast<size_t>(i)] = axis_value(i, *axis_word[i], m);
      return true;
    }
    case 920: {
      for (int i = 0; i < c.machine_.axis_count(); ++i) {
        if (!axis_word[i]) continue;
        double w = to_work(i, p.q(i), m, p.frame);
        p.frame.g92[static_cast<size_t>(i)] += w - axis_value(i, *axis_word[i], m);
      }
      return true;
    }
    case 530: {  // one-shot machine coordinates, rapid, absolute
      if (!any_axis) return true;
      kin::Joints target = p.q;
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) target(i) = axis_value(i, *axis_word[i], m);
      return plan_motion(p, 0, target, nullptr, nullptr, nullptr, nullptr, g0_col);
    }
    case 280: {  // reference return via the intermediate point
      if (!any_axis) return true;
      kin::Joints prog = m.distance == 910 ? incremental_base(m, p.q, p.frame) : program_position(m, p.q, p.frame);
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) {
          double v = axis_value(i, *axis_word[i], m);
          prog(i) = m.distance == 910 ? prog(i) + v : v;
        }
      rotate(m, prog, 1.0);
      kin::Joints mid = p.q;
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) mid(i) = to_machine(i, prog(i), m, p.frame);
      if (!plan_motion(p, 0, mid, nullptr, nullptr, nullptr, nullptr, g0_col)) return false;
      kin::Joints home = mid;
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) home(i) = c.machine_.axes[static_cast<size_t>(i)].home;
      return plan_motion(p, 0, home, nullptr, nullptr, nullptr, nullptr, g0_col);
    }
    default: break;
  }

  // G31: a linear move at F in the current mode that stops where the skip
  // signal comes on; group 01 is not changed by it.
  const bool skip_move = g0 == 310;
  const int saved_motion = m.motion;
  if (skip_move) {
    for (int i = 0; i < c.machine_.axis_count(); ++i)
      if (axis_word[i] && c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
        return alarm(axis_word[i]->column, alarm::kSkipFormat,
                     "G31 moves the linear axes only; " + c.machine_.axes[static_cast<size_t>(i)].name +
                         " cannot move in a skip block");
    for (char l : {'I', 'J', 'K', 'R'})
      if (const ResolvedWord* w = word(l))
        return alarm(w->column, alarm::kSkipFormat, std::string("G31 takes X Y Z and F only, not ") + l);
    if (!any_axis) return alarm(g0_col, alarm::kSkipFormat, "G31 needs an end point (X, Y or Z)");
    if (m.cutter != 400) return alarm(g0_col, alarm::kSkipFormat, "G31 is not allowed under cutter compensation");
    m.motion = 10;
  }
  auto done = [&](bool ok) {
    if (!skip_move) return ok;
    m.motion = saved_motion;
    return ok && finish_skip(p, g0_col);
  };

  // ---- motion of group 01 in the five-axis modes ----
  if (m.tcp || m.tw || m.fixture) {
    const ResolvedWord* iw5 = word('I');
    const ResolvedWord* jw5 = word('J');
    const ResolvedWord* kw5 = word('K');
    bool any5 = any_axis || ((m.motion == 20 || m.motion == 30) && (iw5 || jw5 || kw5 || word('R'))) ||
                (m.tcp == 435 && (iw5 || jw5 || kw5));
    if (!any5) return true;
    int col5 = words.empty() ? 1 : words.front().column;
    if (m.tcp) return done(plan_tcp(p, axis_word, iw5, jw5, kw5, col5));
    if (m.tw) return done(plan_tw(p, axis_word, iw5, jw5, kw5, word('R'), col5));
    return done(plan_fixture(p, axis_word, col5));
  }

  // ---- motion of group 01 ----
  bool arc = m.motion == 20 || m.motion == 30;
  const ResolvedWord* iw = word('I');
  const ResolvedWord* jw = word('J');
  const ResolvedWord* kw = word('K');
  const ResolvedWord* rw = group_code[16] == 680 ? nullptr : word('R');
  bool arc_words = arc && (iw || jw || kw || rw);
  if (!any_axis && !arc_words) return true;
  if (m.cutter != 400)
    return alarm(group_col[7], alarm::kImproperGCode, "cutter compensation is not simulated");
  kin::Joints prog = m.distance == 910 ? incremental_base(m, p.q, p.frame) : program_position(m, p.q, p.frame);
  for (int i = 0; i < c.machine_.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    double v = axis_value(i, *axis_word[i], m);
    prog(i) = m.distance == 910 ? prog(i) + v : v;
  }
  rotate(m, prog, 1.0);
  kin::Joints target(prog.size());
  for (int i = 0; i < prog.size(); ++i) target(i) = to_machine(i, prog(i), m, p.frame);
  int col = words.empty() ? 1 : words.front().column;
  if (arc && !iw && !jw && !kw && !rw)
    return alarm(group_col[1] > 0 ? group_col[1] : col, alarm::kNoCircleRadius, "G02/G03 needs I/J/K or R; none given");
  return done(plan_motion(p, m.motion, target, iw, jw, kw, rw, col));
}

bool Controller::Impl::finish_skip(BlockPlan& p, int column) {
  if (p.motion_count != 1 || p.motions[0].kind != MotionKind::Linear)
    return alarm(column, alarm::kSkipFormat, "G31 does not move: its end point is the current position");
  Motion& mo = p.motions[0];
  std::optional<double> u = skip_sensor ? skip_sensor->trigger(mo) : std::nullopt;
  if (!u) {
    if (c.options_.skip_alarm_without_signal)
      return alarm(column, alarm::kNoSkipSignal,
                   skip_sensor ? "G31 reached its end point without a skip signal (no contact)"
                               : "G31 without a skip signal source (pivot run --setup with a probe and artefacts)");
  } else {
    const double t = std::clamp(*u, 0.0, 1.0);
    const kin::Joints q0 = mo.start;
    mo.end = q0 + t * (mo.end - q0);
    mo.duration_s *= t;
    mo.tip_end = mo.tip_start + t * (mo.tip_end - mo.tip_start);
    mo.prog_end = mo.prog_start + t * (mo.prog_end - mo.prog_start);
    p.q = mo.end;
    p.modal.prog_tip = c.modal_.prog_tip + t * (p.modal.prog_tip - c.modal_.prog_tip);
  }
  p.skip_set = true;
  p.skip_work = program_position(p.modal, p.q, p.frame);
  return true;
}

void Controller::Impl::commit(BlockPlan& p, MotionSink& sink) {
  for (int k = 0; k < p.work_write_count; ++k)
    c.store_.set_work(p.work_writes[static_cast<size_t>(k)].index, p.work_writes[static_cast<size_t>(k)].axis,
                      p.work_writes[static_cast<size_t>(k)].value);
  if (p.has_tool_write) {
    offsets::ToolOffset& t = c.store_.tool(p.tool_write.n);
    double& dst = p.tool_write.which == 0 ? t.h_geometry_mm : p.tool_write.which == 1 ? t.h_wear_mm
                  : p.tool_write.which == 2 ? t.d_geometry_mm : t.d_wear_mm;
    dst = p.tool_write.value;
  }
  c.modal_ = p.modal;
  c.q_ = p.q;
  if (p.skip_set) {
    skip_work = p.skip_work;
    ++c.summary_.skips;
  }
  frame = p.frame;
  for (int k = 0; k < p.motion_count; ++k) {
    Motion& mo = p.motions[static_cast<size_t>(k)];
    mo.start_time_s = time_s;
    time_s += mo.duration_s;
    ++c.summary_.motions;
    sink.on_motion(mo);
  }
  c.summary_.time_s = time_s;
  if (p.m30) ++parts;
}


// ------------------------------------------------------------------------
// Five-axis modes

bool Controller::Impl::finish_tip_motion(BlockPlan& p, MotionKind kind, const kin::Joints& target,
                                         const Eigen::Vector3d& tip_start, const Eigen::Vector3d& tip_end,
                                         PathMode path, int column) {
  if (!check_limits(target, column)) return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count)];
  fill_motion(mo, kind, p.q, target, p);
  mo.path = path;
  mo.tip_start = tip_start;
  mo.tip_end = tip_end;
  double rot_deg = 0.0;
  for (int i = 0; i < target.size(); ++i)
    if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
      rot_deg = std::max(rot_deg, std::abs(target(i) - p.q(i)) / kDeg);
  double dist = (tip_end - tip_start).norm();
  if (kind == MotionKind::Rapid) {
    mo.duration_s = rapid_time(p.q, target);
  } else {
    double f = p.modal.feed_mode == 950 ? p.modal.feed * p.modal.spindle_rpm : p.modal.feed;
    if (f <= 0) return alarm(column, alarm::kNoFeedrate, "cutting feed is zero: program F before G01");
    // TCP: F is the tool-tip feed in the workpiece; a rotary-only move runs
    // its degrees at F (No. 19696#6 RFC = 1 behaviour).
    mo.feed_mm_per_min = f;
    mo.duration_s = (dist > 1e-9 ? dist : rot_deg) / f * 60.0;
  }
  p.q = target;
  ++p.motion_count;
  return true;
}

bool Controller::Impl::plan_tcp(BlockPlan& p, const ResolvedWord* const* axis_word, const ResolvedWord* iw,
                                const ResolvedWord* jw, const ResolvedWord* kw, int column) {
  ModalState& m = p.modal;
  const kin::MachineModel& bel = p1970x();
  if (m.motion == 20 || m.motion == 30)
    return alarm(column, alarm::kImproperGCode, "G02/G03 under G43.4/G43.5 is not simulated");
  Eigen::Vector3d prog = m.prog_tip;
  const bool inc = m.distance == 910;
  kin::Joints target = p.q;
  bool rotary_words = false;
  for (int i = 0; i < c.machine_.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    const double v = axis_value(i, *axis_word[i], m);
    if (i == ax || i == ay || i == az) {
      int k = i == ax ? 0 : i == ay ? 1 : 2;
      prog(k) = inc ? prog(k) + v : v;
    } else if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) {
      rotary_words = true;
      target(i) = inc ? p.q(i) + v : to_machine(i, v, m, p.frame);
    }
  }
  const Eigen::Vector3d tip_end = m.tcp_origin + prog;
  if (m.tcp == 435) {
    if (rotary_words)
      return alarm(column, alarm::kFiveAxisConflict, "G43.5 (type 2) takes the tool axis as I J K, not rotary axis words");
    if (iw || jw || kw) {
      Eigen::Vector3d v(iw ? iw->value : 0.0, jw ? jw->value : 0.0, kw ? kw->value : 0.0);
      if (v.norm() < 1e-12) return alarm(column, alarm::kFiveAxisConflict, "I J K is the zero vector");
      m.tool_vector = v.normalized();
    }
    kin::IkResult r = kin::inverse(bel, tip_end, m.tool_vector, m.tcp_length_mm, p.q);
    if (r.status == kin::IkStatus::Unreachable)
      return alarm(column, alarm::kUnreachable, "the tool axis I J K cannot be reached by this machine's rotary axes");
    for (int i = 0; i < c.machine_.axis_count(); ++i)
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) target(i) = r.q(i);
  }
  const bool wkp = params->bit(19696, 5);
  // WKP = 1: X Y Z are the tip after the table has turned, in the
  // non-rotating work frame (machine-parallel, origin at the work offset).
  const Eigen::Vector3d tip_end_table =
      wkp ? Eigen::Vector3d(kin::machine_table<double>(bel, target).inverse() * tip_end) : tip_end;
  if (kin::place_tip(bel, tip_end_table, m.tcp_length_mm, target) > 1e-6)
    return alarm(column, alarm::kUnreachable, "the tool tip cannot be placed there with these rotary angles");
  const Eigen::Vector3d tip_start = kin::tool_pose(bel, p.q, m.tcp_length_mm).tip;
  if (!finish_tip_motion(p, m.motion == 0 ? MotionKind::Rapid : MotionKind::Linear, target, tip_start, tip_end_table,
                         wkp ? PathMode::MachineLinear : PathMode::TipLinear, column))
    return false;
  if (wkp) {
    Motion& mo = p.motions[static_cast<size_t>(p.motion_count - 1)];
    mo.prog_start = m.prog_tip;
    mo.prog_end = prog;
    mo.fixture_point = m.tcp_origin;
    if (mo.kind != MotionKind::Rapid) {
      double rot_deg = 0.0;
      for (int i = 0; i < target.size(); ++i)
        if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
          rot_deg = std::max(rot_deg, std::abs(mo.end(i) - mo.start(i)) / kDeg);
      double d = (prog - m.prog_tip).norm();
      mo.duration_s = (d > 1e-9 ? d : rot_deg) / mo.feed_mm_per_min * 60.0;
    }
  }
  m.prog_tip = prog;
  check_mode_mix(m, column);
  return true;
}

bool Controller::Impl::plan_tw(BlockPlan& p, const ResolvedWord* const* axis_word, const ResolvedWord* iw,
                               const ResolvedWord* jw, const ResolvedWord* kw, const ResolvedWord* rw, int column) {
  ModalState& m = p.modal;
  const kin::MachineModel& bel = p1970x();
  const bool inc = m.distance == 910;
  Eigen::Vector3d prog = m.prog_tip;
  for (int i = 0; i < c.machine_.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
      return alarm(axis_word[i]->column, alarm::kFiveAxisConflict,
                   "rotary axes cannot be commanded while G68.2 is on (use G53.1 / G53.6); no simultaneous linear and rotary motion");
    const double v = length_mm(*axis_word[i], m);
    int k = i == ax ? 0 : i == ay ? 1 : 2;
    prog(k) = inc ? prog(k) + v : v;
  }
  const Eigen::Vector3d origin = work_origin(m, p.frame);
  auto to_table = [&](const Eigen::Vector3d& f) -> Eigen::Vector3d { return origin + m.tw_origin + m.tw_rotation * f; };
  const double L = length_for(m);
  const Eigen::Vector3d tip_start = kin::tool_pose(bel, p.q, L).tip;
  const Eigen::Vector3d tip_end = to_table(prog);
  kin::Joints target = p.q;
  if (kin::place_tip(bel, tip_end, L, target) > 1e-6)
    return alarm(column, alarm::kUnreachable, "the tool tip cannot be placed there with the present rotary angles");
  MotionKind kind = m.motion == 0 ? MotionKind::Rapid : m.motion == 10 ? MotionKind::Linear
                    : m.motion == 20 ? MotionKind::ArcCw : MotionKind::ArcCcw;
  if (kind == MotionKind::Rapid || kind == MotionKind::Linear) {
    // rotaries fixed, linear tool chain: joint interpolation is the straight line
    if (!finish_tip_motion(p, kind, target, tip_start, tip_end, PathMode::Joint, column)) return false;
    m.prog_tip = prog;
    return true;
  }
  // Arc in the feature plane (G17 XY, G18 ZX, G19 YZ of the feature frame).
  int a = m.plane == 170 ? 0 : m.plane == 180 ? 2 : 1;
  int b = m.plane == 170 ? 1 : m.plane == 180 ? 0 : 2;
  int n = 3 - a - b;
  const Eigen::Vector3d s = m.prog_tip;
  const Eigen::Vector3d e = prog;
  Eigen::Vector3d ctr = s;
  if (rw) {
    double r = length_mm(*rw, m);
    double dx = e(a) - s(a), dy = e(b) - s(b), d = std::hypot(dx, dy);
    if (d < 1e-12) return true;
    double h2 = r * r - 0.25 * d * d;
    if (h2 < -c.options_.arc_tolerance_mm * std::abs(r))
      return alarm(rw->column, alarm::kArcRadiusTolerance, "R is smaller than half the chord");
    double h = std::sqrt(std::max(0.0, h2));
    double side = (kind == MotionKind::ArcCcw ? 1.0 : -1.0) * (r < 0 ? -1.0 : 1.0);
    ctr(a) = 0.5 * (s(a) + e(a)) + side * h * (-dy / d);
    ctr(b) = 0.5 * (s(b) + e(b)) + side * h * (dx / d);
  } else {
    const ResolvedWord* off[3] = {iw, jw, kw};
    if (!off[a] && !off[b]) return alarm(column, alarm::kNoCircleRadius, "G02/G03 needs I/J/K or R; none given");
    ctr(a) = s(a) + (off[a] ? length_mm(*off[a], m) : 0.0);
    ctr(b) = s(b) + (off[b] ? length_mm(*off[b], m) : 0.0);
  }
  double rs = std::hypot(s(a) - ctr(a), s(b) - ctr(b)), re = std::hypot(e(a) - ctr(a), e(b) - ctr(b));
  if (std::abs(rs - re) > c.options_.arc_tolerance_mm || rs < 1e-9)
    return alarm(column, alarm::kArcRadiusTolerance, "arc end point is not on the circle (No. 3410)");
  double a0 = std::atan2(s(b) - ctr(b), s(a) - ctr(a)), a1 = std::atan2(e(b) - ctr(b), e(a) - ctr(a));
  double sweep = a1 - a0;
  bool same = std::hypot(e(a) - s(a), e(b) - s(b)) < 1e-9;
  if (kind == MotionKind::ArcCcw) {
    while (sweep <= 1e-12) sweep += 2 * kPi;
    if (same) sweep = 2 * kPi;
  } else {
    while (sweep >= -1e-12) sweep -= 2 * kPi;
    if (same) sweep = -2 * kPi;
  }
  if (!finish_tip_motion(p, kind, target, tip_start, tip_end, PathMode::TipArc, column)) return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count - 1)];
  Eigen::Vector3d c3 = ctr;
  c3(n) = s(n);
  mo.arc_center = to_table(c3);
  mo.arc_e1 = m.tw_rotation.col(a);
  mo.arc_e2 = m.tw_rotation.col(b);
  mo.arc_e3 = m.tw_rotation.col(n);
  mo.rise = e(n) - s(n);
  mo.radius_start = rs;
  mo.radius_end = re;
  mo.start_angle = a0;
  mo.sweep = sweep;
  double arc = 0.5 * (rs + re) * std::abs(sweep);
  if (kind != MotionKind::Rapid) mo.duration_s = std::hypot(arc, mo.rise) / mo.feed_mm_per_min * 60.0;
  m.prog_tip = prog;
  return true;
}

bool Controller::Impl::plan_fixture(BlockPlan& p, const ResolvedWord* const* axis_word, int column) {
  ModalState& m = p.modal;
  if (m.motion == 20 || m.motion == 30)
    return alarm(column, alarm::kImproperGCode, "G02/G03 under G54.2 is not simulated");
  const bool inc = m.distance == 910;
  Eigen::Vector3d prog = m.prog_tip;
  kin::Joints target = p.q;
  for (int i = 0; i < c.machine_.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    const double v = axis_value(i, *axis_word[i], m);
    if (i == ax || i == ay || i == az) {
      int k = i == ax ? 0 : i == ay ? 1 : 2;
      prog(k) = inc ? prog(k) + v : v;
    } else {
      target(i) = inc ? p.q(i) + v : to_machine(i, v, m, p.frame);
    }
  }
  const double L = length_for(m);
  Motion probe;
  fill_motion(probe, MotionKind::Rapid, p.q, p.q, p);
  probe.belief = &g54_model;
  const offsets::AxisValues& fx = c.store_.work(offsets::fixture(m.fixture));
  probe.fixture_ref = kin::Joints::Zero(c.machine_.axis_count());
  for (int i = 0; i < c.machine_.axis_count(); ++i)
    if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) probe.fixture_ref(i) = fx[static_cast<size_t>(i)];
  probe.fixture_point = active_pivot(m) + xyz(kin::Joints(Eigen::Map<const Eigen::VectorXd>(fx.data(), c.machine_.axis_count())));
  const Eigen::Vector3d tip_machine_end = prog + fixture_origin(probe, target);
  const Eigen::Vector3d tip_end = kin::machine_table<double>(g54_model, target).inverse() * tip_machine_end;
  if (kin::place_tip(g54_model, tip_end, L, target) > 1e-6)
    return alarm(column, alarm::kUnreachable, "the tool tip cannot be placed there");
  const Eigen::Vector3d tip_start = kin::tool_pose(g54_model, p.q, L).tip;
  if (!finish_tip_motion(p, m.motion == 0 ? MotionKind::Rapid : MotionKind::Linear, target, tip_start, tip_end,
                         PathMode::FixtureOffset, column))
    return false;
  Motion& mo = p.motions[static_cast<size_t>(p.motion_count - 1)];
  mo.prog_start = m.prog_tip;
  mo.prog_end = prog;
  mo.fixture_point = probe.fixture_point;
  mo.fixture_ref = probe.fixture_ref;
  if (mo.kind != MotionKind::Rapid) {
    double rot_deg = 0;
    for (int i = 0; i < target.size(); ++i)
      if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary)
        rot_deg = std::max(rot_deg, std::abs(mo.end(i) - mo.start(i)) / kDeg);
    double d = (prog - m.prog_tip).norm();
    mo.duration_s = std::sqrt(d * d + rot_deg * rot_deg) / mo.feed_mm_per_min * 60.0;
  }
  m.prog_tip = prog;
  check_mode_mix(m, column);
  return true;
}

bool Controller::Impl::setup_tw(BlockPlan& p, int code, const ResolvedWord* const* axis_word,
                                const ResolvedWord* const* by_letter, int column) {
  ModalState& m = p.modal;
  auto word = [&](char l) { return by_letter[l - 'A']; };
  if (m.tcp) return alarm(column, alarm::kFiveAxisConflict, "G68.2 cannot start while G43.4/G43.5 is on");
  if (m.fixture) return alarm(column, alarm::kFiveAxisConflict, "G68.2 cannot start while G54.2 is on");
  if (m.cutter != 400) return alarm(column, alarm::kFiveAxisConflict, "cancel cutter compensation (G40) before G68.2");
  if (code == 684 && !m.tw) return alarm(column, alarm::kFiveAxisConflict, "G68.4 (incremental) needs an active tilted working plane");
  const kin::MachineModel& bel = p1970x();
  const double L = length_for(m);
  const Eigen::Vector3d origin_w = work_origin(m, p.frame);
  const kin::ToolPose now = kin::tool_pose(bel, p.q, L);
  auto lin = [&](char l, double dflt) {
    const ResolvedWord* w = word(l);
    return w ? length_mm(*w, m) : dflt;
  };
  auto ang = [&](char l) {
    const ResolvedWord* w = word(l);
    return w ? angle_rad(*w) : 0.0;
  };
  (void)axis_word;
  Eigen::Vector3d O(lin('X', 0.0), lin('Y', 0.0), lin('Z', 0.0));
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  std::string err;
  long form = 0;
  if (const ResolvedWord* pw = word('P')) form = std::lround(pw->value);
  if (code == 683) {
    int given = (word('X') != nullptr) + (word('Y') != nullptr) + (word('Z') != nullptr);
    if (given == 1 || given == 2)
      return alarm(column, alarm::kTwpAxisWords, "G68.3 needs all of X Y Z or none");
    if (given == 0) O = now.tip - origin_w;
    if (!twp::from_tool_axis(now.axis, static_cast<int>(params->value(12321)), static_cast<int>(params->value(19697)),
                             params->value(12322) * kDeg, R, err))
      return alarm(column, alarm::kFiveAxisFormat, err);
  } else if (form == 0) {
    R = twp::euler_zxz(ang('I'), ang('J'), ang('K'));
  } else if (form == 1) {
    long q = 123;
    if (const ResolvedWord* qw = word('Q')) q = std::lround(qw->value);
    if (!twp::roll_pitch_yaw(static_cast<int>(q), ang('I'), ang('J'), ang('K'), R, err))
      return alarm(column, alarm::kFiveAxisFormat, err);
  } else if (form == 2 || form == 3) {
    // Points / vectors arrive in consecutive blocks, Q1.. (Q0: origin shift).
    long q = word('Q') ? std::lround(word('Q')->value) : -1;
    if (form == 2) {
      if (q < 0 || q > 3) return alarm(column, alarm::kFiveAxisFormat, "G68.2 P2 needs Q0..Q3 (three points Q1 Q2 Q3)");
      if (q == 1) tw_points_seen = 0;
      tw_points[static_cast<size_t>(q)] = O;
      tw_points_seen |= 1 << q;
      if (q != 3) return true;  // wait for the remaining points
      if ((tw_points_seen & 0b1110) != 0b1110) return alarm(column, alarm::kFiveAxisFormat, "G68.2 P2 Q3 before Q1 and Q2");
      if (!twp::three_points(tw_points[1], tw_points[2], tw_points[3], 10.0, R, err))
        return alarm(column, alarm::kFiveAxisFormat, err);
      O = tw_points[1] + ((tw_points_seen & 1) ? tw_points[0] : Eigen::Vector3d::Zero());
    } else {
      if (q != 1 && q != 2) return alarm(column, alarm::kFiveAxisFormat, "G68.2 P3 needs Q1 (origin, X direction) then Q2 (Z direction)");
      Eigen::Vector3d v(word('I') ? word('I')->value : 0.0, word('J') ? word('J')->value : 0.0,
                        word('K') ? word('K')->value : 0.0);
      if (q == 1) {
        tw_points[0] = O;
        tw_points[1] = v;
        tw_points_seen = 1;
        return true;
      }
      if (tw_points_seen != 1) return alarm(column, alarm::kFiveAxisFormat, "G68.2 P3 Q2 before Q1");
      if (!twp::two_vectors(tw_points[1], v, R, err)) return alarm(column, alarm::kFiveAxisFormat, err);
      O = tw_points[0];
    }
  } else {
    return alarm(column, alarm::kFiveAxisFormat, "G68.2 P" + std::to_string(form) + " is not a plane definition pivot knows (P0..P3)");
  }
  if (const ResolvedWord* rw = word('R'); rw && code != 684 && form != 3)
    R = R * Eigen::AngleAxisd(angle_rad(*rw), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (code == 684) {
    m.tw_origin = m.tw_origin + m.tw_rotation * O;
    m.tw_rotation = m.tw_rotation * R;
  } else {
    m.tw_origin = O;
    m.tw_rotation = R;
  }
  m.tw = code;
  m.rotation = 690;
  m.prog_tip = m.tw_rotation.transpose() * (now.tip - origin_w - m.tw_origin);
  used_p1970x_mode = true;
  check_mode_mix(m, column);
  return true;
}

bool Controller::Impl::plan_g53_1(BlockPlan& p, bool hold_tip, int column) {
  ModalState& m = p.modal;
  if (!m.tw) return alarm(column, alarm::kFiveAxisConflict, std::string(hold_tip ? "G53.6" : "G53.1") + " needs an active G68.2 plane");
  const kin::MachineModel& bel = p1970x();
  const double L = length_for(m);
  const kin::ToolPose now = kin::tool_pose(bel, p.q, L);
  const Eigen::Vector3d axis = m.tw_rotation.col(2);
  // Only the rotary solution matters here (G53.1 does not position the tip),
  // so the linear axes' limits must not veto a solution.
  kin::MachineModel rot_only = bel;
  for (kin::Axis& a : rot_only.axes)
    if (a.type == kin::AxisType::Linear) a.min = -1e9, a.max = 1e9;
  kin::IkResult r = kin::inverse(rot_only, now.tip, axis, L, p.q);
  if (r.status == kin::IkStatus::Unreachable)
    return alarm(column, alarm::kUnreachable, "the feature Z axis cannot be reached by this machine's rotary axes");
  if (r.status == kin::IkStatus::OutOfLimits)
    return alarm(column, alarm::kOvertravelPlus, "every rotary solution for the feature Z axis is beyond the soft limits");
  kin::Joints target = p.q;
  for (int i = 0; i < c.machine_.axis_count(); ++i)
    if (c.machine_.axes[static_cast<size_t>(i)].type == kin::AxisType::Rotary) target(i) = r.q(i);
  Eigen::Vector3d tip_end = now.tip;
  if (hold_tip) {
    if (kin::place_tip(bel, now.tip, L, target) > 1e-6)
      return alarm(column, alarm::kUnreachable, "the tool tip cannot be held at this point while the rotaries turn");
  } else {
    tip_end = kin::tool_pose(bel, target, L).tip;  // G53.1 turns the rotaries only
  }
  if (!finish_tip_motion(p, MotionKind::Rapid, target, now.tip, tip_end,
                         hold_tip ? PathMode::TipLinear : PathMode::Joint, column))
    return false;
  const Eigen::Vector3d origin_w = work_origin(m, p.frame);
  m.prog_tip = m.tw_rotation.transpose() * (tip_end - origin_w - m.tw_origin);
  return true;
}

// ------------------------------------------------------------------------
// Program flow

const std::unordered_map<long, SourcePosition>* Controller::Impl::index_file(const std::string* file) {
  auto known = program_index.find(file);
  if (known != program_index.end()) return &known->second;
  LineReader r;
  if (!r.open(*file)) return nullptr;
  auto& idx = program_index[file];
  std::string_view line;
  while (r.next(line) == LineReader::Status::Ok) {
    LineLabel lab = scan_label(line);
    if (lab.o >= 0 && !idx.count(lab.o)) idx[lab.o] = r.position();
  }
  return &idx;
}

bool Controller::Impl::find_program(long number, const std::string*& file, SourcePosition& pos) {
  const std::string* here = frames.back().file;
  const SeqKey key{here, -1, number};
  auto hit = call_cache.find(key);
  if (hit != call_cache.end()) {
    file = hit->second.file;
    pos = hit->second.pos;
    return true;
  }
  bool found = false;
  if (const auto* idx = index_file(here)) {
    auto it = idx->find(number);
    if (it != idx->end()) {
      file = here;
      pos = it->second;
      found = true;
    }
  }
  if (!found) {
    ProgramLibrary& lib = library ? *library : file_library;
    if (std::optional<std::string> path = lib.find(number)) {
      file = intern(*path);
      const auto* idx = index_file(file);
      if (idx) {
        auto it = idx->find(number);
        pos = it != idx->end() ? it->second : SourcePosition{0, 1};
        found = true;
      }
    }
  }
  if (found) call_cache.emplace(key, Found{file, pos});
  return found;
}

bool Controller::Impl::open_frame(const std::string* file, long program, Frame& f, int column) {
  auto idle = idle_readers.find(file);
  if (idle != idle_readers.end() && !idle->second.empty()) {
    f.reader = std::move(idle->second.back());
    idle->second.pop_back();
  } else {
    f.reader = std::make_unique<LineReader>();
    if (!f.reader->open(*file))
      return alarm(column, alarm::kProgramNotFound, "cannot open " + *file + ": " + std::strerror(errno));
  }
  f.file = file;
  f.program_number = program;
  return true;
}

bool Controller::Impl::call(const Block&, long program, long repeat, bool macro, int column) {
  if (static_cast<int>(frames.size()) > c.options_.max_call_depth)
    return alarm(column, alarm::kNestingTooDeep,
                 "subprogram/macro calls nested deeper than " + std::to_string(c.options_.max_call_depth));
  if (macro && level + 1 > c.options_.max_macro_levels)
    return alarm(column, alarm::kNestingTooDeep,
                 "G65 macro calls nested deeper than " + std::to_string(c.options_.max_macro_levels) + " levels");
  // Macro arguments are evaluated in the caller's context, before the level changes.
  std::array<Value, 33> args;
  for (Value& a : args) a = Value{0, true};
  if (macro) {
    // Argument specification I (letter -> #n) and II (I J K triples from #4).
    static constexpr int kSpecI[26] = {1, 2, 3, 7, 8, 9, 0, 11, 4, 5, 6, 0, 13,
                                       0, 0, 0, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26};
    int triple = 0, last_ijk = -1;
    for (const ResolvedWord& w : words) {
      char l = w.letter;
      if (l == 'G' || l == 'P' || l == 'L') continue;
      if (l == 'N' || l == 'O')
        return alarm(w.column, alarm::kIllegalArgument, std::string(1, l) + " cannot be a G65 argument");
      double v = w.value;
      bool length_like = is_axis_letter(l) || l == 'I' || l == 'J' || l == 'K' || l == 'R' || l == 'Q';
      if (!w.has_decimal && !c.options_.pocket_calculator && length_like) {
        bool angle = l == 'A' || l == 'B' || l == 'C';
        v *= angle ? c.options_.increment_deg : inch(c.modal_) ? c.options_.increment_inch : c.options_.increment_mm;
      }
      int var;
      if (l == 'I' || l == 'J' || l == 'K') {
        int pos_ijk = l - 'I';
        if (pos_ijk <= last_ijk) ++triple;
        last_ijk = pos_ijk;
        if (triple >= 10) return alarm(w.column, alarm::kIllegalArgument, "more than 10 I J K argument sets");
        var = 4 + 3 * triple + pos_ijk;
      } else {
        var = kSpecI[l - 'A'];
        if (var == 0) return alarm(w.column, alarm::kIllegalArgument, std::string(1, l) + " cannot be a G65 argument");
      }
      args[static_cast<size_t>(var - 1)] = Value{v, false};
    }
  }
  const std::string* path = nullptr;
  SourcePosition pos;
  if (!find_program(program, path, pos))
    return alarm(column, alarm::kProgramNotFound,
                 "program O" + std::to_string(program) +
                     " not found (searched this file, the program's folder and --program-path)");
  Frame f;
  if (!open_frame(path, program, f, column)) return false;
  f.program_start = pos;
  f.repeat = repeat;
  f.macro = macro;
  f.reader->seek(pos);
  if (macro) locals[static_cast<size_t>(++level)] = args;
  frames.push_back(std::move(f));
  return true;
}

bool Controller::Impl::find_sequence(Frame& f, long n, SourcePosition& out) {
  const SeqKey key{f.file, f.program_start.offset, n};
  auto it = goto_cache.find(key);
  if (it != goto_cache.end()) {
    out = it->second;
    return true;
  }
  SourcePosition here = f.reader->position();
  std::string_view line;
  // Forward from here to the end of this program, then from its start.
  auto scan = [&](SourcePosition from, int64_t stop) {
    f.reader->seek(from);
    for (;;) {
      SourcePosition at = f.reader->position();
      if (stop >= 0 && at.offset >= stop) return false;
      if (f.reader->next(line) != LineReader::Status::Ok) return false;
      LineLabel lab = scan_label(line);
      if (lab.tape_mark && at.offset > 0) return false;
      if (lab.o >= 0) return false;  // the next program in the file begins
      if (lab.n == n) {
        out = at;
        return true;
      }
    }
  };
  bool found = scan(here, -1) || scan(f.program_start, here.offset);
  f.reader->seek(here);
  if (found) goto_cache[key] = out;
  return found;
}

bool Controller::Impl::skip_to_end(Frame& f, int id, int column) {
  std::vector<Diagnostic> scratch;
  Block b;
  std::string_view line;
  for (;;) {
    LineReader::Status st = f.reader->next(line);
    if (st != LineReader::Status::Ok) break;
    if (parse_block(line, f.reader->last_position().line, *f.file, b, scratch) &&
        b.kind == StatementKind::End && b.loop_id == id)
      return true;
    LineLabel lab = scan_label(line);
    if (lab.o >= 0 || lab.tape_mark) break;
  }
  return alarm(column, alarm::kMissingEnd, "WHILE ... DO" + std::to_string(id) + " has no END" + std::to_string(id));
}

bool Controller::Impl::flow_goto(long n, int column) {
  Frame& f = frames.back();
  if (n < 1 || n > 99999999)
    return alarm(column, alarm::kIllegalSequenceNumber, "GOTO " + std::to_string(n) + ": sequence number out of range 1..99999999");
  SourcePosition target;
  if (!find_sequence(f, n, target))
    return alarm(column, alarm::kSequenceNotFound, "sequence number N" + std::to_string(n) + " not found in this program");
  if (target.offset <= f.reader->last_position().offset && !count_loop(column)) return false;
  // Leaving a loop drops it; jumping within the loop body keeps it.
  while (!f.loops.empty()) {
    const Loop& l = f.loops.back();
    bool inside = target.offset > l.start.offset && (l.end_offset < 0 || target.offset <= l.end_offset);
    if (inside && l.end_offset < 0 && target.offset > f.reader->last_position().offset) {
      // End not known yet: find it to decide whether the target is inside.
      SourcePosition save = f.reader->position();
      std::vector<Diagnostic>* keep = diags;
      std::vector<Diagnostic> scratch;
      diags = &scratch;
      bool found = skip_to_end(f, l.id, column);
      int64_t end = f.reader->last_position().offset;
      diags = keep;
      f.reader->seek(save);
      if (found) f.loops.back().end_offset = end;
      inside = found && target.offset <= end;
    }
    if (inside) break;
    f.loops.pop_back();
  }
  f.reader->seek(target);
  return true;
}

bool Controller::Impl::ret(long seq, int column) {
  Frame& f = frames.back();
  if (frames.size() == 1) {  // M99 in the main program: back to its start (or to N seq)
    if (!count_loop(column)) return false;
    f.loops.clear();
    if (seq >= 0) return flow_goto(seq, column);
    f.reader->seek(f.program_start);
    return true;
  }
  if (--f.repeat > 0) {
    if (!count_loop(column)) return false;
    f.loops.clear();
    f.reader->seek(f.program_start);
    return true;
  }
  if (f.macro) {
    for (Value& v : locals[static_cast<size_t>(level)]) v = Value{0, true};
    --level;
  }
  release(f);
  frames.pop_back();
  if (seq >= 0) {
    Frame& caller = frames.back();
    SourcePosition target;
    if (!find_sequence(caller, seq, target))
      return alarm(column, alarm::kSequenceNotFound, "M99 P" + std::to_string(seq) + ": N" + std::to_string(seq) + " not found in the calling program");
    caller.loops.clear();
    caller.reader->seek(target);
  }
  return true;
}

// ------------------------------------------------------------------------

Controller::Controller(const kin::MachineModel& machine, offsets::Store& store, Options options,
                       ParameterAccess* parameters)
    : machine_(machine), store_(store), options_(std::move(options)), impl_(std::make_unique<Impl>(*this)) {
  if (!parameters) {
    impl_->default_params = std::make_unique<DefaultParameters>(machine);
    parameters = impl_->default_params.get();
  }
  impl_->params = parameters;
  impl_->g54_model = machine;
  if (store.axis_count() != machine.axis_count())
    throw std::invalid_argument("offsets store has " + std::to_string(store.axis_count()) +
                                " axes, machine has " + std::to_string(machine.axis_count()));
  q_ = kin::Joints::Zero(machine.axis_count());
  for (int i = 0; i < machine.axis_count(); ++i) q_(i) = machine.axes[static_cast<size_t>(i)].home;
  impl_->skip_work = q_;
  impl_->ax = machine.find_axis("X");
  impl_->ay = machine.find_axis("Y");
  impl_->az = machine.find_axis("Z");
  for (int k = 0; k < 26; ++k) {
    char l = static_cast<char>('A' + k);
    impl_->axis_of_letter[static_cast<size_t>(k)] = static_cast<int8_t>(machine.find_axis(std::string_view(&l, 1)));
  }
  impl_->locals.assign(static_cast<size_t>(options_.max_macro_levels) + 1, {});
  for (auto& lv : impl_->locals)
    for (Value& v : lv) v = Value{0, true};
}

Controller::~Controller() = default;

void Controller::attach_skip_sensor(SkipSensor* s) { impl_->skip_sensor = s; }
void Controller::attach_print_device(PrintDevice* d) { impl_->printer = d; }
void Controller::attach_program_library(ProgramLibrary* l) { impl_->library = l; }

// DPRNT formatting: sign only when negative, integer digits without leading
// zeros (No. 6001#1 PRT = 0 style), then b decimals rounded half away from
// zero; no decimal point when b = 0. A null variable prints as 0. A value
// with more integer digits than a is alarm PV0012 rather than a silently
// cut number.
bool Controller::Impl::dprnt(const Block& b) {
  if (!print_open) return alarm(b.statement_column, alarm::kDprnt, "DPRNT before POPEN: the output device is not open");
  std::string line;
  for (const PrintItem& it : b.print_items) {
    if (!it.is_var) {
      line.append(b.print_text, it.text_begin, it.text_len);
      continue;
    }
    Value v;
    if (!eval(b, it.expr, v)) return false;
    double x = v.null ? 0.0 : v.v;
    double scale = std::pow(10.0, it.dec_digits);
    double r = round_half_away(std::abs(x) * scale) / scale;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", static_cast<int>(it.dec_digits), r);
    const char* dot = std::strchr(buf, '.');
    size_t int_len = dot ? static_cast<size_t>(dot - buf) : std::strlen(buf);
    if (!std::isfinite(x) || int_len > it.int_digits)
      return alarm(it.column, alarm::kDprnt,
                   "DPRNT value " + std::string(buf) + " needs more than " + std::to_string(it.int_digits) +
                       " integer digits");
    if (x < 0 && r != 0.0) line += '-';
    line += buf;
  }
  ++c.summary_.printed_lines;
  if (printer) printer->print_line(line);
  return true;
}

kin::Joints Controller::work_position() const {
  return impl_->program_position(modal_, q_, impl_->frame);
}

kin::Joints Controller::work_origin() const { return impl_->origins(modal_, impl_->frame); }

double Controller::tool_length_mm() const {
  return impl_->length_for(modal_);
}

bool Controller::execute(const Block& b, const std::string& file, MotionSink& sink,
                         std::vector<Diagnostic>& diagnostics) {
  Impl& I = *impl_;
  I.diags = &diagnostics;
  I.current_file = I.intern(file);
  I.current_line = b.line;
  if (b.kind != StatementKind::Nc)
    return I.alarm(b.statement_column, alarm::kImproperMacroCommand, "macro statements need run_file");
  BlockPlan plan;
  if (!I.prepare(b, plan)) return false;
  I.commit(plan, sink);
  return true;
}

bool Controller::run_file(const std::string& path, MotionSink& sink, std::vector<Diagnostic>& diagnostics) {
  Impl& I = *impl_;
  I.diags = &diagnostics;
  for (Impl::Frame& old : I.frames) I.release(old);
  I.frames.clear();
  I.loop_count = 0;
  I.level = 0;
  I.since_clock = 0;
  I.run_start_s = options_.clock ? options_.clock() : 0.0;
  {
    std::vector<std::string> folders{std::filesystem::path(path).parent_path().string()};
    folders.insert(folders.end(), options_.program_path.begin(), options_.program_path.end());
    I.file_library.set_folders(std::move(folders));
  }
  {
    Impl::Frame f;
    I.current_file = nullptr;
    I.current_line = 0;
    if (!I.open_frame(I.intern(path), -1, f, 0)) {
      diagnostics.back().where.file = path;
      return false;
    }
    f.program_start = {0, 1};
    I.frames.push_back(std::move(f));
  }
  Block block;
  BlockPlan plan;
  std::string_view line;
  bool seen_content = false;  // of the current main program
  std::vector<bool> frame_seen(1, false);
  long since_progress = 0;
  for (;;) {
    Impl::Frame& f = I.frames.back();
    LineReader::Status st = f.reader->next(line);
    I.current_file = f.file;
    I.current_line = f.reader->last_position().line;
    if (st == LineReader::Status::TooLong) {
      I.current_line = f.reader->position().line;  // the line that does not fit
      return I.alarm(1, alarm::kBlockTooLong, "line longer than " + std::to_string(LineReader::kBufferSize) + " bytes");
    }
    if (st == LineReader::Status::IoError)
      return I.alarm(0, alarm::kProgramNotFound, std::string("read error: ") + std::strerror(errno));
    bool end_of_program = st == LineReader::Status::End;
    if (!end_of_program) {
      if (!parse_block(line, I.current_line, *f.file, block, diagnostics)) return false;
      if (block.tape_mark) {
        end_of_program = I.frames.size() == 1 ? seen_content : f.reader->last_position().offset > f.program_start.offset;
        if (!end_of_program) continue;
      } else if (block.program_number >= 0) {
        bool own_header = f.reader->position().offset == f.program_start.offset ||
                          (I.frames.size() == 1 && !seen_content);
        if (own_header) {
          I.current_o = block.program_number;
          if (I.frames.size() == 1) f.program_start = f.reader->position();
        } else {
          end_of_program = true;  // the next program in the file begins
        }
        if (!end_of_program && block.empty) continue;
      }
    }
    if (end_of_program) {
      if (I.frames.size() == 1) {
        if (!summary_.ended_by_m30)
          I.warn(0, "program ended without M02/M30");
        break;
      }
      std::string msg = "O";
      msg += std::to_string(f.program_number);
      msg += " ended without M99; returning";
      I.warn(0, std::move(msg));
      if (!I.ret(-1, 0)) return false;
      continue;
    }
    if (block.skip_level > 0 && options_.block_skip[static_cast<size_t>(block.skip_level)]) continue;
    if (block.n_number >= 0) I.current_n = block.n_number;
    if (block.empty) continue;
    if (I.frames.size() == 1) seen_content = true;
    ++summary_.blocks;
    if (!I.check_clock(1)) return false;
    if (options_.progress && ++since_progress >= 65536) {
      since_progress = 0;
      options_.progress(I.frames.front().reader->consumed(), I.frames.front().reader->size());
    }
    switch (block.kind) {
      case StatementKind::Assign:
      case StatementKind::IfThen: {
        if (block.kind == StatementKind::IfThen) {
          Value cond;
          if (!I.eval(block, block.cond, cond)) return false;
          if (cond.v == 0.0 || cond.null) continue;
        }
        int n = 0;
        if (!I.eval_index(block, block.lhs, block.statement_column, n)) return false;
        Value v;
        if (!I.eval(block, block.rhs, v)) return false;
        if (n == 3000) {
          int code = static_cast<int>(round_half_away(v.v));
          if (v.null || code < 0 || code > 999)
            return I.alarm(block.statement_column, alarm::kArgumentOutOfRange, "#3000 alarm number must be 0..999");
          std::string msg = block.first_comment.empty() ? "user macro alarm" : block.first_comment;
          return I.alarm(block.statement_column, ("MC" + std::to_string(3000 + code)).c_str(), msg);
        }
        if (!I.write_var(n, v, block.statement_column)) return false;
        continue;
      }
      case StatementKind::IfGoto:
      case StatementKind::Goto: {
        if (block.kind == StatementKind::IfGoto) {
          Value cond;
          if (!I.eval(block, block.cond, cond)) return false;
          if (cond.v == 0.0 || cond.null) continue;
        }
        Value t;
        if (!I.eval(block, block.target, t)) return false;
        if (!I.flow_goto(static_cast<long>(round_half_away(t.v)), block.statement_column)) return false;
        continue;
      }
      case StatementKind::While: {
        for (const Impl::Loop& l : f.loops)
          if (l.id == block.loop_id && l.start.offset != f.reader->last_position().offset)
            return I.alarm(block.statement_column, alarm::kIllegalLoopNumber,
                           "DO" + std::to_string(block.loop_id) + " is already open (nested loops need different numbers)");
        bool go = true;
        if (block.cond >= 0) {
          Value cond;
          if (!I.eval(block, block.cond, cond)) return false;
          go = !(cond.v == 0.0 || cond.null);
        }
        if (go) {
          if (f.loops.size() >= 3 && f.loops.back().start.offset != f.reader->last_position().offset)
            return I.alarm(block.statement_column, alarm::kIllegalLoopNumber, "loops nested deeper than 3");
          if (f.loops.empty() || f.loops.back().start.offset != f.reader->last_position().offset)
            f.loops.push_back(Impl::Loop{block.loop_id, f.reader->last_position(), -1});
        } else {
          if (!f.loops.empty() && f.loops.back().start.offset == f.reader->last_position().offset) f.loops.pop_back();
          if (!I.skip_to_end(f, block.loop_id, block.statement_column)) return false;
        }
        continue;
      }
      case StatementKind::End: {
        if (f.loops.empty() || f.loops.back().id != block.loop_id)
          return I.alarm(block.statement_column, alarm::kMissingEnd,
                         "END" + std::to_string(block.loop_id) + " without a matching WHILE ... DO" + std::to_string(block.loop_id));
        f.loops.back().end_offset = f.reader->last_position().offset;
        if (!I.count_loop(block.statement_column)) return false;
        f.reader->seek(f.loops.back().start);
        continue;
      }
      case StatementKind::Popen:
        I.print_open = true;
        if (I.printer) I.printer->open();
        continue;
      case StatementKind::Pclos:
        if (I.print_open && I.printer) I.printer->close();
        I.print_open = false;
        continue;
      case StatementKind::Dprnt:
        if (!I.dprnt(block)) return false;
        continue;
      case StatementKind::Nc: break;
    }
    // NC block: G65 / M98 / M99 are program flow, the rest is a transaction.
    if (!I.prepare(block, plan)) return false;
    if (options_.max_motions > 0 && summary_.motions + plan.motion_count > options_.max_motions)
      return I.alarm(1, alarm::kMotionLimit,
                     "motion limit of " + std::to_string(options_.max_motions) +
                         " reached (Options::max_motions, pivot run --max-motions)");
    const ResolvedWord* pw = nullptr;
    const ResolvedWord* lw = nullptr;
    bool g65 = false, m98 = false, m99 = false;
    int flow_col = 0;
    for (const ResolvedWord& w : I.words) {
      if (w.letter == 'P') pw = &w;
      if (w.letter == 'L') lw = &w;
      if (w.letter == 'G' && std::abs(w.value - 65.0) < 1e-9) { g65 = true; flow_col = w.column; }
      if (w.letter == 'M' && std::lround(w.value) == 98) { m98 = true; flow_col = w.column; }
      if (w.letter == 'M' && std::lround(w.value) == 99) { m99 = true; flow_col = w.column; }
    }
    if (g65 || m98) {
      if (!pw) return I.alarm(flow_col, alarm::kProgramNotFound, std::string(g65 ? "G65" : "M98") + " needs P (program number)");
      long prog = std::lround(pw->value), repeat = 1;
      if (lw) repeat = std::lround(lw->value);
      else if (m98 && prog > 9999 && !pw->from_expr) { repeat = prog / 10000; prog %= 10000; }  // M98 P LLLLPPPP
      if (prog < 1 || prog > 99999999 || (pw->has_decimal && !pw->from_expr))
        return I.alarm(pw->column, alarm::kProgramNotFound, "bad program number P");
      if (repeat < 0 || repeat > 9999) return I.alarm(lw ? lw->column : pw->column, alarm::kIllegalArgument, "repeat count L out of range 0..9999");
      I.commit(plan, sink);
      if (repeat == 0) continue;
      if (!I.call(block, prog, repeat, g65, flow_col)) return false;
      continue;
    }
    I.commit(plan, sink);
    if (m99) {
      long seq = pw ? std::lround(pw->value) : -1;
      if (!I.ret(seq, flow_col)) return false;
      continue;
    }
    if (plan.end_program) {
      summary_.ended_by_m30 = true;
      break;
    }
  }
  if (options_.progress) options_.progress(I.frames.front().reader->size(), I.frames.front().reader->size());
  return true;
}

std::string gcode_name(int code10) {
  char buf[16];
  if (code10 % 10 == 0) std::snprintf(buf, sizeof buf, "G%02d", code10 / 10);
  else std::snprintf(buf, sizeof buf, "G%02d.%d", code10 / 10, code10 % 10);
  return buf;
}

std::string Controller::machine_hint(const std::string& program_path) {
  std::ifstream in(program_path);
  std::string line;
  for (int k = 0; k < 50 && std::getline(in, line); ++k) {
    std::string up;
    for (char ch : line) up += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    size_t at = up.find("(MACHINE");
    if (at == std::string::npos) continue;
    size_t start = at + 8;
    while (start < line.size() && (line[start] == ' ' || line[start] == ':' || line[start] == '=')) ++start;
    size_t end = line.find(')', start);
    if (end == std::string::npos) continue;
    std::string name = line.substr(start, end - start);
    while (!name.empty() && name.back() == ' ') name.pop_back();
    if (!name.empty()) return name;
  }
  return {};
}

}  // namespace pivot::interp

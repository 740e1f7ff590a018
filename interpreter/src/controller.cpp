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
#include <optional>

#include "pivot/interp/alarms.hpp"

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
    // known Fanuc codes not simulated (yet)
    {50, 0, false},  {51, 0, false},  {71, 0, false},  {101, 0, false}, {121, 0, false},
    {130, 0, false}, {150, 0, false}, {160, 0, false}, {220, 0, false}, {230, 0, false},
    {270, 0, false}, {290, 0, false}, {300, 0, false}, {310, 0, false}, {330, 0, false},
    {410, 7, false}, {420, 7, false}, {431, 8, false}, {434, 8, false}, {435, 8, false},
    {450, 0, false}, {460, 0, false}, {470, 0, false}, {480, 0, false}, {500, 0, false},
    {510, 0, false}, {511, 0, false}, {531, 0, false}, {536, 0, false}, {542, 14, false},
    {600, 0, false}, {660, 0, false}, {661, 0, false}, {670, 0, false}, {682, 16, false},
    {683, 16, false}, {684, 16, false}, {730, 9, false}, {740, 9, false}, {760, 9, false},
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


// One block, fully evaluated and checked; nothing applied yet.
struct BlockPlan {
  ModalState modal;
  kin::Joints q;
  std::array<double, offsets::kMaxAxes> g52{}, g92{};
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
};

}  // namespace

// ------------------------------------------------------------------------
struct Controller::Impl {
  Controller& c;
  explicit Impl(Controller& owner) : c(owner) {}

  // machine axis indices of X, Y, Z (-1 if absent) and of every letter
  int ax = -1, ay = -1, az = -1;
  std::array<int8_t, 26> axis_of_letter{};

  std::array<double, offsets::kMaxAxes> g52{}, g92{};
  double time_s = 0.0;
  double timer_offset_ms = 0.0;
  long parts = 0;
  long loop_count = 0;

  // macro locals: level 0 (main) .. max_macro_levels
  std::vector<std::array<Value, 33>> locals;
  int level = 0;

  // skip position (G31, later issues)
  kin::Joints skip_q;

  std::deque<std::string> files;  // stable storage for file names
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
  // Work-frame origin per axis (work offset + external + G52 + G92), cached
  // for the frame being planned: load_origins() whenever one of them changes.
  std::array<double, offsets::kMaxAxes> org{};
  void load_origins(const ModalState& m, const std::array<double, offsets::kMaxAxes>& s52,
                    const std::array<double, offsets::kMaxAxes>& s92) {
    const offsets::AxisValues& w = c.store_.work(m.work_index);
    const offsets::AxisValues& e = c.store_.work(offsets::kExternal);
    for (size_t i = 0; i < offsets::kMaxAxes; ++i) org[i] = w[i] + e[i] + s52[i] + s92[i];
  }
  double origin(int axis, const ModalState&, const std::array<double, offsets::kMaxAxes>&,
                const std::array<double, offsets::kMaxAxes>&) const {
    return org[static_cast<size_t>(axis)];
  }
  double tool_offset(int axis, const ModalState& m) const {
    if (axis != az || m.length == 490 || m.h == 0) return 0.0;
    double l = c.store_.tool(m.h).length_mm();
    return m.length == 440 ? -l : l;
  }
  // machine -> work (per axis, no rotation)
  double to_work(int axis, double q, const ModalState& m,
                 const std::array<double, offsets::kMaxAxes>& s52,
                 const std::array<double, offsets::kMaxAxes>& s92) const {
    return q - origin(axis, m, s52, s92) - tool_offset(axis, m);
  }
  double to_machine(int axis, double w, const ModalState& m,
                    const std::array<double, offsets::kMaxAxes>& s52,
                    const std::array<double, offsets::kMaxAxes>& s92) const {
    return w + origin(axis, m, s52, s92) + tool_offset(axis, m);
  }
  Eigen::Vector3d work_origin(const ModalState& m, const std::array<double, offsets::kMaxAxes>& s52,
                              const std::array<double, offsets::kMaxAxes>& s92) const {
    Eigen::Vector3d o = Eigen::Vector3d::Zero();
    if (ax >= 0) o.x() = origin(ax, m, s52, s92);
    if (ay >= 0) o.y() = origin(ay, m, s52, s92);
    if (az >= 0) o.z() = origin(az, m, s52, s92);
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
  kin::Joints program_position(const ModalState& m, const kin::Joints& q,
                               const std::array<double, offsets::kMaxAxes>& s52,
                               const std::array<double, offsets::kMaxAxes>& s92) const {
    kin::Joints p(q.size());
    for (int i = 0; i < q.size(); ++i) p(i) = to_work(i, q(i), m, s52, s92);
    rotate(m, p, -1.0);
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
    mo.tool_length_mm = (p.modal.length == 490 || p.modal.h == 0) ? 0.0 : std::abs(tool_offset(az, p.modal));
    mo.work_origin_mm = work_origin(p.modal, p.g52, p.g92);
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
  // program number -> (file, position after its O line)
  struct ProgramLocation { std::string file; SourcePosition pos; };
  std::unordered_map<std::string, std::unordered_map<long, SourcePosition>> program_index;
  std::unordered_map<int64_t, SourcePosition> goto_cache;  // key: frame-start ^ n

  bool open_frame(const std::string& path, long program, Frame& f, int column);
  bool find_program(long number, std::string& path, SourcePosition& pos);
  bool index_file(const std::string& path);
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
  load_origins(m, g52, g92);
  kin::Joints wp = program_position(m, c.q_, g52, g92);
  if (auto v = axis_var(5000, [&](int a) { return in_units(a, wp(a)); })) return *v;
  if (auto v = axis_var(5020, [&](int a) { return in_units(a, c.q_(a)); })) return *v;
  if (auto v = axis_var(5040, [&](int a) { return in_units(a, wp(a)); })) return *v;
  if (auto v = axis_var(5060, [&](int a) { return in_units(a, skip_q(a)); })) return *v;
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
  if (!std::isfinite(r)) return alarm(nd.column, "PS0111", "calculated value overflows");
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
  p.g52 = g52;
  p.g92 = g92;
  p.motion_count = 0;
  p.work_write_count = 0;
  p.has_tool_write = false;
  p.end_program = p.m30 = false;
  if (!resolve_words(b)) return false;
  load_origins(c.modal_, g52, g92);

  const ResolvedWord* by_letter[26] = {};
  const ResolvedWord* axis_word[kin::kMaxAxes] = {};
  int group_code[17];
  int group_col[17];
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
      if (m_count == 3) return alarm(w.column, "PS0009", "more than three M codes in one block");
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
                   std::string(what) + " " + std::to_string(static_cast<long>(r)) + " out of range " +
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
    load_origins(m, p.g52, p.g92);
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
  if (group_code[8] >= 0) m.length = group_code[8];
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

  if (group_code[16] >= 0) {
    if (group_code[16] == 690) {
      m.rotation = 690;
    } else {
      int pa = m.plane == 170 ? ax : m.plane == 180 ? az : ay;
      int pb = m.plane == 170 ? ay : m.plane == 180 ? ax : az;
      if (pa < 0 || pb < 0)
        return alarm(group_col[16], alarm::kIllegalPlaneAxis, "G68 plane axes are not on this machine");
      const ResolvedWord* rw = word('R');
      kin::Joints cur = program_position(m, p.q, p.g52, p.g92);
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
    case 100: {
      const ResolvedWord* lw = word('L');
      const ResolvedWord* pw = word('P');
      if (!lw) return alarm(g0_col, alarm::kIllegalG10, "G10 needs L (2, 20, 1, 10-13)");
      long l = 0;
      if (!int_word(lw, "G10 L", 0, 99, l)) return false;
      bool inc = m.distance == 910;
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
        if (axis_word[i]) p.g52[static_cast<size_t>(i)] = axis_value(i, *axis_word[i], m);
      load_origins(m, p.g52, p.g92);
      return true;
    }
    case 920: {
      for (int i = 0; i < c.machine_.axis_count(); ++i) {
        if (!axis_word[i]) continue;
        double w = to_work(i, p.q(i), m, p.g52, p.g92);
        p.g92[static_cast<size_t>(i)] += w - axis_value(i, *axis_word[i], m);
      }
      load_origins(m, p.g52, p.g92);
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
      kin::Joints prog = program_position(m, p.q, p.g52, p.g92);
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) {
          double v = axis_value(i, *axis_word[i], m);
          prog(i) = m.distance == 910 ? prog(i) + v : v;
        }
      rotate(m, prog, 1.0);
      kin::Joints mid = p.q;
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) mid(i) = to_machine(i, prog(i), m, p.g52, p.g92);
      if (!plan_motion(p, 0, mid, nullptr, nullptr, nullptr, nullptr, g0_col)) return false;
      kin::Joints home = mid;
      for (int i = 0; i < c.machine_.axis_count(); ++i)
        if (axis_word[i]) home(i) = c.machine_.axes[static_cast<size_t>(i)].home;
      return plan_motion(p, 0, home, nullptr, nullptr, nullptr, nullptr, g0_col);
    }
    default: break;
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
  kin::Joints prog = program_position(m, p.q, p.g52, p.g92);
  for (int i = 0; i < c.machine_.axis_count(); ++i) {
    if (!axis_word[i]) continue;
    double v = axis_value(i, *axis_word[i], m);
    prog(i) = m.distance == 910 ? prog(i) + v : v;
  }
  rotate(m, prog, 1.0);
  kin::Joints target(prog.size());
  for (int i = 0; i < prog.size(); ++i) target(i) = to_machine(i, prog(i), m, p.g52, p.g92);
  int col = words.empty() ? 1 : words.front().column;
  if (arc && !iw && !jw && !kw && !rw)
    return alarm(group_col[1] > 0 ? group_col[1] : col, alarm::kNoCircleRadius, "G02/G03 needs I/J/K or R; none given");
  return plan_motion(p, m.motion, target, iw, jw, kw, rw, col);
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
  g52 = p.g52;
  g92 = p.g92;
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
// Program flow

bool Controller::Impl::index_file(const std::string& path) {
  if (program_index.count(path)) return true;
  LineReader r;
  if (!r.open(path)) return false;
  auto& idx = program_index[path];
  std::string_view line;
  while (r.next(line) == LineReader::Status::Ok) {
    LineLabel lab = scan_label(line);
    if (lab.o >= 0 && !idx.count(lab.o)) idx[lab.o] = r.position();
  }
  return true;
}

bool Controller::Impl::find_program(long number, std::string& path, SourcePosition& pos) {
  const std::string& here = *frames.back().file;
  if (index_file(here)) {
    auto& idx = program_index[here];
    auto it = idx.find(number);
    if (it != idx.end()) {
      path = here;
      pos = it->second;
      return true;
    }
  }
  std::vector<std::string> dirs;
  dirs.push_back(std::filesystem::path(*frames.front().file).parent_path().string());
  for (const std::string& d : c.options_.program_path) dirs.push_back(d);
  char digits[16];
  std::snprintf(digits, sizeof digits, "%04ld", number);
  std::string plain = std::to_string(number);
  for (const std::string& d : dirs) {
    std::filesystem::path dir = d.empty() ? std::filesystem::path(".") : std::filesystem::path(d);
    std::string o4 = "O";
    o4 += digits;
    std::string o = "O";
    o += plain;
    for (const std::string& name : {o4 + ".nc", o4 + ".NC", o4, o + ".nc", plain + ".nc"}) {
      std::filesystem::path f = dir / name;
      std::error_code ec;
      if (!std::filesystem::is_regular_file(f, ec)) continue;
      path = f.string();
      if (!index_file(path)) continue;
      auto& idx = program_index[path];
      auto it = idx.find(number);
      pos = it != idx.end() ? it->second : SourcePosition{0, 1};
      return true;
    }
  }
  return false;
}

bool Controller::Impl::open_frame(const std::string& path, long program, Frame& f, int column) {
  f.reader = std::make_unique<LineReader>();
  if (!f.reader->open(path))
    return alarm(column, alarm::kProgramNotFound, "cannot open " + path + ": " + std::strerror(errno));
  files.push_back(path);
  f.file = &files.back();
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
  std::string path;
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
  int64_t key = (f.program_start.offset * 1000003) ^ n ^ (reinterpret_cast<intptr_t>(f.file) << 20);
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

Controller::Controller(const kin::MachineModel& machine, offsets::Store& store, Options options)
    : machine_(machine), store_(store), options_(std::move(options)), impl_(std::make_unique<Impl>(*this)) {
  if (store.axis_count() != machine.axis_count())
    throw std::invalid_argument("offsets store has " + std::to_string(store.axis_count()) +
                                " axes, machine has " + std::to_string(machine.axis_count()));
  q_ = kin::Joints::Zero(machine.axis_count());
  for (int i = 0; i < machine.axis_count(); ++i) q_(i) = machine.axes[static_cast<size_t>(i)].home;
  impl_->skip_q = q_;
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

kin::Joints Controller::work_position() const {
  impl_->load_origins(modal_, impl_->g52, impl_->g92);
  return impl_->program_position(modal_, q_, impl_->g52, impl_->g92);
}

double Controller::tool_length_mm() const {
  return impl_->az < 0 ? 0.0 : std::abs(impl_->tool_offset(impl_->az, modal_));
}

bool Controller::execute(const Block& b, const std::string& file, MotionSink& sink,
                         std::vector<Diagnostic>& diagnostics) {
  Impl& I = *impl_;
  I.diags = &diagnostics;
  I.files.push_back(file);
  I.current_file = &I.files.back();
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
  I.frames.clear();
  I.loop_count = 0;
  I.level = 0;
  {
    Impl::Frame f;
    I.current_file = nullptr;
    I.current_line = 0;
    if (!I.open_frame(path, -1, f, 0)) {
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
      case StatementKind::Nc: break;
    }
    // NC block: G65 / M98 / M99 are program flow, the rest is a transaction.
    if (!I.prepare(block, plan)) return false;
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

// `pivot params ...` (see params_cli.hpp): printing, exit codes and the
// system clock for the parameter store, which itself does none of these.

#include "pivot/app/params_cli.hpp"
#include "pivot/app/store_lock.hpp"

#include "pivot/post/post.hpp"

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "pivot/app/run.hpp"
#include "pivot/machines/config.hpp"
#include "pivot/machines/hybrid.hpp"
#include "pivot/offsets/store.hpp"
#include "pivot/params/store.hpp"

namespace pivot::app {

namespace {

namespace fs = std::filesystem;

constexpr int kOk = 0, kInput = 1, kUsage = 2, kBeyond = 3;
constexpr int kPageSize = 15;  // --page N shows No. N .. N+14 (the P1970x page is 19700-19714)

void print(std::ostream& err, const std::vector<Diagnostic>& ds) {
  for (const Diagnostic& d : ds) err << format(d) << '\n';
}

std::string value_text(int number, double v) {
  const params::Definition* d = params::find(number);
  return d ? params::format_value(*d, v) : fmt::format("{}", v);
}

std::string vec_text(const Eigen::Vector3d& v) {
  return fmt::format("({}, {}, {})", v.x() + 0.0, v.y() + 0.0, v.z() + 0.0);
}

// Loads --machine into `out`; returns an exit code (kOk on success).
int load_machine(const std::string& arg, const fs::path& near, std::optional<machines::MachineConfig>& out,
                 std::ostream& err) {
  const fs::path path = resolve_machine(arg, near);
  if (path.empty()) {
    err << "error: machine '" << arg << "' not found (a path, or a name in machines/)\n";
    return kUsage;
  }
  machines::LoadResult lr;
  if (machines::machine_kind(path) == machines::kHybridKind) {  // as pivot run sees it (docs/hybrid.md)
    const machines::HybridLoadResult h = machines::load_hybrid(path);
    lr.diagnostics = h.diagnostics;
    if (h.config) lr.config = machines::run_config(*h.config, h.config->nominal).config;
  } else {
    lr = machines::load(path);
  }
  print(err, lr.diagnostics);
  if (!lr.config) return kInput;
  out = std::move(lr.config);
  return kOk;
}

void warn_mismatches(const params::Store& p, const machines::MachineConfig& m, const std::string& file,
                     std::ostream& err) {
  for (const std::string& msg : params::machine_mismatches(p, m.nominal)) err << file << ": warning: " << msg << '\n';
}

// Opens --params: loads it, or, when it does not exist, builds it from
// --machine and saves it. Loads the machine too when one is given.
int open_params(const ParamsRequest& r, const std::string& time, params::Store& store,
                std::optional<machines::MachineConfig>& machine, std::ostream& err) {
  if (!r.machine.empty()) {
    if (int code = load_machine(r.machine, r.params, machine, err); code != kOk) return code;
  }
  std::error_code ec;
  std::vector<Diagnostic> diags;
  if (fs::exists(r.params, ec)) {
    const bool ok = store.load(r.params, diags);
    print(err, diags);
    if (!ok) return kInput;
    if (machine) warn_mismatches(store, *machine, r.params, err);
    return kOk;
  }
  if (!machine) {
    err << r.params << ": error: no such parameter file; give --machine M to create it from a machine file\n";
    return kInput;
  }
  params::Source src;
  src.where = "machine file";
  src.time = time;
  store = params::Store::from_machine(machine->nominal, src);
  const bool ok = store.save(r.params, diags);
  print(err, diags);
  if (!ok) return kInput;
  err << r.params << ": note: created from machine '" << machine->name << "' (" << machine->source.string()
      << "), PWE off\n";
  return kOk;
}

int save(params::Store& store, const std::string& file, std::ostream& err) {
  std::vector<Diagnostic> diags;
  const bool ok = store.save(file, diags);
  print(err, diags);
  return ok ? kOk : kInput;
}

// ---- show ------------------------------------------------------------------

int show(const ParamsRequest& r, const std::string& time, std::ostream& out, std::ostream& err) {
  params::Store store;
  std::optional<machines::MachineConfig> machine;
  if (int code = open_params(r, time, store, machine, err); code != kOk) return code;
  out << fmt::format("{}: PWE {} ({})\n", r.params, store.pwe() ? 1 : 0,
                     store.pwe() ? "parameter write enable ON: protected parameters may be written"
                                 : "protected parameters are locked");
  out << "bit parameters: 8 digits, #0 first\n";
  out << fmt::format("{:>6}  {:<20} {:<7} {:<9} {}\n", "No.", "value", "unit", "protected", "name");
  int shown = 0;
  for (const params::Definition& d : params::definitions()) {
    if (r.page > 0 && (d.number < r.page || d.number >= r.page + kPageSize)) continue;
    ++shown;
    out << fmt::format("{:>6}  {:<20} {:<7} {:<9} {}\n", d.number, params::format_value(d, store.value(d.number)),
                       d.unit, d.is_protected ? "yes" : "", d.name);
  }
  if (shown == 0) {
    err << fmt::format("error: --page {}: no parameters in No. {}..{}\n", r.page, r.page, r.page + kPageSize - 1);
    return kInput;
  }
  return kOk;
}

// ---- set -------------------------------------------------------------------

struct Assignment {
  int number = 0;
  int bit = -1;
  std::string value;
};

// "N=VALUE" or "N#BIT=VALUE"; nullopt when malformed.
std::optional<Assignment> parse_assignment(const std::string& s) {
  const size_t eq = s.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == s.size()) return std::nullopt;
  std::string lhs = s.substr(0, eq);
  Assignment a;
  a.value = s.substr(eq + 1);
  if (const size_t hash = lhs.find('#'); hash != std::string::npos) {
    const std::string b = lhs.substr(hash + 1);
    if (b.size() != 1 || b[0] < '0' || b[0] > '9') return std::nullopt;
    a.bit = b[0] - '0';
    lhs = lhs.substr(0, hash);
  }
  if (lhs.empty() || lhs.size() > 9 || lhs.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  a.number = std::stoi(lhs);
  return a;
}

int set(const ParamsRequest& r, const std::string& time, std::ostream& out, std::ostream& err) {
  std::vector<Assignment> list;
  for (const std::string& s : r.assignments) {
    std::optional<Assignment> a = parse_assignment(s);
    if (!a) {
      err << "error: '" << s << "': expected N=VALUE or N#BIT=0|1, e.g. 19700=-299.998 or 3401#0=1\n";
      return kUsage;
    }
    list.push_back(*a);
  }
  params::Store store;
  std::optional<machines::MachineConfig> machine;
  if (int code = open_params(r, time, store, machine, err); code != kOk) return code;
  const params::Store before = store;
  params::Source src;
  src.where = "CLI params set";
  src.time = time;
  // `params set` edits values; switching PWE is its own step (params
  // unlock / lock, the setting screen), so set writes as a tool: 8000#0 is
  // refused and a protected value needs PWE on already.
  src.origin = params::Origin::Tool;
  // All or nothing: the first refusal leaves the values as they were; the
  // refused attempt itself is logged.
  for (const Assignment& a : list) {
    const params::Definition* d = params::find(a.number);
    params::WriteStatus st = params::WriteStatus::UnknownNumber;
    if (d) {
      double v = 0;
      if (a.bit >= 0) {
        if (a.value != "0" && a.value != "1") {
          st = params::WriteStatus::OutOfRange;
        } else {
          v = a.value == "1" ? 1 : 0;
          st = store.set(a.number, v, src, a.bit);
        }
      } else if (std::optional<double> pv = params::parse_value(*d, a.value)) {
        st = store.set(a.number, *pv, src);
      } else {
        err << fmt::format(
            "error: No. {}: bad value '{}' (expected {})\n", a.number, a.value,
            d->type == params::Type::Bit ? "8 binary digits, #0 first, e.g. 01000000" : params::range_text(*d));
        return kInput;
      }
    }
    if (st != params::WriteStatus::Ok) {
      err << "error: " << params::Store::explain(st, a.number) << '\n';
      if (st == params::WriteStatus::Locked || st == params::WriteStatus::OperatorOnly) {
        // Log the refused attempt, nothing else: the values as loaded plus
        // the one refused write (which changes nothing).
        const params::AuditEntry refused = store.audit().back();
        store = before;
        store.record_refused(refused);
        std::vector<Diagnostic> log_diags;
        if (!store.save(r.params, log_diags)) print(err, log_diags);
      }
      return kInput;
    }
  }
  const std::vector<int> changed = params::Store::differences(before, store);
  const bool pwe_changed = before.pwe() != store.pwe();  // a write of 8000#0
  if (changed.empty() && !pwe_changed) {
    out << "no change\n";
    return kOk;
  }
  if (int code = save(store, r.params, err); code != kOk) return code;
  if (pwe_changed) out << fmt::format("PWE: {} -> {}\n", before.pwe() ? 1 : 0, store.pwe() ? 1 : 0);
  for (int n : changed)
    out << fmt::format("No. {}: {} -> {}\n", n, value_text(n, before.value(n)), value_text(n, store.value(n)));
  return kOk;
}

// ---- accept ----------------------------------------------------------------

// A protected page changed outside pivot (a text editor) fails every load
// until an operator accepts it; the acceptance is logged and the file sealed.
int accept(const ParamsRequest& r, const std::string& time, std::ostream& out, std::ostream& err) {
  params::LoadOptions lo;
  lo.accept_outside_edit = true;
  lo.accepted_by = params::Source{"CLI params accept", time, params::Origin::Operator};
  params::Store store;
  std::vector<Diagnostic> diags;
  if (!store.load(r.params, diags, lo)) {
    print(err, diags);
    return kInput;
  }
  if (store.integrity() != params::Integrity::Accepted) {
    out << r.params << ": the protected page matches its seal; nothing to accept\n";
    return kOk;
  }
  if (int code = save(store, r.params, err); code != kOk) return code;
  out << r.params << ": outside change of the protected page accepted (logged) and sealed\n";
  return kOk;
}

// ---- unlock / lock ---------------------------------------------------------

int pwe(const ParamsRequest& r, const std::string& time, bool on, std::ostream& out, std::ostream& err) {
  params::Store store;
  std::optional<machines::MachineConfig> machine;
  if (int code = open_params(r, time, store, machine, err); code != kOk) return code;
  if (store.pwe() == on) {
    out << "PWE already " << (on ? "on" : "off") << '\n';
    return kOk;
  }
  params::Source src;
  src.where = "CLI";
  src.time = time;
  src.origin = params::Origin::Operator;  // the setting screen's PWE switch
  (void)store.set_pwe(on, src);
  if (int code = save(store, r.params, err); code != kOk) return code;
  out << (on ? "PWE on: protected parameters may be written; turn it off again with 'pivot params lock'\n"
             : "PWE off: protected parameters are locked\n");
  return kOk;
}

// ---- diff, log ---------------------------------------------------------------

int diff(const ParamsRequest& r, std::ostream& out, std::ostream& err) {
  params::Store a, b;
  std::vector<Diagnostic> diags;
  const bool ok_a = a.load(r.params, diags);
  const bool ok_b = b.load(r.other, diags);
  print(err, diags);
  if (!ok_a || !ok_b) return kInput;
  int count = 0;
  if (a.pwe() != b.pwe()) {
    ++count;
    out << fmt::format("PWE     A {}  B {}\n", a.pwe() ? 1 : 0, b.pwe() ? 1 : 0);
  }
  for (int n : params::Store::differences(a, b)) {
    ++count;
    const params::Definition* d = params::find(n);
    out << fmt::format("No. {:<5} A {:<20} B {:<20} {:<7} {}\n", n, value_text(n, a.value(n)),
                       value_text(n, b.value(n)), d->unit, d->name);
  }
  out << (count == 0 ? std::string("no differences\n") : fmt::format("{} difference(s)\n", count));
  return kOk;
}

int print_log(const ParamsRequest& r, std::ostream& out, std::ostream& err) {
  const std::string file = r.params + ".log";
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    err << file << ": error: cannot open the audit log (it is written by the first save)\n";
    return kInput;
  }
  out << in.rdbuf();
  return kOk;
}

// ---- check-pivots ------------------------------------------------------------

int check_pivots(const ParamsRequest& r, const std::string& time, std::ostream& out, std::ostream& err) {
  const std::optional<int> work = offsets::Store::parse_work_name(r.work);
  if (!work) {
    err << "error: --work '" << r.work << "': expected EXT, G54..G59 or G54.1 P1..P48\n";
    return kUsage;
  }
  params::Store store;
  std::optional<machines::MachineConfig> machine;
  if (int code = open_params(r, time, store, machine, err); code != kOk) return code;
  const kin::MachineModel& m = machine->nominal;
  const std::optional<params::TablePivot> tp = params::table_pivot(store, m);
  if (!tp) {
    err << "error: check-pivots compares the G54 pivot of a table-table machine with its P1970x page; machine '"
        << machine->name << "' is " << post::machine_kind_name(m.kind) << '\n';
    return kInput;
  }
  const int axes[3] = {m.find_axis("X"), m.find_axis("Y"), m.find_axis("Z")};
  for (int i = 0; i < 3; ++i) {
    if (axes[i] < 0) {
      err << "error: machine '" << machine->name << "' has no "
          << "XYZ"[i] << " axis for the work offset\n";
      return kInput;
    }
  }
  offsets::Store off = interp::make_store(m);
  std::vector<Diagnostic> diags;
  const bool ok = off.load(r.offsets, diags);
  print(err, diags);
  if (!ok) return kInput;
  const offsets::AxisValues& w = off.work(*work);
  const Eigen::Vector3d g54(w[static_cast<size_t>(axes[0])], w[static_cast<size_t>(axes[1])],
                            w[static_cast<size_t>(axes[2])]);
  const Eigen::Vector3d d_um = (g54 - tp->pivot) * 1000.0;

  const std::string work_name = offsets::Store::work_name(*work);
  const kin::Axis* rot[2] = {nullptr, nullptr};
  for (int i : m.table_chain) {
    const kin::Axis& a = m.axes[static_cast<size_t>(i)];
    if (a.type != kin::AxisType::Rotary) continue;
    if (!rot[0])
      rot[0] = &a;
    else if (!rot[1])
      rot[1] = &a;
  }
  out << fmt::format("machine {} (table-table); {} from {}; P1970x page from {}; tolerance {:.1f} um\n", machine->name,
                     work_name, r.offsets, r.params, r.tol_mm * 1000.0);
  out << fmt::format("1st rotary {} (No. 19700-19702):         line through {} along {}\n", rot[0]->name,
                     vec_text(tp->first_point), vec_text(tp->first_direction));
  out << fmt::format("2nd rotary {} (No. 19700-19702 + 19703-19705): line through {} along {}\n", rot[1]->name,
                     vec_text(tp->second_point), vec_text(tp->second_direction));
  if (tp->gap_mm > 0) out << fmt::format("the two P1970x lines miss each other by {:.1f} um\n", tp->gap_mm * 1000.0);
  out << fmt::format("P1970x pivot: the point of the {} line nearest the {} line\n", rot[1]->name, rot[0]->name);
  out << fmt::format("{:<4} {:>14} {:>14} {:>16}\n", "axis", work_name + " mm", "P1970x mm", work_name + "-P1970x um");
  bool beyond = false;
  std::string which;
  for (int i = 0; i < 3; ++i) {
    const bool bad = std::abs(d_um(i)) > r.tol_mm * 1000.0;
    beyond = beyond || bad;
    if (bad) which += "XYZ"[i];
    out << fmt::format("{:<4} {:>14.6f} {:>14.6f} {:>16.1f}{}\n", "XYZ"[i], g54(i), tp -> pivot(i) + 0.0, d_um(i) + 0.0,
                       bad ? "  BEYOND" : "");
  }
  if (beyond) {
    out << fmt::format("{} and the P1970x page disagree beyond {:.1f} um on {}\n", work_name, r.tol_mm * 1000.0, which);
    return kBeyond;
  }
  out << fmt::format("{} agrees with the P1970x page within {:.1f} um\n", work_name, r.tol_mm * 1000.0);
  return kOk;
}

// ---- CLI11 wiring ------------------------------------------------------------

struct Wiring {
  ParamsRequest request;
  CLI::App* params = nullptr;
  std::vector<std::pair<CLI::App*, ParamsAction>> subs;
};

std::unique_ptr<Wiring>& wiring() {
  static std::unique_ptr<Wiring> w;
  return w;
}

}  // namespace

std::string utc_timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

int run_params(const ParamsRequest& r, std::ostream& out, std::ostream& err) {
  const std::string time = r.time.empty() ? utc_timestamp() : r.time;
  std::vector<offsets::FileLock> locks;  // load -> change -> save is one step
  if (r.action != ParamsAction::Diff && r.action != ParamsAction::Log && !lock_stores({r.params}, locks, err))
    return kInput;
  switch (r.action) {
    case ParamsAction::Show:
      return show(r, time, out, err);
    case ParamsAction::Set:
      return set(r, time, out, err);
    case ParamsAction::Unlock:
      return pwe(r, time, true, out, err);
    case ParamsAction::Lock:
      return pwe(r, time, false, out, err);
    case ParamsAction::Diff:
      return diff(r, out, err);
    case ParamsAction::Log:
      return print_log(r, out, err);
    case ParamsAction::CheckPivots:
      return check_pivots(r, time, out, err);
    case ParamsAction::Accept:
      return accept(r, time, out, err);
  }
  return kUsage;
}

void add_params_commands(CLI::App& app) {
  std::unique_ptr<Wiring>& w = wiring();
  w = std::make_unique<Wiring>();
  ParamsRequest& rq = w->request;
  CLI::App* p =
      app.add_subcommand("params", "show or change the controller parameters (P1970x pivot page, PWE, audit log)");
  p->require_subcommand(1);
  w->params = p;
  const char* params_help = "parameter file (created from --machine if it does not exist)";
  const char* machine_help = "machine YAML file or name (needed to create the parameter file)";

  CLI::App* show = p->add_subcommand("show", "print the parameters: No., value, unit, protected, name");
  show->add_option("--params", rq.params, params_help)->required();
  show->add_option("--machine,-m", rq.machine, machine_help);
  show->add_option("--page", rq.page, "show only No. N..N+14 (19700: the P1970x page)")->check(CLI::Range(1, 99999));

  CLI::App* set = p->add_subcommand("set", "write parameters, e.g. 19700=-299.998 3401#0=1 (protected ones need PWE)");
  set->add_option("--params", rq.params, params_help)->required();
  set->add_option("--machine,-m", rq.machine, machine_help);
  set->add_option("assignments", rq.assignments, "N=VALUE or N#BIT=0|1; bit parameters whole as 8 digits, #0 first")
      ->required();

  CLI::App* unlock = p->add_subcommand("unlock", "parameter write enable (PWE) on; logged");
  CLI::App* lock = p->add_subcommand("lock", "parameter write enable (PWE) off; logged");
  for (CLI::App* s : {unlock, lock}) {
    s->add_option("--params", rq.params, params_help)->required();
    s->add_option("--machine,-m", rq.machine, machine_help);
  }

  CLI::App* acc = p->add_subcommand(
      "accept", "accept a change of the protected page made outside pivot (a hand edit): logged, then sealed");
  acc->add_option("--params", rq.params, "parameter file")->required();

  CLI::App* diff = p->add_subcommand("diff", "list the parameters that differ between two parameter files");
  diff->add_option("a", rq.params, "first parameter file")->required();
  diff->add_option("b", rq.other, "second parameter file")->required();

  CLI::App* log = p->add_subcommand("log", "print the audit log (FILE.log)");
  log->add_option("--params", rq.params, "parameter file")->required();

  CLI::App* check = p->add_subcommand(
      "check-pivots", "compare the G54 pivot (offsets file) with the P1970x pivots; exit 3 beyond --tol");
  check->add_option("--params", rq.params, params_help)->required();
  check->add_option("--machine,-m", rq.machine, "machine YAML file or name")->required();
  check->add_option("--offsets", rq.offsets, "offsets file holding the work offset")->required();
  check->add_option("--work", rq.work, "work offset: G54..G59, G54.1 P1..P48, EXT")->capture_default_str();
  check->add_option("--tol", rq.tol_mm, "tolerance per axis (mm)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();

  w->subs = {{show, ParamsAction::Show},         {set, ParamsAction::Set},   {unlock, ParamsAction::Unlock},
             {lock, ParamsAction::Lock},         {diff, ParamsAction::Diff}, {log, ParamsAction::Log},
             {check, ParamsAction::CheckPivots}, {acc, ParamsAction::Accept}};
}

bool params_command_parsed() {
  const std::unique_ptr<Wiring>& w = wiring();
  return w && w->params && w->params->parsed();
}

int run_params_command(std::ostream& out, std::ostream& err) {
  const std::unique_ptr<Wiring>& w = wiring();
  if (!w) return kUsage;
  for (const auto& [app, action] : w->subs) {
    if (app->parsed()) {
      ParamsRequest r = w->request;
      r.action = action;
      return run_params(r, out, err);
    }
  }
  return kUsage;
}

}  // namespace pivot::app

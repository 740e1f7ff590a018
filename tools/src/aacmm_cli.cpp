// CLI glue of the hybrid machine's distance calibration (issue 12):
//   pivot calibrate --aacmm POINTS.csv [--pairs PAIRS.csv] --machine exechon --json R.json
//   pivot aacmm-synth --machine exechon -o POINTS.csv [--pairs-out PAIRS.csv] ...
// Hooked into tools/src/calibrate.cpp (add_aacmm_commands, aacmm_requested,
// run_aacmm_command). Parses, calls calibration/distance.hpp, prints.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "pivot/app/output.hpp"
#include "pivot/app/run.hpp"
#include "pivot/calibration/distance.hpp"
#include "pivot/machines/hybrid.hpp"
#include "pivot/app/params_cli.hpp"
#include "pivot/app/store_lock.hpp"
#include "pivot/params/hybrid.hpp"

namespace pivot::app {

namespace fs = std::filesystem;
namespace hyb = kin::hybrid;

namespace {

constexpr int kOk = 0, kInput = 1, kUsage = 2;

struct AacmmCli {
  std::string aacmm, pairs, method = "gn", effects_off_unused;
  int monte_carlo = 0;
  bool no_effects = false;
  // synth
  CLI::App* synth = nullptr;
  std::string synth_machine, synth_out, synth_pairs, synth_effects;
  int poses = 102, distances = 2432;
  double accuracy_mm = 0.018;
  long long seed = 1;
  std::string synth_plan = "random";
  int candidates = 1000;
};

AacmmCli& state() {
  static AacmmCli s;
  return s;
}

void print(std::ostream& err, const std::vector<Diagnostic>& ds) {
  for (const Diagnostic& d : ds) err << format(d) << "\n";
}

bool write_atomic(const std::filesystem::path& p, const std::string& text, std::ostream& err) {
  return write_output_file(p, text, err);  // output.hpp: one atomic output writer
}

std::string jnum(double v, int decimals = 6) {
  if (!std::isfinite(v)) return "null";
  return fmt::format("{:.{}f}", v, decimals);
}

std::string pname(int i) { return std::string(hyb::kParamNames[static_cast<std::size_t>(i)]); }

bool load_machine(const std::string& arg, const fs::path& near, machines::HybridConfig& cfg, std::ostream& err,
                  int& rc) {
  if (arg.empty()) {
    err << "error: --machine is required with --aacmm (e.g. --machine exechon)\n";
    rc = kUsage;
    return false;
  }
  const fs::path mp = resolve_machine(arg, near);
  if (mp.empty()) {
    err << "error: machine '" << arg << "' not found\n";
    rc = kUsage;
    return false;
  }
  const machines::HybridLoadResult lr = machines::load_hybrid(mp);
  if (!lr.config) {
    print(err, lr.diagnostics);
    rc = kInput;
    return false;
  }
  cfg = *lr.config;
  return true;
}

std::string report_json(const calib::DistanceReport& r, const calib::AacmmData& data, const std::string& machine,
                        const calib::HolePitches& before, const calib::HolePitches& after,
                        const calib::MonteCarloResult* mc) {
  std::string s = "{\n";
  s += fmt::format("  \"data\": {},\n  \"machine\": {},\n", json_string(data.file), json_string(machine));
  s += fmt::format("  \"poses\": {},\n  \"distances\": {},\n", r.poses, r.distances);
  s += fmt::format("  \"rms_before_um\": {},\n  \"rms_after_um\": {},\n  \"rms_paper_parameters_um\": {},\n",
                   jnum(r.rms_before_um, 4), jnum(r.rms_after_um, 4), jnum(r.rms_23_um, 4));
  s += fmt::format("  \"noise_floor_um\": {},\n  \"termination\": {},\n", jnum(r.noise_floor_um, 4),
                   json_string(r.termination));
  s += "  \"iterations\": [";
  for (std::size_t k = 0; k < r.iterations.size(); ++k) {
    const calib::DistanceIteration& it = r.iterations[k];
    s += fmt::format("{}\n    {{\"iteration\": {}, \"rms_um\": {}, \"step_norm\": {}, \"deviation\": {{", k ? "," : "",
                     it.iteration, jnum(it.rms_um, 4), jnum(it.step_norm, 9));
    bool first = true;
    for (int i : r.identified) {
      s += fmt::format("{}\"{}\": {}", first ? "" : ", ", pname(i), jnum(it.deviation(i), 6));
      first = false;
    }
    s += "}}";
  }
  s += "\n  ],\n  \"parameters\": [";
  for (std::size_t k = 0; k < r.parameters.size(); ++k) {
    const calib::ParameterResult& p = r.parameters[k];
    s += fmt::format("{}\n    {{\"name\": \"{}\", \"value\": {}, \"sigma\": {}, \"estimated\": {}, \"vif\": {}}}",
                     k ? "," : "", pname(p.index), jnum(p.value, 6), jnum(p.sigma, 6), p.estimated ? "true" : "false",
                     jnum(p.vif, 3));
  }
  s += "\n  ],\n  \"not_identifiable\": [";
  for (std::size_t k = 0; k < r.not_identifiable.size(); ++k)
    s += fmt::format("{}\n    {{\"name\": \"{}\", \"reason\": {}}}", k ? "," : "", pname(r.not_identifiable[k].index),
                     json_string(r.not_identifiable[k].reason));
  s += "\n  ],\n  \"weak\": [";
  for (std::size_t k = 0; k < r.weak.size(); ++k) s += fmt::format("{}\"{}\"", k ? ", " : "", pname(r.weak[k].index));
  s += "],\n  \"weak_reasons\": [";
  for (std::size_t k = 0; k < r.weak.size(); ++k)
    s += fmt::format("{}\n    {{\"name\": \"{}\", \"reason\": {}}}", k ? "," : "", pname(r.weak[k].index),
                     json_string(r.weak[k].reason));
  s += fmt::format("\n  ],\n  \"condition_number\": {},\n  \"singular_values\": [", jnum(r.condition_number, 3));
  for (Eigen::Index k = 0; k < r.singular_values.size(); ++k)
    s += fmt::format("{}{:.6e}", k ? ", " : "", r.singular_values(k));
  s += "],\n  \"effects_added\": [";
  for (std::size_t k = 0; k < r.effects.size(); ++k)
    s += fmt::format("{}\"{}\"", k ? ", " : "", pname(r.effects[k].index));
  s += "],\n  \"effect_steps\": [";
  for (std::size_t k = 0; k < r.effects.size(); ++k) {
    const calib::EffectStep& e = r.effects[k];
    s += fmt::format(
        "{}\n    {{\"name\": \"{}\", \"rms_before_um\": {}, \"rms_after_um\": {}, \"delta_bic\": {}, "
        "\"correlation\": {}}}",
        k ? "," : "", pname(e.index), jnum(e.rms_before_um, 4), jnum(e.rms_after_um, 4), jnum(e.delta_bic, 1),
        jnum(e.correlation, 4));
  }
  s += fmt::format("\n  ],\n  \"unexplained\": {},\n", r.unexplained ? "true" : "false");
  auto pitches = [](const calib::HolePitches& h) {
    if (!h.ok) return std::string("null");
    return fmt::format("{{\"D\": [{}, {}, {}, {}], \"E\": [{}, {}, {}, {}]}}", jnum(h.d_error_mm[0], 4),
                       jnum(h.d_error_mm[1], 4), jnum(h.d_error_mm[2], 4), jnum(h.d_error_mm[3], 4),
                       jnum(h.e_error_mm[0], 4), jnum(h.e_error_mm[1], 4), jnum(h.e_error_mm[2], 4),
                       jnum(h.e_error_mm[3], 4));
  };
  s += fmt::format("  \"hole_pitch_error_mm\": {{\"before\": {}, \"after\": {}}}", pitches(before), pitches(after));
  if (mc) {
    s += fmt::format(",\n  \"monte_carlo\": {{\"trials\": {}, \"stddev\": {{", mc->trials);
    for (int i = 0; i < hyb::kPaperParams; ++i)
      s += fmt::format("{}\"{}\": {}", i ? ", " : "", pname(i), jnum(mc->stddev[static_cast<std::size_t>(i)], 6));
    s += "}, \"non_reproducing\": [";
    for (std::size_t k = 0; k < mc->non_reproducing.size(); ++k)
      s += fmt::format("{}\"{}\"", k ? ", " : "", pname(mc->non_reproducing[k]));
    s += "]}";
  }
  s += "\n}\n";
  return s;
}

int synth_command(std::ostream& out, std::ostream& err) {
  const AacmmCli& s = state();
  machines::HybridConfig cfg;
  int rc = kOk;
  if (!load_machine(s.synth_machine, fs::current_path(), cfg, err, rc)) return rc;
  hyb::HybridModel truth = cfg.actual;
  // --effects NAME=VALUE,...: added to the true machine (file units).
  std::stringstream ss(s.synth_effects);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    const int idx = eq == std::string::npos ? -1 : hyb::find_param(item.substr(0, eq));
    double v = 0.0;
    char* end = nullptr;
    if (idx >= 0) v = std::strtod(item.c_str() + eq + 1, &end);
    if (idx < 0 || end == item.c_str() + eq + 1 || *end != '\0' || !std::isfinite(v)) {
      err << "error: --effects: expected NAME=VALUE (names: sL1 sL2 sL3 in ppm, C0 in deg, or any of the 26), got '"
          << item << "'\n";
      return kUsage;
    }
    truth.p(idx) += v * hyb::unit_factor(idx);
  }
  truth = hyb::make_model(truth.p, truth.limits);
  calib::AacmmPlan plan;
  plan.poses = s.poses;
  plan.distances = s.distances;
  plan.accuracy_mm = s.accuracy_mm;
  plan.seed = static_cast<std::uint64_t>(s.seed);
  plan.design = s.synth_plan == "d-optimal"   ? calib::AacmmPlan::Design::DOptimal
                : s.synth_plan == "e-optimal" ? calib::AacmmPlan::Design::EOptimal
                                              : calib::AacmmPlan::Design::Random;
  plan.candidates = s.candidates;
  calib::AacmmData data;
  std::string why;
  calib::DesignSummary design;
  if (!calib::synthesize_aacmm(truth, plan, data, why, &cfg.nominal, &design)) {
    err << "error: " << why << "\n";
    return kUsage;
  }
  if (plan.design != calib::AacmmPlan::Design::Random)
    out << fmt::format(
        "{}-optimal: {} of {} candidate poses (chosen on the nominal model, {} identifiable parameters + 6 of the "
        "arm's placement), {} exchanges in {} passes, log det {:.2f} (the first {} = the random plan) -> {:.2f}, "
        "D-efficiency x{:.3f}, smallest eigenvalue {:.4g} -> {:.4g}\n",
        plan.design == calib::AacmmPlan::Design::EOptimal ? 'E' : 'D', design.selected, design.candidates,
        design.identifiable.size(), design.exchanges, design.passes, design.log_det_first, design.selected,
        design.log_det_selected, design.d_efficiency_gain, design.min_eig_first, design.min_eig_selected);
  data.machine = cfg.name;
  if (!write_atomic(s.synth_out, calib::format_aacmm_csv(data), err)) return kInput;
  if (!s.synth_pairs.empty() && !write_atomic(s.synth_pairs, calib::format_pairs_csv(data), err)) return kInput;
  out << fmt::format("{}: {} poses on the true {} (accuracy {} mm, seed {}){}\n", s.synth_out, data.poses.size(),
                     cfg.name, plan.accuracy_mm, plan.seed,
                     s.synth_pairs.empty() ? std::string(", all pairs")
                                           : fmt::format(", {} pairs in {}", data.pairs.size(), s.synth_pairs));
  return kOk;
}

// --apply: the identified deviations into pivot's hybrid block No. 97000-
// 97025 of the parameter file, through the lock exactly as the P1970x
// --apply: refused (and logged) while parameter write enable is off.
int apply_hybrid(const fs::path& params_file, const std::string& time, const std::string& data,
                 const machines::HybridConfig& cfg, const hyb::Params& deviation, std::ostream& out,
                 std::ostream& err) {
  std::vector<Diagnostic> diags;
  std::error_code ec;
  const params::Source src{"pivot calibrate --apply " + data, time.empty() ? utc_timestamp() : time,
                           params::Origin::Tool};
  const std::string unlock_hint = fmt::format(
      "the hybrid parameter block (No. {1}-{2}) is locked (parameter write enable off): run `pivot params unlock "
      "--params {0}`, then --apply again, then `pivot params lock --params {0}`",
      params_file.string(), params::hybrid_number(0), params::hybrid_number(hyb::kPaperParams - 1));
  std::vector<offsets::FileLock> locks;
  if (!lock_stores({params_file}, locks, err)) return kInput;
  params::Store store;
  if (!fs::exists(params_file, ec)) {
    err << params_file.string() << ": error: no parameter file; create it with `pivot params show --params "
        << params_file.string() << " --machine " << cfg.name << "`; " << unlock_hint << '\n';
    return kInput;
  }
  if (!store.load(params_file, diags)) {
    print(err, diags);
    return kInput;
  }
  int failed = 0;
  if (const params::WriteStatus ws = params::write_hybrid_deviations(store, deviation, src, failed);
      ws != params::WriteStatus::Ok) {
    std::vector<Diagnostic> log_diags;
    if (!store.save(params_file, log_diags)) print(err, log_diags);  // logs the refused attempt only
    err << params_file.string()
        << ": error: " << (ws == params::WriteStatus::Locked ? unlock_hint : params::Store::explain(ws, failed))
        << '\n';
    return kInput;
  }
  if (!store.save(params_file, diags)) {
    print(err, diags);
    return kInput;
  }
  out << fmt::format("applied: No. {}-{} of {} hold the identified deviations; `pivot run` on {} uses them\n",
                     params::hybrid_number(0), params::hybrid_number(hyb::kPaperParams - 1), params_file.string(),
                     cfg.name);
  return kOk;
}

}  // namespace

void add_aacmm_commands(CLI::App& app, CLI::App* calibrate) {
  AacmmCli& s = state();
  s = AacmmCli{};
  calibrate->add_option("--aacmm", s.aacmm,
                        "distance calibration of a hybrid machine: '# pivot aacmm v1' CSV "
                        "(pose,L1_mm,L2_mm,L3_mm,A_deg,C_deg,x_mm,y_mm,z_mm; docs/hybrid.md)");
  calibrate->add_option("--pairs", s.pairs, "with --aacmm: pair file (header i,j; 0-based poses); default all pairs");
  calibrate->add_option("--method", s.method, "with --aacmm: gn (the paper's iterated least squares) | lm")
      ->check(CLI::IsMember({"gn", "lm"}));
  calibrate
      ->add_option("--monte-carlo", s.monte_carlo,
                   "with --aacmm: also N repeated synthetic trials on the machine's true geometry")
      ->check(CLI::NonNegativeNumber);
  calibrate->add_flag("--no-effects", s.no_effects, "with --aacmm: fit the paper's parameters only (no effect loop)");
  CLI::App* g = app.add_subcommand(
      "aacmm-synth",
      "write synthetic '# pivot aacmm v1' data of a hybrid machine: random poses on its true geometry, an unknown "
      "rigid placement of the arm, Gaussian noise (default: the paper's 102 poses / 2432 distances, 0.018 mm)");
  g->add_option("--machine,-m", s.synth_machine, "hybrid machine YAML file or name")->required();
  g->add_option("-o,--output", s.synth_out, "output CSV")->required();
  g->add_option("--pairs-out", s.synth_pairs, "pair file to write (default: none = all pairs are used)");
  g->add_option("--poses", s.poses, "number of poses (default 102)")->check(CLI::Range(2, 100000));
  g->add_option("--distances", s.distances, "number of pairs drawn (default 2432)")->check(CLI::PositiveNumber);
  g->add_option("--accuracy-mm", s.accuracy_mm, "arm accuracy, RMS 3-D point error (default 0.018)")
      ->check(CLI::NonNegativeNumber);
  g->add_option("--seed", s.seed, "noise / pose seed (default 1)")->check(CLI::NonNegativeNumber);
  g->add_option("--plan", s.synth_plan,
                "random (the seed's plan: the first --poses drawn) | d-optimal (--poses of --candidates drawn, chosen "
                "by Fedorov exchange on det of the information matrix) | e-optimal (the same on its smallest "
                "eigenvalue; docs/hybrid.md)")
      ->check(CLI::IsMember({"random", "d-optimal", "e-optimal"}));
  g->add_option("--candidates", s.candidates, "with --plan d-optimal / e-optimal: candidate poses drawn (default 1000)")
      ->check(CLI::Range(2, 100000));
  g->add_option("--effects", s.synth_effects,
                "effects added to the true machine, NAME=VALUE,...: sL1 sL2 sL3 (ppm), C0 (deg), or any of the 26");
  s.synth = g;
}

bool aacmm_requested() {
  const AacmmCli& s = state();
  return !s.aacmm.empty() || (s.synth && s.synth->parsed());
}

int run_aacmm_command(const std::string& machine, const std::string& json, bool apply, const std::string& params_file,
                      const std::string& time, std::ostream& out, std::ostream& err) {
  const AacmmCli& s = state();
  if (s.synth && s.synth->parsed()) return synth_command(out, err);
  if (apply && params_file.empty()) {
    err << "error: --apply with --aacmm needs --params F (the parameter file whose No. 97000-97025 the identified "
           "deviations go to; docs/hybrid.md)\n";
    return kUsage;
  }
  machines::HybridConfig cfg;
  int rc = kOk;
  if (!load_machine(machine, s.aacmm, cfg, err, rc)) return rc;
  calib::AacmmData data;
  std::vector<Diagnostic> diags;
  if (!calib::read_aacmm_csv(s.aacmm, data, diags)) {
    print(err, diags);
    return kInput;
  }
  if (!s.pairs.empty() && !calib::read_pairs_csv(s.pairs, data, diags)) {
    print(err, diags);
    return kInput;
  }
  calib::DistanceOptions opt;
  opt.method = s.method == "lm" ? calib::DistanceMethod::LevenbergMarquardt : calib::DistanceMethod::GaussNewton;
  opt.effect_loop = !s.no_effects;
  calib::DistanceReport r;
  if (!calib::identify_distances(cfg.nominal, data, opt, r, diags)) {
    print(err, diags);
    return kInput;
  }
  const hyb::HybridModel identified = hyb::make_model(r.identified_params, cfg.nominal.limits);
  const calib::HolePitches before = calib::drill_hole_pattern(cfg.nominal, cfg.actual);
  const calib::HolePitches after = calib::drill_hole_pattern(identified, cfg.actual);
  calib::MonteCarloResult mc;
  if (s.monte_carlo > 0) mc = calib::monte_carlo(cfg.nominal, cfg.actual, calib::AacmmPlan{}, s.monte_carlo, opt);

  out << fmt::format("{}: {} poses, {} distances on {} ({})\n", s.aacmm, r.poses, r.distances, cfg.name,
                     s.method == "lm" ? "Levenberg-Marquardt" : "iterated least squares (Gauss-Newton)");
  out << "  iter  rms_um\n";
  for (const calib::DistanceIteration& it : r.iterations)
    out << fmt::format("  {:4d}  {:.3f}\n", it.iteration, it.rms_um);
  out << fmt::format("distance RMS {:.3f} -> {:.3f} um (noise floor {:.3f} um; paper parameters only {:.3f} um)\n",
                     r.rms_before_um, r.rms_after_um, r.noise_floor_um, r.rms_23_um);
  out << fmt::format("condition number {:.1f}, {} parameters estimated\n", r.condition_number, r.identified.size());
  for (const calib::NotIdentifiable& n : r.not_identifiable)
    out << fmt::format("  not identifiable {}: {}\n", pname(n.index), n.reason);
  for (const calib::WeakParameter& w : r.weak) out << fmt::format("  weak {}: {}\n", pname(w.index), w.reason);
  out << "  name      value    sigma\n";
  for (const calib::ParameterResult& p : r.parameters)
    out << fmt::format("  {:<6} {:9.4f} {:8.4f}{}\n", pname(p.index), p.value, p.sigma, p.estimated ? "" : "  (fixed)");
  for (const calib::EffectStep& e : r.effects)
    out << fmt::format("  effect added {}: RMS {:.3f} -> {:.3f} um (dBIC {:.1f})\n", pname(e.index), e.rms_before_um,
                       e.rms_after_um, e.delta_bic);
  out << fmt::format("unexplained residual: {}\n", r.unexplained ? "yes" : "no");
  if (before.ok && after.ok)
    out << fmt::format(
        "hole pitches on the machine file's true_geometry: max |error| {:.4f} mm with the nominal model, {:.4f} mm "
        "identified\n",
        before.max_abs_mm(), after.max_abs_mm());
  if (!json.empty() &&
      !write_atomic(json, report_json(r, data, cfg.name, before, after, s.monte_carlo > 0 ? &mc : nullptr), err))
    return kInput;
  if (apply) return apply_hybrid(params_file, time, s.aacmm, cfg, r.identified_params - cfg.nominal.p, out, err);
  return kOk;
}

}  // namespace pivot::app

// CLI glue of the serial-robot commands: parse, call calibration/, print.
#include "pivot/app/robot_cli.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "pivot/app/output.hpp"
#include "pivot/app/run.hpp"
#include "pivot/calibration/robot_calibrate.hpp"
#include "pivot/calibration/robot_data.hpp"
#include "pivot/machines/robot.hpp"
#include "pivot/offsets/store.hpp"

namespace pivot::app {

namespace {

namespace fs = std::filesystem;
constexpr int kInput = 1, kUsage = 2;

struct RobotCli {
  CLI::App* import_cmd = nullptr;
  CLI::App* abb_lt = nullptr;
  CLI::App* predict = nullptr;
  std::string dir, output;
  int first_row = 1;
  std::string model, data, json;
  // calibrate extras
  std::string save_model, fit_rows, validation_rows, joints, candidates;
};

RobotCli& st() {
  static RobotCli s;
  return s;
}

void print(std::ostream& err, const std::vector<Diagnostic>& ds) {
  for (const Diagnostic& d : ds) err << format(d) << '\n';
}

bool parse_range(const std::string& s, int& a, int& b) {
  const size_t dash = s.find('-');
  if (dash == std::string::npos) return false;
  try {
    size_t u1 = 0, u2 = 0;
    a = std::stoi(s.substr(0, dash), &u1);
    b = std::stoi(s.substr(dash + 1), &u2);
    return u1 == dash && u2 == s.size() - dash - 1 && a >= 1 && b >= a;
  } catch (...) {
    return false;
  }
}

std::string v3(const Eigen::Vector3d& v) { return fmt::format("[{:.6f}, {:.6f}, {:.6f}]", v.x(), v.y(), v.z()); }
std::string stats(const calib::ErrorStats& s) {
  return fmt::format("{{\"n\": {}, \"rms_mm\": {:.6f}, \"p95_mm\": {:.6f}, \"max_mm\": {:.6f}}}", s.n, s.rms_mm,
                     s.p95_mm, s.max_mm);
}
std::string row(const calib::ErrorStats& s) {
  return fmt::format("{:8.4f} {:8.4f} {:8.4f}", s.rms_mm, s.p95_mm, s.max_mm);
}

// Unit and scale of a slot for printing.
std::pair<double, const char*> unit(const std::string& slot) {
  if (slot.rfind("compliance.", 0) == 0) return {1e6 * 100, "urad/100mm"};
  if (slot.rfind("backlash.", 0) == 0) return {1e6, "urad"};
  if (slot == "drift.settling.tau") return {1, "poses"};
  if (slot.rfind("drift.linear", 0) == 0) return {1e6, "nm/pose"};
  if (slot.rfind("drift.settling", 0) == 0) return {1e3, "um"};
  return {1, ""};
}

int import_abb(std::ostream& out, std::ostream& err) {
  const RobotCli& s = st();
  calib::RobotData d;
  std::vector<Diagnostic> diags;
  const bool ok = calib::import_abb_lt(s.dir, s.first_row, d, diags);
  print(err, diags);
  if (!ok) return kInput;
  if (!offsets::atomic_write(s.output, calib::robot_csv_text(d), diags)) {
    print(err, diags);
    return kInput;
  }
  out << fmt::format("{}: {} poses (seq {}-{}) -> {}; {} zero reading(s) read as missing, {} pose(s) skipped\n", s.dir,
                     d.poses.size(), d.poses.front().seq, d.poses.back().seq, s.output, d.zero_readings,
                     d.skipped_poses);
  return 0;
}

int predict(std::ostream& out, std::ostream& err) {
  const RobotCli& s = st();
  std::ifstream in(s.model, std::ios::binary);
  if (!in) {
    err << s.model << ": error: cannot read model\n";
    return kInput;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  calib::RobotModel m;
  std::vector<Diagnostic> diags;
  if (!calib::read_robot_model(ss.str(), s.model, m, diags)) {
    print(err, diags);
    return kInput;
  }
  calib::RobotData d;
  const bool ok = calib::read_robot_csv(s.data, d, diags);
  print(err, diags);
  if (!ok) return kInput;
  std::vector<calib::RobotPrediction> pts;
  const calib::ErrorStats e = calib::predict_robot(m, d, pts);
  out << fmt::format("{} on {}: {} points ({} poses): rms {:.4f} mm, p95 {:.4f} mm, max {:.4f} mm\n", s.model, s.data,
                     e.n, d.poses.size(), e.rms_mm, e.p95_mm, e.max_mm);
  if (!s.json.empty()) {
    std::string j = fmt::format(
        "{{\n  \"model\": {},\n  \"data\": {},\n  \"n\": {},\n  \"rms_mm\": {:.6f},\n  "
        "\"p95_mm\": {:.6f},\n  \"max_mm\": {:.6f},\n  \"points\": [",
        json_string(s.model), json_string(s.data), e.n, e.rms_mm, e.p95_mm, e.max_mm);
    for (size_t i = 0; i < pts.size(); ++i)
      j += fmt::format(
          "{}\n    {{\"seq\": {}, \"reflector\": {}, \"predicted_mm\": {}, \"measured_mm\": {}, "
          "\"error_mm\": {:.6f}}}",
          i ? "," : "", pts[i].seq, pts[i].reflector, v3(pts[i].predicted_mm), v3(pts[i].measured_mm), pts[i].error_mm);
    j += "\n  ]\n}\n";
    if (!offsets::atomic_write(s.json, j, diags)) {
      print(err, diags);
      return kInput;
    }
  }
  return 0;
}

// "local_structure": {"after_geometry": {...}, "final": {...}} (docs/robot.md).
std::string local_json(const calib::LocalScanReport& l) {
  std::string j = fmt::format(
      "{{\"permutations\": {}, \"family_p\": {:.4g}, \"runs_family_p\": {:.4g}, "
      "\"flagged\": {}, \"factors\": [",
      l.permutations, l.family_p, l.runs_family_p, l.flagged ? "true" : "false");
  for (size_t i = 0; i < l.factors.size(); ++i) {
    const calib::LocalScanResult& f = l.factors[i];
    j += fmt::format(
        "{}\n      {{\"factor\": {}, \"runs_z\": {:.3f}, \"runs_p\": {:.4g}, \"scan_chi2\": {:.3f}, "
        "\"scan_p\": {:.4g}, \"region\": [{:.4g}, {:.4g}], \"region_poses\": {}, "
        "\"region_mean_um\": [{:.2f}, {:.2f}, {:.2f}]}}",
        i ? "," : "", json_string(f.name), f.runs_z, f.runs_p, f.scan_chi2, f.scan_p, f.lo, f.hi, f.window_n,
        f.window_mean_um.x(), f.window_mean_um.y(), f.window_mean_um.z());
  }
  return j + "\n    ]}";
}

// One line: the local-structure verdict and where.
std::string local_line(const calib::LocalScanReport& l) {
  if (l.worst < 0) return "not tested (fewer than 20 poses)";
  const calib::LocalScanResult& w = l.factors[static_cast<size_t>(l.worst)];
  return fmt::format(
      "{}: largest window S = {:.1f} in {} [{:.4g}, {:.4g}] ({} poses, mean ({:.1f}, {:.1f}, {:.1f}) "
      "um); family p {:.3g} ({} permutations), runs p {:.3g} (Bonferroni)",
      l.flagged ? "UNEXPLAINED local structure" : "no local structure", w.scan_chi2, w.name, w.lo, w.hi, w.window_n,
      w.window_mean_um.x(), w.window_mean_um.y(), w.window_mean_um.z(), l.family_p, l.permutations, l.runs_family_p);
}

std::string report_json(const calib::RobotCalibrationReport& r, const std::string& data) {
  std::string j = fmt::format(
      "{{\n  \"data\": {},\n  \"poses\": {},\n  \"fit_poses\": {},\n  \"validation_poses\": {},\n  \"joints\": "
      "\"{}\",\n"
      "  \"joint_cmd_vs_read_rms_deg\": {:.6f},\n  \"joint_source_validation\": {{\"measured\": {}, \"commanded\": "
      "{}}},\n"
      "  \"noise_floor_um\": {:.3f},\n  \"mutual_distance_sigma_um\": [{:.3f}, {:.3f}, {:.3f}],\n"
      "  \"fixed_drift_median_um\": {:.3f},\n  \"fixed_drift_p95_um\": {:.3f},\n  \"fixed_rejected\": {},\n",
      json_string(data), r.poses, r.fit_poses, r.validation_poses, calib::joint_source_name(r.joints),
      r.joint_cmd_vs_read_rms_deg, stats(r.joint_source_validation[0]), stats(r.joint_source_validation[1]),
      r.noise_floor_um, r.mutual_distance_sigma_um[0], r.mutual_distance_sigma_um[1], r.mutual_distance_sigma_um[2],
      r.fixed_drift_median_um, r.fixed_drift_p95_um, r.fixed_rejected);
  const calib::Identifiability& id = r.identifiability;
  j += fmt::format(
      "  \"identifiability\": {{\"candidates\": {}, \"rank\": {}, \"condition_number\": {:.4g}, \"kept\": [",
      id.candidates, id.rank, id.condition_number);
  for (size_t i = 0; i < id.kept.size(); ++i) j += (i ? ", " : "") + json_string(calib::robot_slot_name(id.kept[i]));
  j += "], \"dropped\": [";
  for (size_t i = 0; i < id.dropped.size(); ++i) {
    j += fmt::format("{}{{\"parameter\": {}, \"why\": {}, \"absorbed_by\": {{", i ? ", " : "",
                     json_string(calib::robot_slot_name(id.dropped[i].slot)), json_string(id.dropped[i].why));
    for (size_t q = 0; q < id.dropped[i].absorbed_by.size(); ++q)
      j += fmt::format("{}{}: {:.6g}", q ? ", " : "",
                       json_string(calib::robot_slot_name(id.dropped[i].absorbed_by[q].first)),
                       id.dropped[i].absorbed_by[q].second);
    j += "}}";
  }
  j += "]},\n  \"steps\": [";
  for (size_t i = 0; i < r.steps.size(); ++i)
    j += fmt::format("{}\n    {{\"step\": {}, \"parameters\": {}, \"fit\": {}, \"validation\": {}}}", i ? "," : "",
                     json_string(r.steps[i].name), r.steps[i].parameters, stats(r.steps[i].fit),
                     stats(r.steps[i].validation));
  j += "\n  ],\n  \"trials\": [";
  for (size_t i = 0; i < r.trials.size(); ++i) {
    const calib::RobotEffectTrial& t = r.trials[i];
    j += fmt::format(
        "{}\n    {{\"round\": {}, \"effect\": {}, \"accepted\": {}, \"delta_bic\": {:.2f}, "
        "\"validation_rms_mm\": {:.6f}, \"values\": {{",
        i ? "," : "", t.round, json_string(t.name), t.accepted ? "true" : "false", t.delta_bic, t.validation_rms_mm);
    for (size_t q = 0; q < t.slots.size(); ++q)
      j += fmt::format("{}{}: {{\"value\": {:.6g}, \"sigma\": {:.3g}}}", q ? ", " : "", json_string(t.slots[q]),
                       t.value[q], t.sigma[q]);
    j += "}}";
  }
  j += "\n  ],\n  \"study\": {";
  auto study = [&](const char* key, const std::vector<calib::StudyFactor>& fs, bool last) {
    j += fmt::format("\n    \"{}\": [", key);
    for (size_t i = 0; i < fs.size(); ++i) {
      const calib::StudyFactor& f = fs[i];
      j += fmt::format("{}\n      {{\"factor\": {}, \"max_z\": {:.3f}, \"p_bonferroni\": {:.3g}", i ? "," : "",
                       json_string(f.name), f.max_z, f.p_corrected);
      if (f.worst_bin >= 0) {
        const calib::StudyBin& b = f.bins[static_cast<size_t>(f.worst_bin)];
        j += fmt::format(", \"region\": [{:.4g}, {:.4g}], \"region_mean_um\": [{:.2f}, {:.2f}, {:.2f}]", b.lo, b.hi,
                         b.mean_um.x(), b.mean_um.y(), b.mean_um.z());
      }
      j += "}";
    }
    j += last ? "\n    ]" : "\n    ],";
  };
  study("after_geometry", r.study_before, false);
  study("final", r.study_after, true);
  j += "\n  },\n  \"local_structure\": {\n    \"after_geometry\": " + local_json(r.local_before) +
       ",\n    \"final\": " + local_json(r.local_after);
  j += fmt::format(
      "\n  }},\n  \"distance_only\": {{\"pairs_fit\": {}, \"pairs_validation\": {}, \"parameters\": {}, "
      "\"validation_distance_rms_mm\": {{\"position_based\": {:.6f}, \"distance_only\": {:.6f}}}, "
      "\"validation_position\": {{\"position_based\": {}, \"distance_only\": {}}}}},\n",
      r.distance.pairs_fit, r.distance.pairs_validation, r.distance.rank, r.distance.position_based_distance_rms_mm,
      r.distance.distance_only_distance_rms_mm, stats(r.distance.position_based_validation),
      stats(r.distance.distance_only_validation));
  j += fmt::format("  \"final\": {{\"poses\": {}, \"effects\": [", r.final_poses);
  for (size_t i = 0; i < r.final_effects.size(); ++i) j += (i ? ", " : "") + json_string(r.final_effects[i]);
  j += fmt::format("], \"fit\": {}}}\n}}\n", stats(r.final_fit));
  return j;
}

}  // namespace

void add_robot_commands(CLI::App& app) {
  RobotCli& s = st();
  s.import_cmd = app.add_subcommand("import", "convert measured data of other tools to pivot's formats");
  s.import_cmd->require_subcommand(1);
  s.abb_lt = s.import_cmd->add_subcommand(
      "abb-lt", "a laser-tracker robot run laid out like ../shared/data/abb-irb120-lt/full_run -> robot-lt v1 CSV");
  s.abb_lt
      ->add_option("dir", s.dir,
                   "folder with measured_joints.txt, commanded_joints.txt, measured_SMR_1..3.txt, "
                   "measured_base_1..3.txt")
      ->required();
  s.abb_lt->add_option("-o,--output", s.output, "robot-lt v1 CSV to write")->required();
  s.abb_lt->add_option("--first-row", s.first_row, "sequence number of the folder's first pose in the whole run")
      ->check(CLI::PositiveNumber);
  s.predict = app.add_subcommand("predict",
                                 "evaluate a saved robot model (calibrate --save-model) on a robot-lt v1 "
                                 "CSV without refitting");
  s.predict->add_option("model", s.model, "model JSON")->required();
  s.predict->add_option("data", s.data, "robot-lt v1 CSV")->required();
  s.predict->add_option("--json", s.json, "write rms_mm, p95_mm, max_mm and every point here");
}

bool robot_command_parsed() {
  const RobotCli& s = st();
  return (s.import_cmd && s.import_cmd->parsed()) || (s.predict && s.predict->parsed());
}

int run_robot_command(std::ostream& out, std::ostream& err) {
  const RobotCli& s = st();
  if (s.abb_lt && s.abb_lt->parsed()) return import_abb(out, err);
  if (s.predict && s.predict->parsed()) return predict(out, err);
  return kUsage;
}

void add_robot_calibrate_options(CLI::App* c) {
  RobotCli& s = st();
  c->add_option("--save-model", s.save_model, "serial robot: write the chosen model, refitted on all rows (JSON)");
  c->add_option("--fit-rows", s.fit_rows, "serial robot: seq range fitted during model selection (default 1-500)");
  c->add_option("--validation-rows", s.validation_rows,
                "serial robot: seq range models are selected on (default 501-700)");
  c->add_option("--joints", s.joints, "serial robot: measured | commanded (default: chosen on the validation rows)");
  c->add_option("--robot-candidates", s.candidates,
                "serial robot: comma-separated effects (default all: compliance.J2 compliance.J3 compliance.wrist "
                "backlash drift.fixed drift.linear drift.settling)");
}

std::string robot_only_option_given() {
  const RobotCli& s = st();
  if (!s.save_model.empty()) return "--save-model";
  if (!s.fit_rows.empty()) return "--fit-rows";
  if (!s.validation_rows.empty()) return "--validation-rows";
  if (!s.joints.empty()) return "--joints";
  if (!s.candidates.empty()) return "--robot-candidates";
  return "";
}

bool is_robot_calibration(const std::string& data, const std::string& machine) {
  if (!machine.empty()) {
    const fs::path mp = resolve_machine(machine, data);
    return !mp.empty() && machines::is_robot_file(mp);
  }
  std::ifstream in(data);
  std::string first;
  std::getline(in, first);
  return first.rfind("# format: robot-lt", 0) == 0;
}

int run_robot_calibrate(const std::string& data_file, const std::string& machine_arg, const std::string& json,
                        std::ostream& out, std::ostream& err) {
  const RobotCli& s = st();
  calib::RobotData data;
  std::vector<Diagnostic> diags;
  const bool ok = calib::read_robot_csv(data_file, data, diags);
  print(err, diags);
  if (!ok) return kInput;
  const std::string name = !machine_arg.empty() ? machine_arg : data.machine;
  if (name.empty()) {
    err << "error: no machine: give --machine or a '# machine:' header line\n";
    return kUsage;
  }
  const fs::path mp = resolve_machine(name, data_file);
  if (mp.empty()) {
    err << "error: machine '" << name << "' not found\n";
    return kUsage;
  }
  machines::RobotLoadResult lr = machines::load_robot(mp);
  print(err, lr.diagnostics);
  if (!lr.config) return kInput;
  calib::RobotCalibrationOptions o;
  if (!s.fit_rows.empty() && !parse_range(s.fit_rows, o.fit_first, o.fit_last)) {
    err << "error: --fit-rows: expected A-B with 1 <= A <= B, got '" << s.fit_rows << "'\n";
    return kUsage;
  }
  if (!s.validation_rows.empty() && !parse_range(s.validation_rows, o.validation_first, o.validation_last)) {
    err << "error: --validation-rows: expected A-B with 1 <= A <= B, got '" << s.validation_rows << "'\n";
    return kUsage;
  }
  if (!s.joints.empty()) {
    if (s.joints == "measured")
      o.joints = calib::JointSource::Measured;
    else if (s.joints == "commanded")
      o.joints = calib::JointSource::Commanded;
    else {
      err << "error: --joints: expected measured or commanded, got '" << s.joints << "'\n";
      return kUsage;
    }
  }
  std::stringstream cs(s.candidates);
  for (std::string item; std::getline(cs, item, ',');) {
    if (item.empty()) continue;
    bool known = false;
    for (const calib::RobotEffectInfo& e : calib::robot_effects()) known = known || e.name == item;
    if (!known) {
      err << "error: --robot-candidates: unknown effect '" << item << "'\n";
      return kUsage;
    }
    o.candidates.push_back(item);
  }
  calib::RobotCalibrationReport r;
  calib::RobotModel m;
  diags.clear();
  if (!calib::calibrate_robot(data, lr.config->robot, o, r, m, diags)) {
    print(err, diags);
    return kInput;
  }
  out << fmt::format("{}: {} poses on {}; fit rows {}-{} ({} poses), validation rows {}-{} ({} poses)\n", data_file,
                     r.poses, lr.config->robot.name, o.fit_first, o.fit_last, r.fit_poses, o.validation_first,
                     o.validation_last, r.validation_poses);
  out << fmt::format(
      "tracker noise floor {:.1f} um per point (tool reflectors' mutual distances: 1-sigma {:.1f} / "
      "{:.1f} / {:.1f} um); fixed reflectors wander {:.1f} um median, {:.1f} um p95 ({} readings off "
      "by > 0.1 mm not used)\n",
      r.noise_floor_um, r.mutual_distance_sigma_um[0], r.mutual_distance_sigma_um[1], r.mutual_distance_sigma_um[2],
      r.fixed_drift_median_um, r.fixed_drift_p95_um, r.fixed_rejected);
  out << fmt::format(
      "joints: commanded vs read back {:.4f} deg RMS; validation RMS after geometry: measured {:.4f} mm, "
      "commanded {:.4f} mm -> {}\n",
      r.joint_cmd_vs_read_rms_deg, r.joint_source_validation[0].rms_mm, r.joint_source_validation[1].rms_mm,
      calib::joint_source_name(r.joints));
  const calib::Identifiability& id = r.identifiability;
  out << fmt::format("identifiability: {} candidate parameters, rank {}, condition number {:.3g} (column-normalised)\n",
                     id.candidates, id.rank, id.condition_number);
  for (const auto& d : id.dropped) {
    std::string by;
    for (const auto& [slot, coef] : d.absorbed_by) by += fmt::format(" {:+.4g}*{}", coef, calib::robot_slot_name(slot));
    out << fmt::format("  dropped {:<10} {}:{}\n", calib::robot_slot_name(d.slot), d.why, by);
  }
  out << "step                              params   fit rms      p95      max |  val rms      p95      max [mm]\n";
  for (const calib::RobotStep& st_ : r.steps)
    out << fmt::format("{:<34}{:>6}  {} | {}\n", st_.name, st_.parameters, row(st_.fit), row(st_.validation));
  out << "effect trials (round, effect, dBIC on fit rows, validation rms, values +- 1 sigma):\n";
  for (const calib::RobotEffectTrial& t : r.trials) {
    std::string vals;
    for (size_t q = 0; q < t.slots.size(); ++q) {
      const auto [k, u] = unit(t.slots[q]);
      vals += fmt::format(" {}={:.3g}+-{:.2g}{}", t.slots[q], t.value[q] * k, t.sigma[q] * k, u);
    }
    out << fmt::format("  {} {:<17} dBIC {:>9.1f}  val {:.4f} mm{}{}\n", t.round, t.name, t.delta_bic,
                       t.validation_rms_mm, t.accepted ? "  ACCEPTED" : "", vals);
  }
  out << "residual study on the validation rows (largest bin mean / standard error, Bonferroni p):\n";
  for (size_t i = 0; i < r.study_before.size(); ++i) {
    const calib::StudyFactor& a = r.study_before[i];
    const calib::StudyFactor& b = i < r.study_after.size() ? r.study_after[i] : a;
    std::string region;
    if (b.worst_bin >= 0 && b.p_corrected < 0.01) {
      const calib::StudyBin& bin = b.bins[static_cast<size_t>(b.worst_bin)];
      region = fmt::format("  unexplained in [{:.4g}, {:.4g}]: mean ({:.1f}, {:.1f}, {:.1f}) um", bin.lo, bin.hi,
                           bin.mean_um.x(), bin.mean_um.y(), bin.mean_um.z());
    }
    out << fmt::format("  {:<22} after geometry z {:5.2f} p {:8.2g} | final z {:5.2f} p {:8.2g}{}\n", a.name, a.max_z,
                       a.p_corrected, b.max_z, b.p_corrected, region);
  }
  out << "local structure after geometry: " << local_line(r.local_before) << "\n";
  out << "local structure, final: " << local_line(r.local_after) << "\n";
  out << fmt::format(
      "distance-only identification ({} parameters, {} pairs of consecutive poses): validation "
      "distance RMS {:.4f} mm vs position-based {:.4f} mm; 3-D after a base-only registration: rms "
      "{:.4f} p95 {:.4f} max {:.4f} mm vs position-based {:.4f} {:.4f} {:.4f}\n",
      r.distance.rank, r.distance.pairs_fit, r.distance.distance_only_distance_rms_mm,
      r.distance.position_based_distance_rms_mm, r.distance.distance_only_validation.rms_mm,
      r.distance.distance_only_validation.p95_mm, r.distance.distance_only_validation.max_mm,
      r.distance.position_based_validation.rms_mm, r.distance.position_based_validation.p95_mm,
      r.distance.position_based_validation.max_mm);
  std::string eff;
  for (const std::string& e : r.final_effects) eff += " " + e;
  out << fmt::format("final model (geometry +{}) refitted on all {} poses: rms {:.4f} p95 {:.4f} max {:.4f} mm\n",
                     eff.empty() ? " nothing" : eff, r.final_poses, r.final_fit.rms_mm, r.final_fit.p95_mm,
                     r.final_fit.max_mm);
  diags.clear();
  if (!s.save_model.empty()) {
    if (!offsets::atomic_write(s.save_model, calib::robot_model_json(m, &r), diags)) {
      print(err, diags);
      return kInput;
    }
    out << "model written to " << s.save_model << '\n';
  }
  if (!json.empty() && !offsets::atomic_write(json, report_json(r, data_file), diags)) {
    print(err, diags);
    return kInput;
  }
  return 0;
}

}  // namespace pivot::app

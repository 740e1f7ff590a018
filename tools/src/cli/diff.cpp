// `pivot diff A.csv B.csv [--align ...] [--which ...] [--tol MM] [--tol-deg DEG]`:
// compare two traces (sim::diff_traces); 0 same within tolerance, 3 beyond,
// 1 unreadable trace, 2 usage.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "cli.hpp"
#include "pivot/sim/diff.hpp"

namespace pivot::cli {
namespace {

struct DiffCli {
  std::string a, b, align = "sample", which = "actual";
  sim::DiffOptions options;
};

/// --align tag: one line per tag name.
void report_tags(const sim::DiffResult& r, std::ostream& out) {
  for (const sim::TagDiff& t : r.tags) {
    std::string verdict = t.same() ? "SAME" : "DIFFERENT";
    if (t.stretches_b == 0) verdict = "only in A";
    if (t.stretches_a == 0) verdict = "only in B";
    if (t.stretches_a > 0 && t.stretches_b > 0 && t.compared == 0 && t.only_in_a + t.only_in_b == 0)
      verdict = "no feed end points";
    out << fmt::format(
        "tag {}: {} / {} stretches, {} compared ({} only in A, {} only in B), max {:.6f} mm{}, axis "
        "max {:.6f} deg: {}\n",
        t.name, t.stretches_a, t.stretches_b, t.compared, t.only_in_a, t.only_in_b, t.max_tip_mm,
        t.max_tip_source.empty() ? std::string() : " (" + t.max_tip_source + ")", t.max_axis_deg, verdict);
  }
}

int report(const DiffCli& c, const sim::DiffResult& r, std::ostream& out) {
  const bool path = c.options.align == sim::DiffAlign::Path;
  out << fmt::format("compared {} {} ({} only in A, {} only in B), {} tool tip, aligned by {}\n", r.compared,
                     path ? "samples to the other path" : "samples", r.only_in_a, r.only_in_b, c.which, c.align);
  out << fmt::format("path length A {:.6f} mm  B {:.6f} mm\n", r.length_a_mm, r.length_b_mm);
  out << fmt::format("tool tip  max {:.6f} mm (sample {}{})  rms {:.6f} mm\n", r.max_tip_mm, r.max_tip_sample,
                     r.max_tip_source.empty() ? std::string() : ", " + r.max_tip_source, r.rms_tip_mm);
  out << fmt::format("tool tip  mean {:.6f} mm  p{:g} {:.6f} mm{}\n", r.mean_tip_mm, c.options.percentile,
                     r.percentile_tip_mm, path ? fmt::format("  Hausdorff {:.6f} mm", r.max_tip_mm) : std::string());
  out << fmt::format("tool axis max {:.6f} deg  rms {:.6f} deg\n", r.max_axis_deg, r.rms_axis_deg);
  if (r.first_beyond >= 0)
    out << fmt::format("first beyond {} mm{}: sample {} ({}), {:.6f} mm\n", c.options.tol_mm,
                       c.options.tol_deg >= 0 ? fmt::format(" / {} deg", c.options.tol_deg) : std::string(),
                       r.first_beyond, r.first_beyond_source, r.first_beyond_mm);
  if (c.options.align == sim::DiffAlign::Tag) report_tags(r, out);
  if (r.compared == 0) {
    out << (c.options.align == sim::DiffAlign::Tag && r.tags.empty()
                ? "DIFFERENT: no samples aligned (no (TAG name) comments in either program)\n"
                : "DIFFERENT: no samples aligned (try --align ends or --align path for traces of different "
                  "programs)\n");
    return kBeyondTolerance;
  }
  if (!r.within_tolerance()) {
    out << "DIFFERENT\n";
    return kBeyondTolerance;
  }
  out << "SAME within " << c.options.tol_mm << " mm\n";
  return kOk;
}

}  // namespace

void add_diff(CLI::App& app, int& exit_code) {
  auto c = std::make_shared<DiffCli>();
  CLI::App* diff = app.add_subcommand("diff", "compare two traces; exit 3 when they differ beyond --tol");
  diff->add_option("a", c->a, "first trace")->required();
  diff->add_option("b", c->b, "second trace")->required();
  diff->add_option("--tol", c->options.tol_mm, "tolerance on the tool-tip distance (mm)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  diff->add_option("--tol-deg", c->options.tol_deg, "tolerance on the tool-axis angle (deg; default: not judged)")
      ->check(CLI::NonNegativeNumber);
  diff->add_option(
          "--align", c->align,
          "sample: row by row; line: k-th sample of each source line; n: end of each N block; ends: "
          "feed-motion end points in order; path: closest point on the other path (Hausdorff); "
          "arclength: same fraction of path length; tag: tag by tag ((TAG name) comments), feed end points in each "
          "tagged stretch")
      ->check(CLI::IsMember({"sample", "line", "n", "ends", "path", "arclength", "tag"}))
      ->capture_default_str();
  diff->add_option("--which", c->which, "actual or commanded tool tip")
      ->check(CLI::IsMember({"actual", "commanded"}))
      ->capture_default_str();
  diff->add_option("--percentile", c->options.percentile, "percentile of the tip distances to report")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  diff->add_flag("--rapids", c->options.rapids, "--align ends / tag: include G00 end points");
  diff->callback([c, &exit_code] {
    sim::parse_diff_align(c->align, c->options.align);
    c->options.which = c->which == "commanded" ? sim::DiffWhich::Commanded : sim::DiffWhich::Actual;
    sim::DiffResult r;
    std::vector<Diagnostic> diags;
    if (!sim::diff_traces(c->a, c->b, c->options, r, diags)) {
      print(std::cerr, diags);
      exit_code = kInputError;
      return;
    }
    exit_code = report(*c, r, std::cout);
  });
}

}  // namespace pivot::cli

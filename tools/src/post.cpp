// `pivot post` as a function: read the CL file and the machine, take the
// pivot from an offsets file, post (pivot::post), write the program
// atomically.

#include "pivot/app/post.hpp"

#include <fmt/format.h>

#include <ostream>

#include "pivot/app/output.hpp"
#include "pivot/app/run.hpp"
#include "pivot/offsets/store.hpp"

namespace pivot::app {
namespace {

void print(std::ostream& err, const std::vector<Diagnostic>& ds) {
  for (const Diagnostic& d : ds) err << format(d) << '\n';
}

}  // namespace

int post_command(const PostRequest& rq, std::ostream& out, std::ostream& err) {
  std::vector<Diagnostic> diags;
  post::ClData cl;
  if (!post::read_cl(rq.cl, cl, diags)) {
    print(err, diags);
    return 1;
  }
  const std::filesystem::path machine_path = resolve_machine(rq.machine, rq.cl);
  if (machine_path.empty()) {
    err << "error: machine '" << rq.machine << "' not found (a path, or a name in machines/)\n";
    return 2;
  }
  machines::LoadResult lr = machines::load(machine_path);
  if (!lr.config) {
    print(err, lr.diagnostics);
    return 1;
  }
  const machines::MachineConfig& mc = *lr.config;
  post::PostOptions options = rq.options;
  if (rq.offsets) {
    offsets::Store store = interp::make_store(mc.nominal);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(*rq.offsets, ec)) {
      err << rq.offsets->string() << ": error: cannot open offsets file (no such file)\n";
      return 1;
    }
    if (!store.load(*rq.offsets, diags)) {
      print(err, diags);
      return 1;
    }
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    const char* axes[] = {"X", "Y", "Z"};
    for (int k = 0; k < 3; ++k) {
      const int i = mc.nominal.find_axis(axes[k]);
      if (i >= 0) p(k) = store.work(offsets::kG54)[static_cast<size_t>(i)];
    }
    options.pivot = p;
  }
  post::PostResult result;
  const bool ok = post::postprocess(mc, cl, options, result, diags);
  print(err, diags);
  if (!ok) return 1;
  if (!rq.output) {
    out << result.program;
    return 0;
  }
  AtomicOutput file;
  std::string error;
  if (!file.open(*rq.output, error)) {
    err << "error: " << error << '\n';
    return 1;
  }
  file.write(result.program);
  if (!file.commit(error)) {
    err << "error: " << error << '\n';
    return 1;
  }
  out << fmt::format("{}: {} cutter locations posted for {} on {} (G54 pivot X{} Y{} Z{}), {} lines\n",
                     rq.output->string(), cl.points.size(), kin::mode_name(options.mode), mc.name,
                     post::nc_number(result.pivot.x()), post::nc_number(result.pivot.y()),
                     post::nc_number(result.pivot.z()), result.lines);
  return 0;
}

}  // namespace pivot::app

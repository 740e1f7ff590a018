// Uses pivot::kinematics (forward kinematics, the shared least-squares
// solver, units), pivot::params and pivot::interpreter (a two-block NC
// program on a three-axis machine) through the installed headers and checks
// the results against closed forms: exit 0 only if they agree.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "pivot/kinematics/kinematics.hpp"
#include "pivot/kinematics/least_squares.hpp"
#include "pivot/kinematics/units.hpp"
#include "pivot/params/store.hpp"
#include "pivot/interp/controller.hpp"
#include "pivot/offsets/store.hpp"

namespace {

/// r(x) = (x0 - 3, 10 (x1 - x0^2)): minimum at (3, 9).
struct Bowl {
  int num_residuals() const { return 2; }
  bool residual(const Eigen::Vector2d& x, Eigen::Vector2d& r) const {
    r << x(0) - 3.0, 10.0 * (x(1) - x(0) * x(0));
    return true;
  }
};

struct CountMotions : pivot::interp::MotionSink {
  int n = 0;
  void on_motion(const pivot::interp::Motion&) override { ++n; }
};

}  // namespace

int main() {
  using namespace pivot;
  int failures = 0;
  // A three-axis machine X, Y, Z: the tool tip is the joint vector minus the tool length along Z.
  kin::MachineModel m;
  for (int i = 0; i < 3; ++i) {
    kin::Axis a;
    a.name = std::string(1, "XYZ"[i]);
    a.type = kin::AxisType::Linear;
    a.direction = Eigen::Vector3d::Unit(i);
    m.axes.push_back(a);
    m.tool_chain.push_back(i);
  }
  kin::Joints q(3);
  q << 10.0, -20.0, 30.0;
  const Eigen::Vector3d tip = kin::tool_pose(m, q, 0.0).tip;
  if ((tip - Eigen::Vector3d(10.0, -20.0, 30.0)).norm() > 1e-12) {
    std::printf("forward: tip %g %g %g\n", tip.x(), tip.y(), tip.z());
    ++failures;
  }
  Eigen::Vector2d x(0.0, 0.0);
  const kin::lsq::Summary s = kin::lsq::solve<kin::lsq::Sizes<2, 2>>(Bowl{}, x);
  if (s.termination != kin::lsq::Termination::Converged || std::abs(x(0) - 3.0) > 1e-8 || std::abs(x(1) - 9.0) > 1e-7) {
    std::printf("lsq: %s at %g %g\n", kin::lsq::termination_name(s.termination), x(0), x(1));
    ++failures;
  }
  if (std::abs(kin::units::rad_to_deg(kin::units::kPi) - 180.0) > 1e-12) ++failures;
  // The interpreter: G0 to (1, 2, 3) then G91 G1 X5. F600 ends at (6, 2, 3).
  {
    std::ofstream("pivot_consumer.nc") << "G21 G90 G0 X1. Y2. Z3.\nG91 G1 X5. F600.\nM30\n";
    offsets::Store off({"X", "Y", "Z"}, {false, false, false});
    interp::Controller controller(m, off);
    CountMotions sink;
    std::vector<Diagnostic> diags;
    const bool ok = controller.run_file("pivot_consumer.nc", sink, diags);
    const kin::Joints& at = controller.machine_position();
    if (!ok || sink.n != 2 || std::abs(at(0) - 6.0) > 1e-12 || std::abs(at(1) - 2.0) > 1e-12 ||
        std::abs(at(2) - 3.0) > 1e-12) {
      std::printf("interpreter: ok=%d motions=%d at %g %g %g\n", ok, sink.n, at(0), at(1), at(2));
      ++failures;
    }
  }
  const params::Store store;  // defaults: parameter write enable off
  if (store.pwe()) ++failures;
  std::printf("pivot consumer: %s\n", failures == 0 ? "ok" : "FAILED");
  return failures == 0 ? 0 : 1;
}

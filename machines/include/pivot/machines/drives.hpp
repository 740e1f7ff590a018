#pragma once
// The `drives:` section of a machine file: per-axis rigid-body drive data
// (m q'' + c q' = u - d, the units of the seed paper: V s^2/mm, V s/mm for
// linear axes, V s^2/rad, V s/rad for rotary ones), Coulomb friction, encoder
// resolution, the controller gains (sliding mode, eq. 12 / Table 2 of
// seeds/five-axis-contouring-errors-part1.txt, and a P-PI cascade), the
// servo period and the feed planning of the servo reference. Validated by
// machines::load; every value remembers where it was written so that later
// checks (the sampled-loop stability check of `pivot servo --strict`) can
// point at file:line:col.
//
//   drives:
//     period_s: 0.001              # servo period T (> 0, <= 0.1)
//     controller: smc              # smc | ppi
//     ks_policy: clamp             # printed | clamp (see docs/servo.md)
//     ks_clamp_ratio: 0.5          # clamp: Ks <= ratio * m / T
//     encoder_quantisation: false  # round measured positions to the resolution
//     feed_mm_per_s: 50            # cruise feed of the analytic paths
//     accel_mm_per_s2: 1500        # peak path acceleration
//     profile: cubic               # cubic | scurve
//     jerk_mm_per_s3: 60000        # scurve only
//     friction_tune_peak_um: 300   # optional: root-search the rotary Coulomb
//                                  # friction so the largest true tip contour
//                                  # error of the built-in path equals this
//     axes:
//       X: {m: 0.00162, c: 0.00681, coulomb_V: 0.2, encoder: 0.0029,
//           wn: 200, ks: 7, gamma: 25, kp: 50, kv: 0.5, ki: 60,
//           vmax: 500, amax: 10000}
//
// Units per axis: encoder, vmax, amax in mm / mm/s / mm/s^2 (linear) or
// rad / rad/s / rad/s^2 (rotary); wn rad/s; ks V per (mm/s or rad/s);
// gamma V per (mm or rad) per s; kp 1/s; kv V s/mm (V s/rad); ki 1/s.

#include <optional>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::machines {

struct AxisDrive {
  std::string axis;                        // axis name of the machine ("X", "A", ...)
  double m = 0.0;                          // equivalent inertia, V s^2/mm or V s^2/rad (> 0)
  double c = 0.0;                          // viscous damping, V s/mm or V s/rad (>= 0)
  double coulomb_V = 0.0;                  // Coulomb friction (>= 0)
  double bias_V = 0.0;                     // constant disturbance (gravity, cable drag)
  double encoder = 0.0;                    // encoder resolution (> 0 when quantising)
  double wn = 0.0, ks = 0.0, gamma = 0.0;  // sliding mode (Table 2)
  double kp = 0.0, kv = 0.0, ki = 0.0;     // P-PI cascade
  double vmax = 1e9, amax = 1e9;           // per-axis limits for feed planning
  SourceLocation where;                    // the axis entry
  SourceLocation where_ks;                 // its `ks` value (stability errors point here)
};

enum class ServoController { Smc, Ppi };
enum class KsPolicy { Printed, Clamp };
enum class FeedProfile { Cubic, SCurve };

struct Drives {
  double period_s = 1e-3;
  ServoController controller = ServoController::Smc;
  KsPolicy ks_policy = KsPolicy::Clamp;
  double ks_clamp_ratio = 0.5;
  bool encoder_quantisation = false;
  double feed_mm_per_s = 50.0;
  double accel_mm_per_s2 = 1500.0;
  FeedProfile profile = FeedProfile::Cubic;
  double jerk_mm_per_s3 = 60000.0;
  std::optional<double> friction_tune_peak_um;
  std::vector<AxisDrive> axes;  // in machine axis order
  SourceLocation where;         // the `drives` key
};

}  // namespace pivot::machines

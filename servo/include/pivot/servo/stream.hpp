#pragma once
// An NC program's servo reference in planning windows, followed by the
// drives period by period without keeping the program (`pivot run --servo`,
// docs/servo.md "pivot run --servo"). Each window (piece) is a planned
// PolylineReference that starts and ends at rest: the program is cut at its
// exact stops (G00, G04, G09, G61, program end), where the planner of the
// whole program decouples anyway, so the reference is the one `pivot servo
// --path` follows; a window that reaches the knot limit is closed with an
// exact stop (the look-ahead buffer, documented). The drives (DriveSet) run
// across the windows on one time grid k T from the program start.

#include <deque>
#include <functional>
#include <memory>

#include "pivot/machines/drives.hpp"
#include "pivot/servo/drive.hpp"
#include "pivot/servo/joint_path.hpp"

namespace pivot::servo {

struct StreamOptions {
  double rotary_coulomb_V = -1.0;     // >= 0: overrides the rotary Coulomb friction (RunOptions)
  bool friction_feedforward = false;  // RunOptions::friction_feedforward
  /// The drives follow the reference exactly (no lag): a check of
  /// everything around the drives (the trace then equals the plain trace).
  bool ideal = false;
};

/// One servo period [t, t + T] as the stream ran it.
struct StreamPeriod {
  double t = 0;        // s from the program start
  RefSample ref;       // the reference at t (local path coordinate ref.l)
  int piece = 0;       // window of ref
  Vec5 q;              // actual positions at t
  Vec5 u;              // voltages held over the period (0 when ideal)
  int next_piece = 0;  // window of the reference at t + T
  double next_s = 0;   // its path coordinate there
};

class ServoStream {
 public:
  ServoStream(const machines::Drives& d, const StreamOptions& o);
  /// The next window (number pieces_appended() before the call); it starts
  /// at rest where the previous one ended.
  void append(PolylineReference piece);
  int pieces_appended() const { return base_ + static_cast<int>(pieces_.size()); }
  /// Runs every period whose reference is known (the reference one period
  /// ahead lies in an appended window); `final`: the program has ended, run
  /// to its end. `on_period` sees each period once, in order.
  void run(bool final, const std::function<void(const StreamPeriod&)>& on_period);
  /// Earliest time in [a, b] at which window `piece` reaches its path
  /// coordinate `s` (bisection on its feed law; b if it does not).
  double time_at(int piece, double s, double a, double b) const;
  /// Actual positions `dt` (0..T) into the period last run.
  Vec5 actual_in_period(double dt) const;
  /// Actual positions now (after the last period run).
  Vec5 actual() const;
  double period_s() const { return d_.period_s; }
  /// Windows held now (memory: at most the current and the next).
  std::size_t pieces_held() const { return pieces_.size(); }

 private:
  struct Piece {
    PolylineReference ref;
    double t0 = 0;
    double end() const { return t0 + ref.duration_s(); }
  };
  const Piece* find(double t, int& index) const;
  RefSample at(double t, int& index) const;
  const machines::Drives& d_;
  StreamOptions o_;
  std::deque<Piece> pieces_;
  int base_ = 0;  // index of pieces_.front()
  std::unique_ptr<DriveSet> drives_;
  long k_ = 0;      // next period
  Vec5 q_prev_;     // reference one period before k_
  RefSample next_;  // reference at k_ T
  int next_piece_ = 0;
  double last_t_ = 0;  // start of the period last run
  double end_ = 0;     // end of the last appended window
};

}  // namespace pivot::servo

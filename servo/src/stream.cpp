#include "pivot/servo/stream.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "pivot/servo/experiment.hpp"

namespace pivot::servo {
namespace {

constexpr double kReachedMm = 1e-9;  // a path coordinate within this is reached
constexpr double kTimeEps = 1e-13;   // s: bisection resolution

}  // namespace

ServoStream::ServoStream(const machines::Drives& d, const StreamOptions& o) : d_(d), o_(o) {}

void ServoStream::append(PolylineReference piece) {
  const double t0 = end_;
  pieces_.push_back(Piece{std::move(piece), t0});
  end_ = pieces_.back().end();
  if (!drives_) {  // at rest at the start of the first window
    int index = 0;
    next_ = at(0.0, index);
    next_piece_ = index;
    q_prev_ = next_.q;
    drives_ = std::make_unique<DriveSet>(d_, next_.q, o_.rotary_coulomb_V, o_.friction_feedforward);
  }
}

const ServoStream::Piece* ServoStream::find(double t, int& index) const {
  if (pieces_.empty()) return nullptr;
  std::size_t i = 0;
  while (i + 1 < pieces_.size() && t >= pieces_[i].end()) ++i;
  index = base_ + static_cast<int>(i);
  return &pieces_[i];
}

RefSample ServoStream::at(double t, int& index) const {
  const Piece* p = find(t, index);
  RefSample r = p->ref.at(std::clamp(t - p->t0, 0.0, p->ref.duration_s()));
  r.t = t;
  return r;
}

void ServoStream::run(bool final, const std::function<void(const StreamPeriod&)>& on_period) {
  if (pieces_.empty()) return;
  const double T = d_.period_s;
  for (;;) {
    const double t = static_cast<double>(k_) * T;
    // As run_reference: the last period starts at the first grid time at
    // or after the end; before the end, the reference at t + T must be known.
    if (final ? k_ > 0 && static_cast<double>(k_ - 1) * T >= end_ - 1e-9 * T : t + T >= end_) break;
    StreamPeriod p;
    p.t = t;
    p.ref = next_;
    p.piece = next_piece_;
    next_ = at(t + T, p.next_piece);
    next_piece_ = p.next_piece;
    p.next_s = next_.l;
    differenced_feedforward(p.ref, q_prev_, next_.q, T);
    q_prev_ = p.ref.q;
    if (o_.ideal) {
      p.q = p.ref.q;
      p.u = Vec5::Zero();
    } else {
      p.q = drives_->position();
      p.u = drives_->step(p.ref.q, p.ref.qd, p.ref.qdd);
    }
    last_t_ = t;
    ++k_;
    on_period(p);
    // Windows that ended before this period are no longer needed.
    while (pieces_.size() > 1 && pieces_.front().end() < t) {
      pieces_.pop_front();
      ++base_;
    }
  }
}

double ServoStream::time_at(int piece, double s, double a, double b) const {
  const std::size_t i = static_cast<std::size_t>(piece - base_);
  if (piece < base_ || i >= pieces_.size()) return b;
  const Piece& p = pieces_[i];
  a = std::max(a, p.t0);
  b = std::min(b, p.end());
  if (!(b > a)) return std::max(a, b);
  auto reached = [&](double t) { return p.ref.feed_at(t - p.t0).s >= s - kReachedMm; };
  if (reached(a)) return a;
  if (!reached(b)) return b;
  while (b - a > kTimeEps) {
    const double mid = 0.5 * (a + b);
    (reached(mid) ? b : a) = mid;
  }
  return b;
}

Vec5 ServoStream::actual_in_period(double dt) const {
  if (o_.ideal) {
    int index = 0;
    return at(last_t_ + dt, index).q;
  }
  return drives_->position_in_last_period(dt);
}

Vec5 ServoStream::actual() const {
  if (!drives_) return Vec5::Zero();
  if (o_.ideal) return next_.q;
  return drives_->position();
}

}  // namespace pivot::servo

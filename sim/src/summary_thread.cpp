#include "pivot/sim/summary_thread.hpp"

#include <cstring>
#include <system_error>

#if defined(__x86_64__)
#include <immintrin.h>  // _mm_stream_si64, _mm_sfence
#endif

namespace pivot::sim {
namespace {

// The batch's values are written with stores that bypass the cache
// (x86-64 movnti). A plain store must first take the line from the worker's
// cache, which read it one round of the ring before: measured on the
// 1M-block bench program (tools/bench.md), that made the run slower on two
// threads than on one. The stores are weakly ordered:
// publish_stores() fences them before a batch is handed over. Under
// ThreadSanitizer they are plain stores: it does not see movnti, and it is
// there to check the hand-over.
#if defined(__x86_64__) && !defined(__SANITIZE_THREAD__)
#define PIVOT_STREAM_STORES 1
#endif
inline void stream_store(double* p, double x) {
#if defined(PIVOT_STREAM_STORES)
  long long bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  _mm_stream_si64(reinterpret_cast<long long*>(p), bits);
#else
  *p = x;
#endif
}

inline void publish_stores() {
#if defined(PIVOT_STREAM_STORES)
  _mm_sfence();
#endif
}

}  // namespace

SummaryThread::SummaryThread(SummarySink& summary)
    : summary_(summary), batches_(std::make_unique_for_overwrite<Batch[]>(kBatches)), open_(&batches_[0]) {
  try {
    worker_ = std::thread([this] { work(); });
  } catch (const std::system_error&) {
    finished_ = true;  // no thread to be had: every motion is evaluated on the calling thread
  }
}

SummaryThread::~SummaryThread() { finish(); }

bool SummaryThread::same_context(const interp::Motion& m) const {
  if (open_->contexts_used == 0) return false;
  const Context& c = open_->contexts[open_->contexts_used - 1];
  const SummaryPoint& p = c.point;
  return c.axes == m.end.size() && p.belief == m.belief && p.belief_pose == m.belief_pose &&
         p.tool_length_mm == m.tool_length_mm && p.physical_tool_length_mm == m.physical_tool_length_mm &&
         p.work_origin_mm == m.work_origin_mm;
}

void SummaryThread::open_context(const interp::Motion& m) {
  Context& c = open_->contexts[open_->contexts_used++];
  c.first_point = open_->points;
  c.axes = static_cast<int>(m.end.size());
  c.point.belief = m.belief;
  c.point.belief_pose = m.belief_pose;
  c.point.tool_length_mm = m.tool_length_mm;
  c.point.physical_tool_length_mm = m.physical_tool_length_mm;
  c.point.work_origin_mm = m.work_origin_mm;
}

void SummaryThread::on_motion(const interp::Motion& m) {
  if (finished_) {
    summary_.on_motion(m);
    return;
  }
  const int n = static_cast<int>(m.end.size());
  if (open_->values_used + n + 1 > kBatchValues) hand_over();
  if (!same_context(m)) {
    if (open_->contexts_used == kBatchContexts) hand_over();
    open_context(m);
  }
  double* v = open_->values + open_->values_used;
  for (int i = 0; i < n; ++i) stream_store(v + i, m.end[i]);
  stream_store(v + n, m.start_time_s + m.duration_s);  // the sum SummarySink::on_motion takes
  open_->values_used += n + 1;
  ++open_->points;
}

void SummaryThread::hand_over() {
  publish_stores();  // the batch's values before the worker is told (the mutex orders the rest)
  std::unique_lock lock(mutex_);
  ++handed_;
  work_ready_.notify_one();
  // The next batch to fill is free once the worker is fewer than kBatches behind.
  work_done_.wait(lock, [&] { return handed_ - done_ < kBatches; });
  open_ = &batches_[handed_ % kBatches];
  open_->values_used = open_->points = open_->contexts_used = 0;
}

void SummaryThread::sync() {
  if (finished_) return;
  if (open_->points > 0) hand_over();
  std::unique_lock lock(mutex_);
  work_done_.wait(lock, [&] { return done_ == handed_; });
}

void SummaryThread::finish() {
  if (finished_) return;
  sync();
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  work_ready_.notify_one();
  worker_.join();
  finished_ = true;
}

void SummaryThread::evaluate(const Batch& b) {
  SummarySink& summary = summary_;  // not read again from this object, whose lines the calling thread uses
  const double* v = b.values;
  const int points = b.points, contexts = b.contexts_used;
  for (int c = 0, i = 0; c < contexts; ++c) {
    SummaryPoint p = b.contexts[c].point;
    const int axes = b.contexts[c].axes;
    p.end.resize(axes);
    const int end = c + 1 < contexts ? b.contexts[c + 1].first_point : points;
    for (; i < end; ++i, v += axes + 1) {
      for (int k = 0; k < axes; ++k) p.end[k] = v[k];
      p.end_time_s = v[axes];
      summary.add(p);
    }
  }
}

void SummaryThread::work() {
  std::unique_lock lock(mutex_);
  for (;;) {
    work_ready_.wait(lock, [&] { return stop_ || done_ < handed_; });
    if (done_ == handed_) return;  // stop_, and nothing left
    const Batch& b = batches_[done_ % kBatches];
    lock.unlock();
    evaluate(b);
    lock.lock();
    ++done_;
    work_done_.notify_one();
  }
}

}  // namespace pivot::sim

#pragma once
// The summary's evaluation on a second thread (pivot run without a trace;
// --one-thread turns it off): the interpreter's thread copies each motion's
// end values into a batch and goes on; a worker thread evaluates the
// batches, in order, into a SummarySink. The figures are those of the
// SummarySink alone, bit for bit: the same points, the same operations, the
// same order (tests/app/summary_thread_test.cpp). Memory is fixed: kBatches
// batches, allocated once (827 648 bytes, sizeof measured).
//
// The points refer to the controller's belief models, which a program can
// change in place (a new G54 pivot, a G10 L52 write to the P1970x page): the
// controller calls sync() first (interp::MotionSink::sync), and sync() waits
// until the worker has evaluated every point passed so far.

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include "pivot/interp/motion.hpp"
#include "pivot/sim/trace.hpp"

namespace pivot::sim {

// Cache-line aligned, the calling thread's fields apart from the worker's:
// a line written by one thread and read by the other moves between the
// cores at every access.
class alignas(64) SummaryThread final : public interp::MotionSink {
 public:
  static constexpr int kBatchValues = 24576;  // numbers per hand-over: 4096 points of five axes
  static constexpr int kBatchContexts = 64;   // changes of belief, lengths or frame per hand-over
  static constexpr int kBatches = 4;          // hand-overs in flight at most

  /// Starts the worker (when no thread can be started, every motion is
  /// evaluated on the calling thread). `summary` must outlive this object,
  /// and is read only after finish().
  explicit SummaryThread(SummarySink& summary);
  /// finish(), if not yet called.
  ~SummaryThread() override;
  SummaryThread(const SummaryThread&) = delete;
  SummaryThread& operator=(const SummaryThread&) = delete;

  /// Copies the motion's end point into the open batch (no allocation);
  /// hands the batch over when it is full, waiting only when kBatches are
  /// still being evaluated.
  void on_motion(const interp::Motion& m) override;
  /// Returns once every motion passed so far is in the summary.
  void sync() override;
  /// sync(), then stops the worker: the summary is complete. Motions passed
  /// after finish() are evaluated on the calling thread.
  void finish();

 private:
  // A batch is as small as it can be, since every byte of it goes from one
  // core to the other: per point only its axes' end values and its end time
  // (written past the cache, summary_thread.cpp); the rest of a SummaryPoint
  // (belief, lengths, frame) once per change, as a context that holds from
  // its first point on.
  struct Context {
    int first_point = 0;  // the batch's point from which it holds
    int axes = 0;         // values per point, the end time aside
    SummaryPoint point;   // every field but end and end_time_s
  };
  struct alignas(64) Batch {
    double values[kBatchValues];  // left uninitialised: a short run touches only the pages it writes
    Context contexts[kBatchContexts];
    int values_used = 0, points = 0, contexts_used = 0;
  };
  bool same_context(const interp::Motion& m) const;
  void open_context(const interp::Motion& m);
  void hand_over();  // the open batch to the worker (points > 0)
  void work();
  void evaluate(const Batch& b);

  SummarySink& summary_;
  std::unique_ptr<Batch[]> batches_;
  Batch* open_ = nullptr;  // the batch being filled: batches_[handed_ % kBatches]
  bool finished_ = false;  // the calling thread's: finish() ran
  alignas(64) std::mutex mutex_;
  std::condition_variable work_ready_;  // handed_ grew, or stop_
  std::condition_variable work_done_;   // done_ grew
  uint64_t handed_ = 0;                 // batches handed over (mutex_)
  uint64_t done_ = 0;                   // batches evaluated (mutex_)
  bool stop_ = false;                   // (mutex_)
  std::thread worker_;
};

}  // namespace pivot::sim

#pragma once
// The one thread that writes runs' samples, events and outcomes to the Store, and the SampleSink
// that feeds it from a simulation thread.
//
// Producers (simulation threads, through StoreSink) never touch SQLite: they append to a bounded
// in-memory queue under a mutex held for a push only. The writer thread drains the queue in
// batches, each batch one BEGIN IMMEDIATE transaction: a commit happens when `flush_interval` has
// passed since the last one, when `batch_values` values are waiting, when a producer waits for
// room, or at once for a run's start, finish or an explicit Flush(). Samples are transposed into
// per-run column chunks of kSamplesPerChunk; a partial chunk is written (and rewritten as it
// grows) at the end of every transaction, so a crash loses at most one flush interval.
//
// Bound and back-pressure: at most `capacity_values` sample values (and events, counted as 64
// values each) wait in the queue. A stored run keeps every sample: when the queue is full, the
// producer (a simulation thread, never an I/O thread) waits until the writer has taken the queue,
// so a run the disk cannot keep up with runs at the disk's pace instead of losing samples
// (dropping is for live viewers only, server/live/broadcaster.h). The wait ends early, the batch
// queued beyond the bound, when the run is stopped (StoreSink::Cancel: a stop never waits for the
// disk, and the run stops within one more batch per producer) or when the writer stops; a batch
// offered after the writer has ended is dropped and counted. Starts and finishes never wait and
// are never dropped.
//
// A failed transaction is rolled back and counted in stats() with its message; the writer goes
// on. Each run's counters (stored, dropped, its partial chunk) are restored to what the last
// commit holds, so a record never counts samples that were not committed: the samples of the
// failed batch count as dropped, and the runs that lost them end `storage_full`. The starts and
// finishes of the failed batch are retried at once in a transaction of their own; when the
// store cannot write (a full disk, Store::WriteRefusal), they wait in order and are retried at
// most every kProbeInterval until they commit (or the writer stops: the next server marks such
// runs interrupted), while samples and events are dropped (counted) without trying. At the
// store's size cap, samples and events are dropped the same way (the runs are being stopped)
// and the records written as usual.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "server/storage/store.h"
#include "sim/sink.h"

namespace wmrlab {

struct StoreWriterOptions {
  std::size_t capacity_values = std::size_t{8} << 20;  // 64 MiB of doubles waiting at most
  std::size_t batch_values = std::size_t{1} << 18;     // commit once 2 MiB of values wait
  // With the sink's 50 ms batches, a crash (kill -9) loses at most about 150 ms of samples.
  std::chrono::milliseconds flush_interval{100};
};

struct StoreWriterStats {
  std::uint64_t samples_written = 0;
  std::uint64_t samples_dropped = 0;  // not written: the store could not, or the writer had ended
  std::uint64_t events_dropped = 0;
  std::uint64_t transactions = 0;
  std::uint64_t failed_transactions = 0;
  std::uint64_t records_pending = 0;  // starts and finishes waiting for the store to write again
  std::uint64_t producer_waits = 0;   // pushes that waited for room in the queue (back-pressure)
  double producer_wait_seconds = 0;   // their waiting, added up
  std::string last_error;
};

// Consecutive samples of one run, row-major: values[i * width + c] is channel c of sample
// first_seq + i.
struct SampleBatch {
  std::uint64_t first_seq = 0;
  std::size_t width = 0;
  std::vector<double> values;
  std::size_t count() const { return width ? values.size() / width : 0; }
};

class StoreWriter {
 public:
  explicit StoreWriter(Store& store, StoreWriterOptions options = {});
  // Stops after writing everything queued.
  ~StoreWriter();
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;

  // Producer side: thread-safe, never runs SQLite. RunStarted and RunFinished never wait.
  void RunStarted(std::int64_t run_id, const ChannelLayout& layout);
  // Waits while the queue is full (see the header comment) unless `cancel` is set or becomes set
  // (WakeProducers wakes the wait). False only when the writer has ended and the batch was
  // dropped; the batch's buffer is recycled then.
  bool PushSamples(std::int64_t run_id, SampleBatch&& batch, const std::atomic<bool>* cancel = nullptr);
  bool PushEvent(std::int64_t run_id, const RunEvent& event, const std::atomic<bool>* cancel = nullptr);
  void RunFinished(std::int64_t run_id, const RunOutcome& outcome);
  // A cleared buffer from the recycling pool (allocates only when the pool is empty).
  std::vector<double> TakeBuffer();

  // Wakes the producers waiting for room so that they look at their `cancel` flag again.
  void WakeProducers();

  // Blocks until everything queued before the call is committed (or failed).
  void Flush();
  // Writes what is queued, then ends the thread. Idempotent.
  void Stop();

  StoreWriterStats stats() const;

 private:
  struct Start {
    std::int64_t run_id;
    std::vector<std::string> channels;
    std::vector<std::string> units;
    std::int64_t started_at_ms;
  };
  struct Samples {
    std::int64_t run_id;
    SampleBatch batch;
  };
  struct Event {
    std::int64_t run_id;
    RunEvent event;
  };
  struct Finish {
    std::int64_t run_id;
    RunOutcome outcome;
    std::int64_t ended_at_ms;
  };
  struct FlushMarker {
    std::shared_ptr<std::promise<void>> done;
  };
  using Message = std::variant<Start, Samples, Event, Finish, FlushMarker>;

  // The writer thread's view of one active run.
  struct RunState {
    std::size_t width = 0;
    std::vector<std::vector<double>> chunk;  // columns of the chunk being filled
    std::int64_t chunk_index = 0;
    std::uint64_t chunk_first_seq = 0;
    bool chunk_stored = false;   // the current chunk has rows in the store (committed or in this transaction)
    std::uint64_t next_seq = 0;  // seq expected next; a gap means dropped samples
    std::int64_t stored = 0;     // samples stored (full chunks + current chunk)
    std::int64_t dropped = 0;
    bool dirty = false;          // current chunk or counts changed since the last commit
  };

  void Enqueue(Message message, std::size_t weight, bool urgent);
  // mutex_ held by `lock`: waits until `weight` values fit in the queue, the queue is empty, the
  // writer stops or `cancel` is set. False when the writer has ended (nothing would write it).
  bool WaitForRoom(std::unique_lock<std::mutex>& lock, std::size_t weight, const std::atomic<bool>* cancel);
  void Loop();
  void WriteBatch(std::deque<Message>& messages);
  // One transaction over `messages`; on failure the runs' state is restored and false returned
  // with the error (and whether it was a storage-full one).
  bool TryTransaction(std::deque<Message*>& messages, std::string& error, bool& storage_full);
  // Retries the waiting starts and finishes; single messages that fail for another reason than a
  // full store are dropped, so one bad record cannot block the rest.
  void RetryPending();
  // A sample batch or event that will not be written: counted, and the run marked as having lost
  // samples to the store.
  void CountLost(const Message& message);
  void Apply(StoreWriteTransaction& tx, Message& message);
  void AppendSamples(StoreWriteTransaction& tx, std::int64_t run_id, RunState& run, const SampleBatch& batch);
  void WriteCurrentChunk(StoreWriteTransaction& tx, std::int64_t run_id, RunState& run);
  void CloseChunk(StoreWriteTransaction& tx, std::int64_t run_id, RunState& run);

  Store& store_;
  StoreWriterOptions options_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable room_;  // producers waiting for room in the queue
  std::size_t producers_waiting_ = 0;
  bool ended_ = false;            // the writer thread has returned: nothing more is written
  std::deque<Message> queue_;
  std::size_t queued_values_ = 0;
  bool urgent_ = false;
  bool stopping_ = false;
  std::vector<std::vector<double>> buffer_pool_;
  StoreWriterStats stats_;

  std::map<std::int64_t, RunState> runs_;  // writer thread only
  std::uint64_t batch_appended_ = 0;       // writer thread only: samples added in this batch
  std::deque<Message> pending_;            // writer thread only: starts and finishes to retry
  std::map<std::int64_t, std::int64_t> lost_;  // writer thread only: run -> samples lost to the store
  std::chrono::steady_clock::time_point last_retry_{};  // writer thread only
  std::thread thread_;
};

// Copies each sample into a batch and hands full batches (or every `max_delay` of wall time) to
// the StoreWriter. Runs on the simulation thread: no SQLite; it waits only when the writer's queue
// is full (back-pressure, see StoreWriter) and not once Cancel() was called; allocation only when
// the writer's buffer pool is empty.
class StoreSink : public SampleSink {
 public:
  StoreSink(StoreWriter& writer, std::int64_t run_id, std::size_t batch_samples = 256,
            std::chrono::milliseconds max_delay = std::chrono::milliseconds(50));
  void OnStart(const ChannelLayout& layout) override;
  void OnSample(const Sample& sample) override;
  void OnEvent(const RunEvent& event) override;
  void OnFinish(const RunOutcome& outcome) override;

  std::uint64_t batches_dropped() const { return batches_dropped_; }
  // Thread-safe: the run is stopping; its pushes no longer wait for room (a waiting one returns).
  void Cancel();

 private:
  void PushBatch();

  StoreWriter& writer_;
  std::int64_t run_id_;
  std::size_t batch_samples_;
  std::chrono::milliseconds max_delay_;
  SampleBatch batch_;
  std::chrono::steady_clock::time_point batch_started_;
  std::uint64_t batches_dropped_ = 0;
  std::atomic<bool> cancelled_{false};
};

}  // namespace wmrlab

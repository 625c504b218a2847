#include "server/storage/store_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace wmrlab {
namespace {

// An event costs about as much queue memory as this many sample values.
constexpr std::size_t kEventWeight = 64;
constexpr std::size_t kMaxPooledBuffers = 64;

}  // namespace

StoreWriter::StoreWriter(Store& store, StoreWriterOptions options)
    : store_(store), options_(options), thread_([this] { Loop(); }) {}

StoreWriter::~StoreWriter() { Stop(); }

void StoreWriter::Stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  room_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void StoreWriter::WakeProducers() {
  // Under the mutex: a producer between its check of `cancel` and its wait cannot miss this.
  std::lock_guard lock(mutex_);
  room_.notify_all();
}

bool StoreWriter::WaitForRoom(std::unique_lock<std::mutex>& lock, std::size_t weight, const std::atomic<bool>* cancel) {
  auto fits = [&] {
    return queued_values_ == 0 || queued_values_ + weight <= options_.capacity_values || stopping_ ||
           (cancel && cancel->load(std::memory_order_relaxed));
  };
  if (!fits()) {
    // The writer takes the queue at once when someone waits (Loop's predicate), not at its next
    // flush interval.
    const auto since = std::chrono::steady_clock::now();
    ++producers_waiting_;
    wake_.notify_one();
    room_.wait(lock, fits);
    --producers_waiting_;
    ++stats_.producer_waits;
    stats_.producer_wait_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
  }
  return !ended_;
}

void StoreWriter::Enqueue(Message message, std::size_t weight, bool urgent) {
  bool wake = false;
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(std::move(message));
    queued_values_ += weight;
    urgent_ = urgent_ || urgent;
    wake = urgent || queued_values_ >= options_.batch_values;
  }
  if (wake) wake_.notify_one();
}

void StoreWriter::RunStarted(std::int64_t run_id, const ChannelLayout& layout) {
  Enqueue(Start{run_id, layout.names, layout.units, UnixMillisNow()}, 0, /*urgent=*/true);
}

bool StoreWriter::PushSamples(std::int64_t run_id, SampleBatch&& batch, const std::atomic<bool>* cancel) {
  const std::size_t weight = batch.values.size();
  bool wake = false;
  {
    std::unique_lock lock(mutex_);
    if (!WaitForRoom(lock, weight, cancel)) {
      stats_.samples_dropped += batch.count();
      if (buffer_pool_.size() < kMaxPooledBuffers) {
        batch.values.clear();
        buffer_pool_.push_back(std::move(batch.values));
      }
      return false;
    }
    queue_.push_back(Samples{run_id, std::move(batch)});
    queued_values_ += weight;
    wake = queued_values_ >= options_.batch_values;
  }
  if (wake) wake_.notify_one();
  return true;
}

bool StoreWriter::PushEvent(std::int64_t run_id, const RunEvent& event, const std::atomic<bool>* cancel) {
  bool wake = false;
  {
    std::unique_lock lock(mutex_);
    if (!WaitForRoom(lock, kEventWeight, cancel)) {
      ++stats_.events_dropped;
      return false;
    }
    queue_.push_back(Event{run_id, event});
    queued_values_ += kEventWeight;
    wake = queued_values_ >= options_.batch_values;
  }
  if (wake) wake_.notify_one();
  return true;
}

void StoreWriter::RunFinished(std::int64_t run_id, const RunOutcome& outcome) {
  Enqueue(Finish{run_id, outcome, UnixMillisNow()}, 0, /*urgent=*/true);
}

std::vector<double> StoreWriter::TakeBuffer() {
  std::lock_guard lock(mutex_);
  if (buffer_pool_.empty()) return {};
  std::vector<double> buffer = std::move(buffer_pool_.back());
  buffer_pool_.pop_back();
  return buffer;
}

void StoreWriter::Flush() {
  auto done = std::make_shared<std::promise<void>>();
  std::future<void> finished = done->get_future();
  {
    std::lock_guard lock(mutex_);
    if (!thread_.joinable() || stopping_) return;  // Stop() already wrote everything
  }
  Enqueue(FlushMarker{std::move(done)}, 0, /*urgent=*/true);
  finished.wait();
}

StoreWriterStats StoreWriter::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void StoreWriter::Loop() {
  std::unique_lock lock(mutex_);
  auto last_commit = std::chrono::steady_clock::now();
  while (true) {
    wake_.wait_until(lock, last_commit + options_.flush_interval,
                     [this] {
                       // A waiting producer needs values taken; with none queued it is about to go on.
                       return stopping_ || urgent_ || (producers_waiting_ > 0 && queued_values_ > 0) ||
                              queued_values_ >= options_.batch_values;
                     });
    if (queue_.empty()) {
      if (store_.cannot_write()) {
        lock.unlock();
        store_.WriteRefusal();  // probes (at most every kProbeInterval), so the store recovers by itself
        lock.lock();
      }
      const bool retry_due = !pending_.empty() && (stopping_ || std::chrono::steady_clock::now() - last_retry_ >= kProbeInterval);
      if (retry_due) {
        lock.unlock();
        RetryPending();  // on stopping: a last try; what still cannot be written is left to recovery
        lock.lock();
      }
      if (stopping_) {
        ended_ = true;
        room_.notify_all();
        return;
      }
      last_commit = std::chrono::steady_clock::now();
      continue;
    }
    std::deque<Message> messages;
    messages.swap(queue_);
    queued_values_ = 0;
    urgent_ = false;
    lock.unlock();
    room_.notify_all();  // the queue is empty again (what was taken is held here until written)

    WriteBatch(messages);

    // Hand sample buffers back for reuse, so producers stop allocating once warm.
    std::vector<std::vector<double>> recycled;
    for (auto& message : messages)
      if (auto* samples = std::get_if<Samples>(&message)) recycled.push_back(std::move(samples->batch.values));
    lock.lock();
    for (auto& buffer : recycled) {
      if (buffer_pool_.size() >= kMaxPooledBuffers) break;
      buffer.clear();
      buffer_pool_.push_back(std::move(buffer));
    }
    last_commit = std::chrono::steady_clock::now();
  }
}

void StoreWriter::CountLost(const Message& message) {
  std::lock_guard lock(mutex_);
  if (const auto* samples = std::get_if<Samples>(&message)) {
    stats_.samples_dropped += samples->batch.count();
    lost_[samples->run_id] += static_cast<std::int64_t>(samples->batch.count());
  } else if (const auto* event = std::get_if<Event>(&message)) {
    ++stats_.events_dropped;
    lost_[event->run_id] += 0;
  }
}

void StoreWriter::WriteBatch(std::deque<Message>& messages) {
  // Starts and finishes stay; samples and events of a batch that cannot be written are lost.
  auto keep_records = [this](std::deque<Message>& batch) {
    for (auto& message : batch) {
      if (std::holds_alternative<Start>(message) || std::holds_alternative<Finish>(message)) pending_.push_back(std::move(message));
      else if (!std::holds_alternative<FlushMarker>(message)) CountLost(message);
    }
  };
  if (store_.cannot_write()) store_.WriteRefusal();  // a probe, at most every kProbeInterval
  if (store_.cannot_write()) {
    // No point offering samples to a full disk every flush interval: drop them (the runs are
    // being stopped, server/live/run_manager.cc) and keep the records for the next retry.
    keep_records(messages);
    if (std::chrono::steady_clock::now() - last_retry_ >= kProbeInterval) RetryPending();
  } else {
    // At the size cap the runs are being stopped; what they still record is not written, so the
    // store overshoots its cap by one batch at most, not by the whole queue.
    const bool at_cap = store_.write_state() == "over_size_cap";
    std::deque<Message*> items;
    for (auto& message : pending_) items.push_back(&message);  // older than anything in `messages`
    for (auto& message : messages) {
      if (std::holds_alternative<FlushMarker>(message)) continue;
      if (at_cap && (std::holds_alternative<Samples>(message) || std::holds_alternative<Event>(message))) CountLost(message);
      else items.push_back(&message);
    }
    std::string error;
    bool storage_full = false;
    if (TryTransaction(items, error, storage_full)) {
      pending_.clear();
    } else {
      std::fprintf(stderr, "wmrlab store writer: transaction failed, its samples are lost: %s\n", error.c_str());
      if (storage_full) store_.MarkCannotWrite(error);
      for (Message* item : items)
        if (std::holds_alternative<Samples>(*item) || std::holds_alternative<Event>(*item)) CountLost(*item);
      for (auto& message : messages)
        if (std::holds_alternative<Start>(message) || std::holds_alternative<Finish>(message))
          pending_.push_back(std::move(message));
      RetryPending();  // at once: a start or a finish often fits where a batch of samples did not
    }
  }
  {
    std::lock_guard lock(mutex_);
    stats_.records_pending = pending_.size();
  }
  for (auto& message : messages)
    if (auto* marker = std::get_if<FlushMarker>(&message)) marker->done->set_value();
}

bool StoreWriter::TryTransaction(std::deque<Message*>& messages, std::string& error, bool& storage_full) {
  // What the last commit holds, to go back to when this transaction rolls back.
  std::map<std::int64_t, RunState> committed = runs_;
  batch_appended_ = 0;
  try {
    auto tx = store_.BeginWrite();
    for (Message* message : messages) Apply(*tx, *message);
    for (auto& [run_id, run] : runs_) {
      if (!run.dirty) continue;
      WriteCurrentChunk(*tx, run_id, run);
      tx->SetSampleCount(run_id, run.stored, run.dropped);
      run.dirty = false;
    }
    tx->Commit();
  } catch (const std::exception& e) {
    runs_ = std::move(committed);
    error = e.what();
    storage_full = IsStorageFullError(e);
    std::lock_guard lock(mutex_);
    ++stats_.failed_transactions;
    stats_.last_error = error;
    return false;
  }
  for (Message* message : messages)
    if (const auto* finish = std::get_if<Finish>(message)) lost_.erase(finish->run_id);
  store_.MeasureSize();  // the size cap is judged on every commit
  std::lock_guard lock(mutex_);
  ++stats_.transactions;
  stats_.samples_written += batch_appended_;
  return true;
}

void StoreWriter::RetryPending() {
  last_retry_ = std::chrono::steady_clock::now();
  if (pending_.empty()) return;
  std::deque<Message*> all;
  for (auto& message : pending_) all.push_back(&message);
  std::string error;
  bool storage_full = false;
  if (TryTransaction(all, error, storage_full)) {
    pending_.clear();
  } else if (!storage_full) {
    // Not the disk: find the record at fault by trying each alone, and drop what fails.
    std::deque<Message> kept;
    for (auto& message : pending_) {
      std::deque<Message*> one{&message};
      bool full = false;
      if (TryTransaction(one, error, full)) continue;
      if (full) kept.push_back(std::move(message));
      else std::fprintf(stderr, "wmrlab store writer: dropping a run record that cannot be written: %s\n", error.c_str());
    }
    pending_.swap(kept);
  } else {
    store_.MarkCannotWrite(error);
  }
  std::lock_guard lock(mutex_);
  stats_.records_pending = pending_.size();
}

void StoreWriter::Apply(StoreWriteTransaction& tx, Message& message) {
  if (auto* start = std::get_if<Start>(&message)) {
    tx.MarkRunning(start->run_id, start->channels, start->started_at_ms, start->units);
    RunState run;
    run.width = start->channels.size();
    run.chunk.resize(run.width);
    for (auto& column : run.chunk) column.reserve(kSamplesPerChunk);
    runs_[start->run_id] = std::move(run);
  } else if (auto* samples = std::get_if<Samples>(&message)) {
    auto it = runs_.find(samples->run_id);
    if (it == runs_.end() || samples->batch.width != it->second.width) {
      // Samples without a start (or of another layout) have nowhere to go; a start still
      // waiting for a full store to write is why, usually.
      std::lock_guard lock(mutex_);
      stats_.samples_dropped += samples->batch.count();
      lost_[samples->run_id] += static_cast<std::int64_t>(samples->batch.count());
      return;
    }
    AppendSamples(tx, samples->run_id, it->second, samples->batch);
  } else if (auto* event = std::get_if<Event>(&message)) {
    tx.AddEvent(event->run_id, event->event.t, event->event.kind, event->event.data);
  } else if (auto* finish = std::get_if<Finish>(&message)) {
    RunOutcome outcome = finish->outcome;
    auto it = runs_.find(finish->run_id);
    std::int64_t stored = 0;
    bool incomplete = lost_.count(finish->run_id) > 0;
    if (it != runs_.end()) {
      RunState& run = it->second;
      WriteCurrentChunk(tx, finish->run_id, run);
      // Samples the loop recorded after the last batch that reached us were dropped too.
      if (outcome.samples > run.next_seq) run.dropped += static_cast<std::int64_t>(outcome.samples - run.next_seq);
      tx.SetSampleCount(finish->run_id, run.stored, run.dropped);
      stored = run.stored;
      // A run without channels records nothing; any other must have every sample it recorded.
      incomplete = incomplete || (run.width > 0 && (run.dropped > 0 || stored < static_cast<std::int64_t>(outcome.samples)));
      runs_.erase(it);
    }
    if (incomplete) {
      // Whatever ended it, its record must not look complete: some of it never reached the disk.
      outcome.status = RunStatus::kStorageFull;
      outcome.message = "the store could not write all of this run (" +
                        (outcome.message.empty() ? std::string("the disk is full or the writer stopped") : outcome.message) +
                        "): " + std::to_string(stored) + " of " + std::to_string(outcome.samples) + " samples stored";
    }
    const std::optional<double> wall =
        std::isfinite(outcome.wall_seconds) ? std::optional<double>(outcome.wall_seconds) : std::nullopt;
    tx.Finish(finish->run_id, ToString(outcome.status), outcome.message, outcome.end_time,
              static_cast<std::int64_t>(std::min<std::uint64_t>(outcome.steps, std::numeric_limits<std::int64_t>::max())),
              wall, outcome.metrics, finish->ended_at_ms);
  }
}

void StoreWriter::AppendSamples(StoreWriteTransaction& tx, std::int64_t run_id, RunState& run,
                                const SampleBatch& batch) {
  if (batch.first_seq != run.next_seq) {
    // A gap: samples between were dropped on a full queue. Start a new chunk so that every
    // chunk holds consecutive samples (first_seq + i stays exact).
    if (batch.first_seq > run.next_seq) run.dropped += static_cast<std::int64_t>(batch.first_seq - run.next_seq);
    CloseChunk(tx, run_id, run);
    run.next_seq = batch.first_seq;
  }
  const std::size_t count = batch.count();
  std::size_t i = 0;
  while (i < count) {
    if (run.chunk[0].empty()) run.chunk_first_seq = run.next_seq;
    const std::size_t room = kSamplesPerChunk - run.chunk[0].size();
    const std::size_t take = std::min(room, count - i);
    // Transposed column by column into space sized once (no per-value capacity checks).
    const std::size_t have = run.chunk[0].size();
    const std::size_t width = run.width;
    for (std::size_t c = 0; c < width; ++c) {
      std::vector<double>& column = run.chunk[c];
      column.resize(have + take);
      double* const out = column.data() + have;
      const double* const in = batch.values.data() + i * width + c;
      for (std::size_t k = 0; k < take; ++k) out[k] = in[k * width];
    }
    i += take;
    run.next_seq += take;
    run.stored += static_cast<std::int64_t>(take);
    batch_appended_ += take;
    run.dirty = true;
    if (run.chunk[0].size() == kSamplesPerChunk) CloseChunk(tx, run_id, run);
  }
}

void StoreWriter::WriteCurrentChunk(StoreWriteTransaction& tx, std::int64_t run_id, RunState& run) {
  if (run.chunk.empty() || run.chunk[0].empty()) return;
  tx.PutChunk(run_id, ChunkData{run.chunk_index, static_cast<std::int64_t>(run.chunk_first_seq), run.chunk,
                                run.chunk_stored});
  run.chunk_stored = true;
}

void StoreWriter::CloseChunk(StoreWriteTransaction& tx, std::int64_t run_id, RunState& run) {
  if (run.chunk.empty() || run.chunk[0].empty()) return;
  WriteCurrentChunk(tx, run_id, run);
  ++run.chunk_index;
  run.chunk_stored = false;
  for (auto& column : run.chunk) column.clear();
}

StoreSink::StoreSink(StoreWriter& writer, std::int64_t run_id, std::size_t batch_samples,
                     std::chrono::milliseconds max_delay)
    : writer_(writer), run_id_(run_id), batch_samples_(std::max<std::size_t>(batch_samples, 1)), max_delay_(max_delay) {}

void StoreSink::OnStart(const ChannelLayout& layout) {
  writer_.RunStarted(run_id_, layout);
  batch_.width = layout.names.size();
  batch_.values = writer_.TakeBuffer();
  batch_.values.reserve(batch_.width * batch_samples_);
}

void StoreSink::OnSample(const Sample& sample) {
  if (batch_.width == 0) return;  // no channels: nothing to record
  if (batch_.values.empty()) {
    batch_.first_seq = sample.seq;
    batch_started_ = std::chrono::steady_clock::now();
  }
  const std::size_t given = std::min(sample.values.size(), batch_.width);
  batch_.values.insert(batch_.values.end(), sample.values.begin(), sample.values.begin() + static_cast<std::ptrdiff_t>(given));
  // A short sample breaks the sink contract; pad so the columns stay aligned.
  for (std::size_t c = given; c < batch_.width; ++c) batch_.values.push_back(std::numeric_limits<double>::quiet_NaN());
  if (batch_.count() >= batch_samples_ || std::chrono::steady_clock::now() - batch_started_ >= max_delay_) PushBatch();
}

void StoreSink::OnEvent(const RunEvent& event) {
  PushBatch();  // keep the samples before the event ahead of it
  writer_.PushEvent(run_id_, event, &cancelled_);
}

void StoreSink::Cancel() {
  cancelled_.store(true, std::memory_order_relaxed);
  writer_.WakeProducers();
}

void StoreSink::OnFinish(const RunOutcome& outcome) {
  PushBatch();
  writer_.RunFinished(run_id_, outcome);
}

void StoreSink::PushBatch() {
  if (batch_.values.empty()) return;
  const std::size_t width = batch_.width;
  if (!writer_.PushSamples(run_id_, std::move(batch_), &cancelled_)) ++batches_dropped_;
  batch_ = SampleBatch{};
  batch_.width = width;
  batch_.values = writer_.TakeBuffer();
  batch_.values.reserve(width * batch_samples_);
}

}  // namespace wmrlab

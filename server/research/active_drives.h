#pragma once
// What BatchManager and TuningManager do the same way with their drives (batches, tunings):
// ask whether one is active, wait until it has ended (each manager keeps its map of active
// drives under its own mutex and signals its own condition variable when the map changes), tell
// listeners that one has ended, and write the fields a stored drive's JSON opens with.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace wmrlab {

// True when `id` is in `active` (read under `mutex`).
template <typename ActiveMap>
bool IsActiveIn(std::mutex& mutex, const ActiveMap& active, std::int64_t id) {
  std::lock_guard<std::mutex> lock(mutex);
  return active.count(id) > 0;
}

// Blocks until `id` has left `active` (woken by `changed`); false on timeout.
template <typename ActiveMap>
bool WaitUntilGone(std::mutex& mutex, std::condition_variable& changed, const ActiveMap& active, std::int64_t id,
                   double timeout_seconds) {
  std::unique_lock<std::mutex> lock(mutex);
  return changed.wait_for(lock, std::chrono::duration<double>(timeout_seconds), [&] { return active.count(id) == 0; });
}

// Who hears that a drive has ended (its end recorded in the store, the drive no longer active):
// the API's ?wait= waiters (server/api/end_waiters.h). A listener must not block.
class DriveEndListeners {
 public:
  using Listener = std::function<void(std::int64_t id)>;
  void Add(Listener listener) {
    std::lock_guard<std::mutex> lock(mutex_);
    listeners_.push_back(std::move(listener));
  }
  void Notify(std::int64_t id) const {
    std::vector<Listener> listeners;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      listeners = listeners_;
    }
    for (const auto& listener : listeners) listener(id);
  }

 private:
  mutable std::mutex mutex_;
  std::vector<Listener> listeners_;
};

// The fields GET /api/batches/{id} and GET /api/tunings/{id} share, for a BatchRecord or a
// TuningRecord (server/storage/research_store.h).
template <typename DriveRecord>
nlohmann::json DriveRecordJson(const DriveRecord& record, const char* kind, nlohmann::json spec) {
  return {{"id", record.id},
          {"kind", kind},
          {"name", record.name},
          {"status", record.status},
          {"message", record.message},
          {"created_at_ms", record.created_at_ms},
          {"ended_at_ms", record.ended_at_ms ? nlohmann::json(*record.ended_at_ms) : nlohmann::json(nullptr)},
          {"spec", std::move(spec)}};
}

}  // namespace wmrlab

#pragma once
// What BatchManager and TuningManager ask of their map of active drives (batches, tunings) the
// same way: whether one is active, and waiting until it has ended. Each manager keeps the map
// under its own mutex and signals its own condition variable when the map changes.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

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

}  // namespace wmrlab

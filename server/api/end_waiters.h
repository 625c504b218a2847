#pragma once
// ?wait=S on GET /api/runs/{id}, /api/batches/{id} and /api/tunings/{id}: the answer comes as
// soon as the run, batch or tuning has ended, or after S seconds with its current state, and no
// thread waits meanwhile. The request is parked in its HTTP session
// (server/transport/parked_response.h) and woken from the end notification: RunManager's
// finished listener (called once the run's end is committed to the store, so the answer reads
// the ended run), BatchManager's and TuningManager's ended listeners (called once the end is
// recorded). A server stop answers every parked request at once with the current state.

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <utility>

#include "server/common/http_types.h"
#include "server/transport/router.h"

namespace wmrlab {

struct ApiContext;

enum class EndKind { kRun, kBatch, kTuning };

// Who waits for which end. Thread-safe; Notify runs on the notifying thread (a run worker, a
// batch or tuning driver), so a wake-up must not block: the sessions' only post to their strand.
class EndWaiters {
 public:
  using Wake = std::function<void()>;
  // Returns the ticket Remove takes.
  std::uint64_t Add(EndKind kind, std::int64_t id, Wake wake);
  void Remove(std::uint64_t ticket);
  // Wakes every waiter on (kind, id) once and forgets them.
  void Notify(EndKind kind, std::int64_t id);
  std::size_t waiting() const;

 private:
  using Key = std::pair<EndKind, std::int64_t>;
  mutable std::mutex mutex_;
  std::uint64_t next_ticket_ = 1;
  std::map<Key, std::map<std::uint64_t, Wake>> waiters_;
  std::map<std::uint64_t, Key> tickets_;
};

// Subscribes context.end_waiters to the ends of context's run, batch and tuning managers
// (those present). ApiRoutes calls it; calling it again only doubles harmless wake-ups.
void ConnectEndWaiters(const ApiContext& context);

inline constexpr double kMaxWaitSeconds = 300;

// ?wait= in seconds, in [0, 300]; nullopt when absent; otherwise 400 invalid_parameter naming
// "wait".
std::optional<double> WaitSeconds(const RouteRequest& request);

// `answer()` at once when no wait was asked (absent or 0), for HEAD, or when `ended()` (asked
// after the waiter is registered, so that an end in between still wakes it); otherwise parks
// until (kind, id) ends or `seconds` pass, then answers. `answer` must not refer to the
// request (it may run after the request object is gone); its ApiError becomes an error
// response.
Response AnswerWhenEnded(const ApiContext& context, const RouteRequest& request, EndKind kind, std::int64_t id,
                         std::function<bool()> ended, std::function<Response()> answer);

}  // namespace wmrlab

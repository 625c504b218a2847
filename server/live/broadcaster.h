#pragma once
// Fans one run's live frames out to its WebSocket viewers. It is a SampleSink: the simulation
// thread calls it, and it never waits on a viewer nor touches a socket. A sample frame is
// serialised once, at most at the fastest rate any viewer asked for (wall clock), and handed
// to every viewer whose own rate is due; each viewer's session keeps its frames in a bounded
// queue (server/transport/frame_queue.h) where a slow reader loses its oldest frames. Events go to every
// viewer at once; the final status frame goes last, after which each viewer is closed.
//
// Sample frames are "open": their text ends with `"dropped":` and the viewer's session
// completes it with its own count of lost frames and the closing brace (WebSocketSession), so
// one serialisation serves viewers with different losses.
//
// History for late joiners: the broadcaster keeps its own downsampled copy of what was
// recorded, every `stride`-th sample, at most kHistoryRows rows; when full, every other row is
// dropped and the stride doubles. A joining viewer's hello frame carries it (<= kHistoryRows
// points per channel) without reading the store, under the same lock that adds the viewer, so
// no sample falls between the hello and the first live frame. The buffer is reserved at start:
// the per-sample path appends into preallocated memory. A viewer joining a run that has not
// started yet gets its hello when the run starts (the channels are known only then).
//
// When the server stops while the run is live, each viewer gets a status frame saying
// `interrupted` (what the run is then recorded as) before its connection closes.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/transport/frame_queue.h"
#include "server/live/publish_schedule.h"
#include "sim/sink.h"

namespace wmrlab {

inline constexpr std::size_t kHistoryRows = 2000;
inline constexpr double kDefaultViewerRate = 30.0;  // Hz
inline constexpr double kMaxViewerRate = 120.0;     // Hz
inline constexpr double kMinViewerRate = 0.1;       // Hz

// What the broadcaster needs of a viewer: send a frame (thread-safe, never blocks) and close
// after the frames already sent.
struct ViewerHandle {
  const void* key = nullptr;  // identifies the viewer for Leave / SetRate
  std::function<void(Frame)> send;
  std::function<void()> close;
};

struct BroadcasterStats {
  std::uint64_t frames_serialised = 0;  // sample frames built
  std::uint64_t frames_sent = 0;        // handed to viewers (sample, event, status)
  std::size_t viewers = 0;
};

class RunBroadcaster : public SampleSink {
 public:
  using Clock = std::chrono::steady_clock;

  explicit RunBroadcaster(std::int64_t run_id);

  // Simulation thread.
  void OnStart(const ChannelLayout& layout) override;
  void OnSample(const Sample& sample) override;
  void OnEvent(const RunEvent& event) override;
  void OnFinish(const RunOutcome& outcome) override;

  // I/O threads. `run` is the run as GET /api/runs/{id} shows it, placed in the hello frame.
  // A viewer joining after the finish gets hello, the status frame, and is closed. False (and
  // nothing sent) when `max_viewers` viewers are joined already.
  bool Join(ViewerHandle viewer, double rate_hz, const nlohmann::json& run,
            std::size_t max_viewers = static_cast<std::size_t>(-1));
  void Leave(const void* key);
  // False when the viewer is not (or no longer) joined.
  bool SetRate(const void* key, double rate_hz);
  // The server is stopping: the viewer gets the final status frame `interrupted` (with the
  // time reached; the metrics come with the stored run) and leaves. False when not joined.
  bool ServerStopping(const void* key);
  // Joined viewers (lock-free; for refusing an upgrade before it happens).
  std::size_t viewer_count() const { return viewer_count_.load(std::memory_order_relaxed); }

  bool finished() const;
  BroadcasterStats stats() const;
  std::int64_t run_id() const { return run_id_; }

 private:
  struct Viewer {
    ViewerHandle handle;
    PublishSchedule schedule;
    nlohmann::json run;    // for the hello frame, until it is sent
    bool greeted = false;  // hello sent (held back until the channels are known)
  };
  void Greet(Viewer& viewer);  // under mutex_

  void RecomputeNextPublish();  // under mutex_
  void SendToAll(const Frame& frame);  // under mutex_
  void AppendHistory(const Sample& sample);  // under mutex_
  nlohmann::json HistoryJson() const;  // under mutex_

  const std::int64_t run_id_;
  mutable std::mutex mutex_;
  std::vector<Viewer> viewers_;
  std::atomic<std::size_t> viewer_count_{0};
  // The earliest time any viewer's frame may be due (Clock ticks): the simulation thread skips
  // serialising before it without taking the lock.
  std::atomic<Clock::rep> next_publish_{0};
  std::atomic<double> last_sample_t_{std::numeric_limits<double>::quiet_NaN()};  // NaN: no sample yet

  ChannelLayout layout_;
  std::vector<double> history_;  // row-major, width = layout_.names.size()
  std::size_t history_rows_ = 0;
  std::uint64_t history_stride_ = 1;
  bool started_ = false;
  bool finished_ = false;
  Frame final_frame_;
  std::string scratch_;  // reused serialisation buffer (simulation thread)
  BroadcasterStats stats_;
};

}  // namespace wmrlab

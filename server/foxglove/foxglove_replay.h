#pragma once
// One Foxglove WebSocket client replaying a stored run: ws://HOST:PORT/foxglove?replay=ID&speed=S
// (server/foxglove/foxglove_server.h checks the query and the run before the upgrade).
//
// serverInfo claims the `time` capability (and neither parameters nor clientPublish); the run's
// channels are advertised as the live endpoint advertises a live run ("/run/<id>" + the MCAP
// export's topics, the same schemas: server/foxglove/foxglove_channels.h). Playback starts 100 ms
// after the client's first subscription (nothing is lost to the gap between advertise and
// subscribe, and the subscriptions a client sends together all get the first sample) and
// sends EVERY stored sample, in time order, at `speed` × simulated time: the sample at simulated
// time t goes out (t - t0) / speed seconds of wall time after the first. Each batch of samples
// (one every kReplayTick) is preceded by a Time frame (opcode 0x02) stamped with the batch's last
// sample time, so the client's clock follows the replay; Message Data timestamps are the samples'
// simulated ns, the same clock. A new subscriber of /scene/static gets its message with the next
// batch.
//
// Nothing is dropped: the replay never has more than kReplayBacklogFrames frames waiting in the
// connection's queue; a client that reads slower than `speed` asks for, or a store read that
// takes longer, holds the replay clock back instead (it resumes from the last sample sent).
//
// Threads: the store is read and samples are encoded on the server's history pool, never on an
// I/O thread: a job reads a few store chunks (about kReplayReadValues values) when its last ones
// are used up and encodes the next kReplayPageSamples samples; at most one job per replay is in
// flight and at most two pages of encoded samples are held; the pages are posted to the connection's strand,
// where the pacing, the subscriptions and the sending happen, so nothing here is locked but the
// one cancelled flag the pool jobs read.
//
// The end: after the last sample, a last Time frame and a status info message ("replay of run N
// ended ..."); the connection STAYS open with the channels advertised (a player keeps showing
// the last messages); it does not loop: reconnect to replay again. The idle timeout closes it
// eventually. When the server stops, the channels are unadvertised before the close.

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "server/foxglove/foxglove_live_channels.h"
#include "server/storage/store.h"

namespace wmrlab {

inline constexpr double kMaxReplaySpeed = 100.0;
inline constexpr std::chrono::milliseconds kReplayTick{10};
inline constexpr std::size_t kReplayBacklogFrames = 128;  // of the connection queue's 256
inline constexpr std::size_t kReplayReadValues = std::size_t{32} << 10;
inline constexpr std::size_t kReplayPageSamples = 200;

struct FoxgloveReplayOptions {
  Store* store = nullptr;
  std::int64_t run_id = 0;
  double speed = 1.0;  // (0, kMaxReplaySpeed]
  std::string version;
};

// How the replay reaches its connection and the history pool; all thread-safe.
struct FoxgloveReplayOutput {
  std::function<void(std::string)> send_text;
  std::function<void(std::string)> send_binary;
  std::function<void(std::function<void()>)> post;  // onto the connection's strand
  std::function<void(std::chrono::milliseconds, std::function<void()>)> post_after;
  // Runs a job off the I/O threads: `admit` false for the first job of a replay (it may be
  // refused: the pool is busy), true for its continuations (always queued).
  std::function<bool(std::function<void()>, bool admit)> offload;
  std::function<std::size_t()> backlog;  // frames of this connection queued, not yet written
  std::function<void()> close;           // closes the connection once its frames are written
  std::string session_id;
};

class FoxgloveReplay : public std::enable_shared_from_this<FoxgloveReplay> {
 public:
  FoxgloveReplay(FoxgloveReplayOptions options, FoxgloveReplayOutput output);
  ~FoxgloveReplay();

  void Open();  // serverInfo, then the run is read (on the pool) and advertised
  void OnText(std::string_view text);
  void OnBinary(std::string_view bytes);
  void Close();
  void ServerStopping();  // unadvertises the channels

  std::uint64_t samples_sent() const { return samples_sent_; }

  struct Source;  // what the pool jobs read and encode (foxglove_replay.cc)
  struct Sample {
    std::uint64_t ns = 0;
    std::vector<LiveMessage> messages;
  };
  struct Page {
    std::vector<Sample> samples;
    bool last = false;
    std::string error;  // non-empty: the read failed
  };

 private:
  void OnLoaded(std::vector<LiveChannel> channels, std::string static_payload, std::int64_t sample_count,
                const std::string& error);
  void RequestPage();
  void OnPage(Page page);
  void Tick();
  void ScheduleTick();
  void SendBatch(std::size_t count);
  void End();
  void Status(int level, const std::string& message);
  std::size_t FramesOf(const Sample& sample) const;

  FoxgloveReplayOptions options_;
  FoxgloveReplayOutput output_;
  std::shared_ptr<Source> source_;
  std::vector<std::uint32_t> channel_ids_;       // per channel of the set
  std::map<std::uint32_t, std::size_t> channels_;  // channel id -> index
  std::map<std::uint32_t, std::size_t> subscriptions_;  // subscription id -> channel index
  std::set<std::uint32_t> static_pending_;  // subscriptions of /scene/static not yet sent it
  std::optional<std::size_t> static_channel_;
  std::string static_payload_;
  std::deque<Sample> ready_;
  bool loaded_ = false, page_in_flight_ = false, read_all_ = false;
  bool playing_ = false, tick_scheduled_ = false, ended_ = false, closed_ = false, start_scheduled_ = false;
  std::uint64_t play_ns_ = 0, last_sent_ns_ = 0;
  std::chrono::steady_clock::time_point last_tick_{};
  std::uint64_t samples_sent_ = 0;
  std::int64_t sample_count_ = 0;
};

}  // namespace wmrlab

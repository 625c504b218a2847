#pragma once
// One Foxglove WebSocket client's state (server/foxglove/foxglove_server.h binds it to a
// connection; everything here runs on that connection's strand, so nothing is locked).
//
// Live runs: every SyncRuns (the server calls it on open and then every kSyncPeriod) the
// session joins the RunBroadcaster of each run queued or running that it has not joined yet,
// as one more viewer with the client's rate (the broadcaster's PublishSchedule: at most that
// many sample frames a second, default 30 Hz) and under the run's viewer cap. The
// broadcaster's frames (the /ws/runs JSON: hello, sample, event, status) are posted here and
// translated: hello -> `advertise` of the run's channels, topics "/run/<id>" + the channel
// set's topic; sample -> one binary Message Data frame per subscription of a channel, stamped
// with the sample's SIMULATED time in ns; status (the run ended, after its last sample) ->
// `unadvertise`, and the run is never joined again. The simulation thread only posts; the
// parsing and the per-client frames are built here, on an I/O thread, and they wait in the
// connection's bounded queue (server/transport/frame_queue.h: the oldest dropped, counted; a
// status warning tells the client, at most once a second).
//
// Parameters: "/run/<id>/<name>" for each number, boolean or array of numbers in the run's
// scenario controller.params, kept up to date from the run's params_changed events.
// setParameters goes to RunManager::ChangeParameters (the path of PATCH /api/runs/{id}/params);
// a refusal is a status message of level error naming the parameter, the value and the rule.
// parameterValues answers getParameters, a setParameters with an id, and (for names the client
// subscribed with subscribeParameterUpdates) every change a params_changed event reports.
//
// Bad client messages get a status error (FoxgloveProtocolError's message, or an unknown
// channel or subscription id); the connection stays open.

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/foxglove/foxglove_live_channels.h"
#include "server/foxglove/foxglove_protocol.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"

namespace wmrlab {

inline constexpr std::chrono::milliseconds kSyncPeriod{200};
inline constexpr std::size_t kMaxSubscriptionsPerClient = 1000;

struct FoxgloveSessionOptions {
  RunManager* runs = nullptr;  // null: nothing live
  Store* store = nullptr;      // the run's scenario for its parameters and channel set
  RunChannelSetFactory channel_sets;
  std::size_t max_viewers_per_run = 16;
  double rate_hz = 30.0;
  std::string version;  // serverInfo metadata
};

// How the session reaches its connection; all thread-safe.
struct FoxgloveSessionOutput {
  std::function<void(std::string)> send_text;
  std::function<void(std::string)> send_binary;
  std::function<void(std::function<void()>)> post;  // onto the connection's strand
  std::function<std::uint64_t()> frames_dropped;
  const void* viewer_key = nullptr;  // the connection, as the broadcasters know it
};

class FoxgloveSession : public std::enable_shared_from_this<FoxgloveSession> {
 public:
  FoxgloveSession(FoxgloveSessionOptions options, FoxgloveSessionOutput output);

  void Open();  // serverInfo, then the first SyncRuns
  void SyncRuns();
  void OnText(std::string_view text);
  void OnBinary(std::string_view bytes);
  void Close();  // leaves every broadcaster
  // The server is stopping: each live run's broadcaster sends its `interrupted` status (which
  // unadvertises the run here) and lets this viewer go.
  void ServerStopping();

  // A frame of run `run_id`'s broadcaster (already on the strand).
  void OnRunFrame(std::int64_t run_id, const std::string& frame);

  std::size_t advertised_channels() const { return channels_.size(); }

 private:
  struct RunFeed {
    std::shared_ptr<RunBroadcaster> broadcaster;
    std::unique_ptr<RunChannelSet> channel_set;
    std::vector<std::uint32_t> channel_ids;  // per channel of channel_set
    nlohmann::json parameters = nlohmann::json::object();  // name (without the prefix) -> value
    bool first_sample = true;
  };
  struct ChannelRef {
    std::int64_t run_id = 0;
    std::size_t index = 0;
  };

  void Join(std::int64_t run_id);
  void OnHello(std::int64_t run_id, RunFeed& feed, const nlohmann::json& hello);
  void OnSample(RunFeed& feed, const nlohmann::json& sample);
  void OnEvent(std::int64_t run_id, RunFeed& feed, const nlohmann::json& event);
  void EndRun(std::int64_t run_id);
  void Subscribe(const FoxgloveSubscribe& message);
  void Unsubscribe(const FoxgloveUnsubscribe& message);
  void GetParameters(const FoxgloveGetParameters& message);
  void SetParameters(const FoxgloveSetParameters& message);
  void ParameterUpdates(const FoxgloveParameterUpdates& message);
  void Status(FoxgloveStatusLevel level, const std::string& message);
  // "/run/<id>/<name>" -> (id, name); false when the name has not that form.
  static bool SplitParameterName(const std::string& full, std::int64_t& run_id, std::string& name);

  FoxgloveSessionOptions options_;
  FoxgloveSessionOutput output_;
  std::map<std::int64_t, RunFeed> runs_;
  std::set<std::int64_t> done_runs_;  // ended, or refused (viewer cap): not joined again
  std::map<std::uint32_t, ChannelRef> channels_;
  std::map<std::uint32_t, std::uint32_t> subscriptions_;  // subscription id -> channel id
  std::set<std::string> parameter_subscriptions_;
  std::uint32_t next_channel_id_ = 1;
  std::vector<LiveMessage> messages_;  // reused per sample
  std::vector<double> values_;
  std::vector<Eigen::Vector3d> horizon_;
  std::uint64_t dropped_reported_ = 0;
  std::chrono::steady_clock::time_point last_drop_warning_{};
  bool closed_ = false;
};

}  // namespace wmrlab

#include "server/foxglove/foxglove_server.h"

#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <memory>

#include "server/common/json_response.h"
#include "server/foxglove/foxglove_protocol.h"
#include "server/foxglove/foxglove_replay.h"
#include "server/foxglove/foxglove_session.h"
#include "server/live/broadcaster.h"
#include "server/live/viewer_rate.h"
#include "server/transport/request_pool.h"
#include "server/transport/websocket_session.h"

namespace wmrlab {
namespace {

// A connection's route_state: the live session or the replay, and the frames the route queued
// (against the connection's own counts, what is still waiting).
struct FoxgloveConnection {
  std::shared_ptr<FoxgloveSession> live;
  std::shared_ptr<FoxgloveReplay> replay;
  std::atomic<std::uint64_t> queued{0};
};

std::shared_ptr<FoxgloveConnection> ConnectionOf(const std::shared_ptr<WebSocketSession>& connection) {
  return std::static_pointer_cast<FoxgloveConnection>(connection->route_state);
}

std::optional<std::string> QueryOf(const WebSocketSession& connection, const std::string& key) {
  auto it = connection.path_params().find("?" + key);
  if (it == connection.path_params().end()) return std::nullopt;
  return it->second;
}

std::int64_t ParseReplayId(const std::string& text) {
  std::int64_t id = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), id);
  if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size() || id < 1)
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "replay must be a run id (an integer from 1 to 9223372036854775807), got " + Quoted(text), "replay",
                   "GET /api/runs lists the stored runs");
  return id;
}

double ParseReplaySpeed(const std::optional<std::string>& text) {
  if (!text) return 1.0;
  double speed = 0;
  const auto result = std::from_chars(text->data(), text->data() + text->size(), speed);
  if (text->empty() || result.ec != std::errc() || result.ptr != text->data() + text->size() || !std::isfinite(speed) ||
      !(speed > 0) || speed > kMaxReplaySpeed)
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "speed must be a number above 0 and at most 100 (times simulated time), got " + Quoted(*text), "speed",
                   "1 replays in simulated time, 10 ten times faster, 0.5 at half speed");
  return speed;
}

// Every kSyncPeriod while the connection is open: new runs are joined.
void ScheduleSync(const std::shared_ptr<WebSocketSession>& connection) {
  const std::weak_ptr<WebSocketSession> weak = connection;
  connection->PostAfter(kSyncPeriod, [weak] {
    auto self = weak.lock();
    if (!self) return;
    if (auto state = ConnectionOf(self); state && state->live) {
      state->live->SyncRuns();
      ScheduleSync(self);
    }
  });
}

void OpenLive(const FoxgloveEndpointOptions& options, const std::shared_ptr<WebSocketSession>& connection,
              const std::shared_ptr<FoxgloveConnection>& state) {
  const double rate = ParseViewerRate(QueryOf(*connection, "rate"));
  const std::weak_ptr<WebSocketSession> weak = connection;
  FoxgloveSessionOptions session_options{options.runs, options.store, options.channel_sets, options.max_viewers_per_run,
                                         rate, options.version};
  FoxgloveSessionOutput output;
  output.send_text = [weak](std::string text) {
    if (auto self = weak.lock()) self->Send(std::move(text));
  };
  output.send_binary = [weak](std::string bytes) {
    if (auto self = weak.lock()) self->SendBinary(std::make_shared<const std::string>(std::move(bytes)));
  };
  output.post = [weak](std::function<void()> task) {
    if (auto self = weak.lock()) self->Post(std::move(task));
  };
  output.frames_dropped = [weak]() -> std::uint64_t {
    auto self = weak.lock();
    return self ? self->frames_dropped() : 0;
  };
  output.viewer_key = connection.get();
  state->live = std::make_shared<FoxgloveSession>(std::move(session_options), std::move(output));
  state->live->Open();
  ScheduleSync(connection);
}

void OpenReplay(const FoxgloveEndpointOptions& options, const std::shared_ptr<WebSocketSession>& connection,
                const std::shared_ptr<FoxgloveConnection>& state) {
  const std::weak_ptr<WebSocketSession> weak = connection;
  // The replay is the connection's only sender: what it queued minus what went out (or was
  // dropped) is what waits.
  const std::weak_ptr<FoxgloveConnection> counter = state;
  FoxgloveReplayOptions replay_options{options.store, ParseReplayId(QueryOf(*connection, "replay").value_or("")),
                                       ParseReplaySpeed(QueryOf(*connection, "speed")), options.version};
  FoxgloveReplayOutput output;
  output.send_text = [weak, counter](std::string text) {
    auto self = weak.lock();
    auto count = counter.lock();
    if (!self || !count) return;
    count->queued.fetch_add(1, std::memory_order_relaxed);
    self->Send(std::move(text));
  };
  output.send_binary = [weak, counter](std::string bytes) {
    auto self = weak.lock();
    auto count = counter.lock();
    if (!self || !count) return;
    count->queued.fetch_add(1, std::memory_order_relaxed);
    self->SendBinary(std::make_shared<const std::string>(std::move(bytes)));
  };
  output.post = [weak](std::function<void()> task) {
    if (auto self = weak.lock()) self->Post(std::move(task));
  };
  output.post_after = [weak](std::chrono::milliseconds delay, std::function<void()> task) {
    if (auto self = weak.lock()) self->PostAfter(delay, std::move(task));
  };
  RequestPool* pool = options.replay_pool;
  output.offload = [pool](std::function<void()> job, bool continuation) -> bool {
    if (!pool) {
      job();  // no pool (unit tests): at once
      return true;
    }
    if (!continuation) return pool->TryPost(std::move(job));
    pool->Post(std::move(job));
    return true;
  };
  output.backlog = [weak, counter]() -> std::size_t {
    auto self = weak.lock();
    auto count = counter.lock();
    if (!self || !count) return 0;
    const std::uint64_t queued = count->queued.load(std::memory_order_relaxed);
    const std::uint64_t gone = self->frames_sent() + self->frames_dropped();
    return queued > gone ? static_cast<std::size_t>(queued - gone) : 0;
  };
  output.close = [weak] {
    if (auto self = weak.lock()) self->CloseWhenSent();
  };
  output.session_id = std::to_string(reinterpret_cast<std::uintptr_t>(connection.get()));
  state->replay = std::make_shared<FoxgloveReplay>(std::move(replay_options), std::move(output));
  state->replay->Open();
}

}  // namespace

std::optional<Response> CheckFoxgloveUpgrade(const FoxgloveEndpointOptions& options, const RouteRequest& request) {
  const auto replay = request.Query("replay");
  if (!replay) {
    if (request.Query("speed"))
      throw ApiError(http::status::bad_request, "invalid_parameter",
                     "speed applies to a replay: give the stored run as ?replay=RUN_ID too", "speed");
    ParseViewerRate(request.Query("rate"));
    return std::nullopt;
  }
  if (request.Query("rate"))
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "rate applies to the live view; a replay sends every stored sample, paced by ?speed", "rate");
  const std::int64_t id = ParseReplayId(*replay);
  ParseReplaySpeed(request.Query("speed"));
  if (!options.store) return std::nullopt;
  // One row of the runs table (the samples are read on the pool once the upgrade is done).
  const auto run = options.store->GetRun(id);
  if (!run)
    throw ApiError(http::status::not_found, "run_not_found", "no run " + std::to_string(id) + " to replay", "replay",
                   "GET /api/runs lists the stored runs");
  if (run->status == "queued" || run->status == "running")
    throw ApiError(http::status::conflict, "run_active", "run " + std::to_string(id) + " has not ended: nothing to replay yet",
                   "replay", "watch it live on ws://HOST:PORT/foxglove (without ?replay), or replay it once it ends");
  return std::nullopt;
}

WebSocketRoute FoxgloveWebSocketRoute(FoxgloveEndpointOptions options) {
  auto shared = std::make_shared<const FoxgloveEndpointOptions>(std::move(options));
  WebSocketRoute route;
  route.pattern = "/foxglove";
  route.subprotocol = kFoxgloveSubprotocol;
  route.known_query = std::vector<std::string>{"rate", "replay", "speed"};
  route.listed_origins = true;  // a hosted viewer the operator lets in (--allow-origin)
  route.accept = [shared](const RouteRequest& request) -> std::optional<Response> {
    return CheckFoxgloveUpgrade(*shared, request);
  };
  route.on_open = [shared](const std::shared_ptr<WebSocketSession>& connection) {
    auto state = std::make_shared<FoxgloveConnection>();
    connection->route_state = state;
    if (QueryOf(*connection, "replay")) OpenReplay(*shared, connection, state);
    else OpenLive(*shared, connection, state);
  };
  route.on_message = [](const std::shared_ptr<WebSocketSession>& connection, std::string_view text) {
    auto state = ConnectionOf(connection);
    if (!state) return;
    if (state->live) state->live->OnText(text);
    if (state->replay) state->replay->OnText(text);
  };
  route.on_binary_message = [](const std::shared_ptr<WebSocketSession>& connection, std::string_view bytes) {
    auto state = ConnectionOf(connection);
    if (!state) return;
    if (state->live) state->live->OnBinary(bytes);
    if (state->replay) state->replay->OnBinary(bytes);
  };
  route.on_close = [](const std::shared_ptr<WebSocketSession>& connection) {
    if (auto state = ConnectionOf(connection)) {
      if (state->live) state->live->Close();
      if (state->replay) state->replay->Close();
    }
    connection->route_state.reset();
  };
  route.on_server_stop = [](const std::shared_ptr<WebSocketSession>& connection) {
    auto state = ConnectionOf(connection);
    if (!state) return;
    if (state->live) state->live->ServerStopping();
    if (state->replay) state->replay->ServerStopping();
  };
  route.idle_timeout = shared->idle_timeout;
  return route;
}

}  // namespace wmrlab

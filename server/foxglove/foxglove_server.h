#pragma once
// The Foxglove WebSocket endpoint ws://HOST:PORT/foxglove (subprotocol foxglove.websocket.v1;
// the upgrade without it is refused 400 missing_subprotocol by the router). The router's rules
// hold as for /ws/runs: Host and Origin checked, the token (when the server has one) as
// ?token= or Authorization: Bearer. Query: ?rate=HZ, sample frames per second per run, from 0.1
// to 120 (default 30, as for our own viewers). Each connection is a FoxgloveSession
// (server/foxglove/foxglove_session.h) kept in the WebSocketSession's route_state; it is told of
// new runs every kSyncPeriod. docs/foxglove.md says which Foxglove panels show what.
//
// ?replay=RUN_ID[&speed=S] replays a stored run instead (server/foxglove/foxglove_replay.h):
// RUN_ID an integer >= 1, S a number in (0, 100] (default 1; times simulated time); refused
// before the upgrade: 400 invalid_parameter naming replay, speed (speed without replay) or rate
// (rate with replay), 404 run_not_found (field replay), 409 run_active for a run that has not
// ended. Its store reads run on `replay_pool` (the server's history pool).

#include <chrono>
#include <cstddef>
#include <string>

#include "server/foxglove/foxglove_live_channels.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"
#include "server/transport/router.h"

namespace wmrlab {

class RequestPool;

struct FoxgloveEndpointOptions {
  RunManager* runs = nullptr;
  Store* store = nullptr;
  RunChannelSetFactory channel_sets;
  std::size_t max_viewers_per_run = 16;  // shared with /ws/runs (--max-viewers-per-run)
  std::chrono::seconds idle_timeout{300};  // --viewer-idle-timeout
  std::string version;
  RequestPool* replay_pool = nullptr;  // null: a replay reads the store on the strand (tests only)
};

WebSocketRoute FoxgloveWebSocketRoute(FoxgloveEndpointOptions options);

// The route's `accept`: the query's rules above (throws ApiError); nullopt when the upgrade may go on.
std::optional<Response> CheckFoxgloveUpgrade(const FoxgloveEndpointOptions& options, const RouteRequest& request);

}  // namespace wmrlab

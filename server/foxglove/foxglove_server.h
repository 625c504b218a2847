#pragma once
// The Foxglove WebSocket endpoint ws://HOST:PORT/foxglove (subprotocol foxglove.websocket.v1;
// the upgrade without it is refused 400 missing_subprotocol by the router). The router's rules
// hold as for /ws/runs: Host and Origin checked, the token (when the server has one) as
// ?token= or Authorization: Bearer. Query: ?rate=HZ, sample frames per second per run, from 0.1
// to 120 (default 30, as for our own viewers). Each connection is a FoxgloveSession
// (server/foxglove/foxglove_session.h) kept as the WebSocketSession's route_state; it is told of
// new runs every kSyncPeriod. docs/foxglove.md says which Foxglove panels show what.

#include <chrono>
#include <cstddef>
#include <string>

#include "server/foxglove/foxglove_live_channels.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"
#include "server/transport/router.h"

namespace wmrlab {

struct FoxgloveEndpointOptions {
  RunManager* runs = nullptr;
  Store* store = nullptr;
  RunChannelSetFactory channel_sets;
  std::size_t max_viewers_per_run = 16;  // shared with /ws/runs (--max-viewers-per-run)
  std::chrono::seconds idle_timeout{300};  // --viewer-idle-timeout
  std::string version;
};

WebSocketRoute FoxgloveWebSocketRoute(FoxgloveEndpointOptions options);

}  // namespace wmrlab

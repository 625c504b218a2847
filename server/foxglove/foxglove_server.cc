#include "server/foxglove/foxglove_server.h"

#include <cmath>
#include <cstdlib>
#include <memory>

#include "server/common/json_response.h"
#include "server/foxglove/foxglove_protocol.h"
#include "server/foxglove/foxglove_session.h"
#include "server/live/broadcaster.h"
#include "server/live/viewer_rate.h"
#include "server/transport/websocket_session.h"

namespace wmrlab {
namespace {

std::shared_ptr<FoxgloveSession> SessionOf(const std::shared_ptr<WebSocketSession>& connection) {
  return std::static_pointer_cast<FoxgloveSession>(connection->route_state);
}

// Every kSyncPeriod while the connection is open: new runs are joined.
void ScheduleSync(const std::shared_ptr<WebSocketSession>& connection) {
  const std::weak_ptr<WebSocketSession> weak = connection;
  connection->PostAfter(kSyncPeriod, [weak] {
    auto self = weak.lock();
    if (!self) return;
    if (auto session = SessionOf(self)) {
      session->SyncRuns();
      ScheduleSync(self);
    }
  });
}

}  // namespace

WebSocketRoute FoxgloveWebSocketRoute(FoxgloveEndpointOptions options) {
  auto shared = std::make_shared<const FoxgloveEndpointOptions>(std::move(options));
  WebSocketRoute route;
  route.pattern = "/foxglove";
  route.subprotocol = kFoxgloveSubprotocol;
  route.known_query = std::vector<std::string>{"rate"};
  route.accept = [](const RouteRequest& request) -> std::optional<Response> {
    ParseViewerRate(request.Query("rate"));
    return std::nullopt;
  };
  route.on_open = [shared](const std::shared_ptr<WebSocketSession>& connection) {
    auto rate_it = connection->path_params().find("?rate");
    const double rate =
        ParseViewerRate(rate_it == connection->path_params().end() ? std::nullopt : std::optional<std::string>(rate_it->second));
    const std::weak_ptr<WebSocketSession> weak = connection;
    FoxgloveSessionOptions session_options{shared->runs, shared->store, shared->channel_sets,
                                           shared->max_viewers_per_run, rate, shared->version};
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
    auto session = std::make_shared<FoxgloveSession>(std::move(session_options), std::move(output));
    connection->route_state = session;
    session->Open();
    ScheduleSync(connection);
  };
  route.on_message = [](const std::shared_ptr<WebSocketSession>& connection, std::string_view text) {
    if (auto session = SessionOf(connection)) session->OnText(text);
  };
  route.on_binary_message = [](const std::shared_ptr<WebSocketSession>& connection, std::string_view bytes) {
    if (auto session = SessionOf(connection)) session->OnBinary(bytes);
  };
  route.on_close = [](const std::shared_ptr<WebSocketSession>& connection) {
    if (auto session = SessionOf(connection)) session->Close();
    connection->route_state.reset();
  };
  route.on_server_stop = [](const std::shared_ptr<WebSocketSession>& connection) {
    if (auto session = SessionOf(connection)) session->ServerStopping();
  };
  route.idle_timeout = shared->idle_timeout;
  return route;
}

}  // namespace wmrlab

// The WebSocket endpoint /ws/runs/{id}/control (subprotocol wmrlab.controller.v1, declared in
// server/api/api_routes.h): where an external controller (controllers/external) of a run the
// server does not start itself connects, and speaks the protocol of
// controllers/external/controller_protocol.h, one message per text frame. The router checks
// Host, Origin, the token and the subprotocol as for every upgrade; the run manager's mailbox
// (server/live/controller_mailbox.h) takes one controller per run and carries its frames to
// the run's worker, which waits on it with the tick's deadline. Frames are capped by the
// server's WebSocket read limit (64 KiB by default; a hello of 64 parameters fits in ~20 KiB).
#include <memory>
#include <string>

#include "server/api/api_routes.h"
#include "server/api/request_parts.h"
#include "server/common/json_response.h"
#include "server/live/controller_mailbox.h"
#include "server/transport/websocket_session.h"

namespace wmrlab {
namespace {

using nlohmann::json;

ApiError NotWaitingError(std::int64_t id) {
  return ApiError(http::status::conflict, "no_external_controller",
                  "run " + std::to_string(id) +
                      " does not wait for a controller on this socket: it has ended, its controller is not "
                      "\"external\", or the server starts its controller's command itself",
                  "id", "POST a run with {\"controller\": {\"type\": \"external\"}} and no params.command, then connect");
}

ApiError TakenError(std::int64_t id) {
  return ApiError(http::status::conflict, "controller_connected",
                  "run " + std::to_string(id) + " already has its controller: one controller per run", "id",
                  "start another run for another controller");
}

void Refuse(const std::shared_ptr<WebSocketSession>& session, const ApiError& error) {
  json body = {{"code", error.code()},
               {"message", error.what()},
               {"field", error.has_field() ? json(error.field()) : json(nullptr)},
               {"hint", error.hint().empty() ? json(nullptr) : json(error.hint())}};
  session->Send(SafeDump(json{{"type", "error"}, {"error", std::move(body)}}));
  session->CloseWhenSent();
}

void OnOpen(const ApiContext& context, const std::shared_ptr<WebSocketSession>& session) {
  const std::int64_t id = ParseRunId(session->path_params().at("id"));
  std::shared_ptr<ControllerMailbox> mailbox = context.runs ? context.runs->ControllerMailboxFor(id) : nullptr;
  if (!mailbox) return Refuse(session, NotWaitingError(id));
  const std::weak_ptr<WebSocketSession> weak = session;
  ControllerMailbox::Peer peer{[weak](std::string text) {
                                 if (auto open = weak.lock()) open->Send(std::move(text));
                               },
                               [weak] {
                                 if (auto open = weak.lock()) open->CloseWhenSent();
                               }};
  switch (mailbox->Attach(session.get(), std::move(peer))) {
    case ControllerMailbox::AttachResult::kAttached: session->route_state = mailbox; return;
    case ControllerMailbox::AttachResult::kTaken: return Refuse(session, TakenError(id));
    case ControllerMailbox::AttachResult::kClosed: return Refuse(session, NotWaitingError(id));
  }
}

}  // namespace

WebSocketRoute ControllerWebSocketRoute(std::shared_ptr<const ApiContext> context) {
  WebSocketRoute route;
  route.pattern = "/ws/runs/{id}/control";
  route.subprotocol = "wmrlab.controller.v1";
  route.known_query = std::vector<std::string>{};
  route.accept = [context](const RouteRequest& request) -> std::optional<Response> {
    const std::int64_t id = ParseRunId(request.Param("id"));
    if (!context->store) throw ApiError(http::status::service_unavailable, "no_store", "this server runs without a store");
    if (!context->store->GetRun(id)) throw RunNotFoundError(id);
    const auto mailbox = context->runs ? context->runs->ControllerMailboxFor(id) : nullptr;
    if (!mailbox) throw NotWaitingError(id);
    if (mailbox->taken()) throw TakenError(id);
    return std::nullopt;
  };
  route.on_open = [context](const std::shared_ptr<WebSocketSession>& session) { OnOpen(*context, session); };
  route.on_message = [](const std::shared_ptr<WebSocketSession>& session, std::string_view text) {
    if (auto mailbox = std::static_pointer_cast<ControllerMailbox>(session->route_state))
      mailbox->Deliver(session.get(), std::string(text));
  };
  route.on_close = [](const std::shared_ptr<WebSocketSession>& session) {
    if (auto mailbox = std::static_pointer_cast<ControllerMailbox>(session->route_state))
      mailbox->Detach(session.get());
    session->route_state.reset();
  };
  return route;
}

}  // namespace wmrlab

// The WebSocket endpoint /ws/runs/{id}?rate=30 (declared in server/api/api_routes.h).
//
// A live run's viewer joins its RunBroadcaster: hello (the run and the broadcaster's own
// downsampled history), live sample and event frames, a final status frame, then the close.
// A finished run's viewer gets hello with the stored series min/max-downsampled to
// kHistoryRows points per channel, then the status frame. Client messages: set_params (live
// tuning, answered by error, or by ack once the change took effect, with the simulated time t
// it did: server/api/tuning_acks.h) and set_rate; anything else gets an error frame naming the
// field, and the connection stays open.
//
// Limits: a live run takes at most context.max_viewers_per_run viewers (the upgrade beyond is
// answered 503 too_many_viewers; one that slips past the check between two upgrades gets an
// error frame and a close). A viewer connection with no message either way for
// context.viewer_idle_timeout is closed. When the server stops, a live run's viewer gets the
// status frame `interrupted` before the close.

#include <cmath>

#include "server/api/api_routes.h"
#include "server/api/request_parts.h"
#include "server/api/series_stream.h"
#include "server/api/tuning_acks.h"
#include "server/live/viewer_rate.h"
#include "server/common/json_response.h"
#include "server/transport/request_pool.h"
#include "server/transport/websocket_session.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::optional<std::string> SessionQuery(const WebSocketSession& session, const std::string& key) {
  auto it = session.path_params().find("?" + key);
  if (it == session.path_params().end()) return std::nullopt;
  return it->second;
}

std::string ErrorFrame(const json& request_id, const ApiError& error) {
  json body = {{"code", error.code()},
               {"message", error.what()},
               {"field", !error.has_field() ? json(nullptr) : json(error.field())},
               {"hint", error.hint().empty() ? json(nullptr) : json(error.hint())}};
  return SafeDump(json{{"type", "error"}, {"request_id", request_id}, {"error", std::move(body)}});
}

// What a viewer of a live run keeps (WebSocketSession::route_state): the broadcaster it joined
// and its pending tuning acks.
struct LiveViewer {
  std::shared_ptr<RunBroadcaster> broadcaster;
  std::shared_ptr<TuningAcks> acks;
};

std::shared_ptr<LiveViewer> LiveViewerOf(const WebSocketSession& session) {
  return std::static_pointer_cast<LiveViewer>(session.route_state);
}

// The answer to an accepted set_params once its tick has run (t finite), or the run ended first.
std::string AckFrame(const TuningAcks::Resolved& change) {
  if (std::isfinite(change.t))
    return SafeDump(json{{"type", "ack"}, {"request_id", change.request_id}, {"params", change.params}, {"t", change.t}});
  return ErrorFrame(change.request_id, ApiError(http::status::conflict, "run_not_active",
                                                "the run ended before the change took effect", "/params"));
}

ApiError TooManyViewersError(const ApiContext& context, std::int64_t id) {
  return ApiError(http::status::service_unavailable, "too_many_viewers",
                  "run " + std::to_string(id) + " already has " + std::to_string(context.max_viewers_per_run) +
                      " viewers, the most one run takes (--max-viewers-per-run)",
                  "id", "close another viewer of this run, or try again later");
}

void SendStoredRun(const ApiContext& context, const std::shared_ptr<WebSocketSession>& session, std::int64_t id) {
  auto run = context.store->GetRun(id);
  if (!run) {
    session->Send(ErrorFrame(nullptr, RunNotFoundError(id)));
    session->CloseWhenSent();
    return;
  }
  json values = json::object();
  bool downsampled = false;
  SeriesQuery query;
  query.max_points = kHistoryRows;
  // A long run is reduced a few chunks at a time, so that a viewer never makes the server hold
  // the whole run (Store::GetSeries reads the window whole before downsampling it).
  std::optional<Series> series;
  if (auto plan = context.store->PlanSeries(id, query)) {
    if (plan->window_samples > kHistoryRows) series = DownsampleSeries(*context.store, id, *plan, kHistoryRows);
    else series = context.store->GetSeries(id, query);
  }
  if (series) {
    downsampled = series->downsampled;
    for (std::size_t c = 0; c < series->channels.size(); ++c) values[series->channels[c]] = series->columns[c];
  }
  session->Send(SafeDump(json{{"type", "hello"}, {"run", RunToJson(*run, true)}, {"channels", run->channels},
                              {"channel_units", run->channel_units},
                              {"history", {{"downsampled", downsampled}, {"values", std::move(values)}}}, {"live", false}}));
  session->Send(SafeDump(json{{"type", "status"}, {"status", run->status}, {"message", run->message},
                              {"end_time", run->end_time ? json(*run->end_time) : json(nullptr)}, {"metrics", run->metrics}}));
  session->CloseWhenSent();
}

void OnOpen(const ApiContext& context, const std::shared_ptr<WebSocketSession>& session) {
  const std::int64_t id = ParseRunId(session->path_params().at("id"));
  const double rate = ParseViewerRate(SessionQuery(*session, "rate"));
  auto broadcaster = context.runs ? context.runs->Broadcaster(id) : nullptr;
  if (!broadcaster) {
    // A stored run is read from the store (a long one takes a while even reduced chunk by
    // chunk): on the history pool when there is one, so that the I/O threads stay free.
    if (!context.history_pool) return SendStoredRun(context, session, id);
    const ApiContext* pooled_context = &context;  // outlives the pool (server/cli/serve_command.cc)
    const bool posted = context.history_pool->TryPost([pooled_context, session, id] {
      try {
        SendStoredRun(*pooled_context, session, id);
      } catch (const std::exception& e) {
        session->Send(ErrorFrame(nullptr, ApiError(http::status::internal_server_error, "internal", e.what())));
        session->CloseWhenSent();
      }
    });
    if (!posted) {
      session->Send(ErrorFrame(nullptr, ApiError(http::status::service_unavailable, "busy",
                                                 "the server is already sending " +
                                                     std::to_string(context.history_pool->queue_limit()) +
                                                     " stored runs to viewers",
                                                 std::nullopt, "open the run again in a moment")));
      session->CloseWhenSent();
    }
    return;
  }
  auto run = context.store->GetRun(id);
  const std::weak_ptr<WebSocketSession> weak = session;
  auto acks = std::make_shared<TuningAcks>();
  ViewerHandle handle{session.get(),
                      [weak, acks](Frame frame) {
                        auto viewer = weak.lock();
                        if (!viewer) return;
                        const std::vector<TuningAcks::Resolved> resolved = acks->Seen(*frame);
                        viewer->Send(std::move(frame));
                        for (const TuningAcks::Resolved& change : resolved) viewer->Send(AckFrame(change));
                      },
                      [weak] {
                        if (auto viewer = weak.lock()) viewer->CloseWhenSent();
                      }};
  if (!broadcaster->Join(std::move(handle), rate, run ? RunToJson(*run, true) : json{{"id", id}},
                         context.max_viewers_per_run)) {
    session->Send(ErrorFrame(nullptr, TooManyViewersError(context, id)));
    session->CloseWhenSent();
    return;
  }
  session->route_state = std::make_shared<LiveViewer>(LiveViewer{broadcaster, std::move(acks)});
}

void OnMessage(const ApiContext& context, const std::shared_ptr<WebSocketSession>& session, std::string_view text) {
  json request_id = nullptr;
  try {
    const json message = ParseJsonBody(text);
    if (!message.is_object())
      throw ApiError(http::status::bad_request, "invalid_message", "a message must be a JSON object", "",
                     "{\"type\": \"set_params\", ...} or {\"type\": \"set_rate\", ...}");
    if (message.contains("request_id")) {
      request_id = message["request_id"];
      if (!request_id.is_string() && !request_id.is_number_integer())
        throw ApiError(http::status::bad_request, "invalid_type", "request_id must be a string or an integer",
                       "/request_id");
    }
    if (!message.contains("type") || !message["type"].is_string())
      throw ApiError(http::status::bad_request, "invalid_type", "type must be a string", "/type",
                     "set_params or set_rate");
    const std::string type = message["type"].get<std::string>();
    const std::int64_t id = ParseRunId(session->path_params().at("id"));
    auto known = [&](std::initializer_list<const char*> keys) {
      for (const auto& [key, value] : message.items()) {
        bool ok = false;
        for (const char* k : keys) ok = ok || key == k;
        if (!ok) throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + SafeDump(json(key)), "/" + PointerToken(key));
      }
    };
    if (type == "set_rate") {
      known({"type", "request_id", "rate"});
      if (!message.contains("rate") || !message["rate"].is_number())
        throw ApiError(http::status::bad_request, "invalid_type", "rate must be a number of Hz", "/rate");
      const double rate = message["rate"].get<double>();
      if (!(rate >= kMinViewerRate && rate <= kMaxViewerRate))
        throw ApiError(http::status::bad_request, "out_of_range", "rate must be from 0.1 to 120 Hz", "/rate");
      const auto live = LiveViewerOf(*session);
      auto broadcaster = live ? live->broadcaster : nullptr;
      if (!broadcaster || !broadcaster->SetRate(session.get(), rate))
        throw ApiError(http::status::conflict, "run_not_active", "the run has ended", "/rate");
      session->Send(SafeDump(json{{"type", "ack"}, {"request_id", request_id}, {"rate", rate}}));
      return;
    }
    if (type == "set_params") {
      known({"type", "request_id", "params"});
      if (!message.contains("params") || !message["params"].is_object() || message["params"].empty())
        throw ApiError(http::status::bad_request, "invalid_type", "params must be a non-empty object", "/params");
      // The ack waits for the tick that applies the change, so that it can say when (t,
      // simulated s; "applied at t = ..." in the tuning panel): TuningAcks sees the change's
      // params_changed event on its way to this viewer. Expected before it is requested, so
      // that the tick cannot come first.
      const auto live = LiveViewerOf(*session);
      if (live) live->acks->Expect(request_id, message["params"]);
      const auto outcome = context.runs ? context.runs->ChangeParameters(id, message["params"]) : RunManager::ChangeOutcome{};
      if (live && outcome.result != RunManager::ChangeResult::kAccepted) live->acks->Forget(request_id, message["params"]);
      switch (outcome.result) {
        case RunManager::ChangeResult::kAccepted:
          if (!live)  // not joined to the run's broadcaster: no event will say when
            session->Send(SafeDump(json{{"type", "ack"}, {"request_id", request_id}, {"params", message["params"]}}));
          return;
        case RunManager::ChangeResult::kRejected:
          session->Send(SafeDump(json{{"type", "error"},
                                      {"request_id", request_id},
                                      {"error", ValidationErrorObject("invalid_params", outcome.issues.issues(),
                                                                      "GET /api/catalog lists the tunable parameters")}}));
          return;
        case RunManager::ChangeResult::kNotStarted:
          throw ApiError(http::status::conflict, "run_not_started", "the run is still queued", "/params");
        case RunManager::ChangeResult::kNotActive:
          throw ApiError(http::status::conflict, "run_not_active", "the run has ended", "/params");
      }
    }
    throw ApiError(http::status::bad_request, "unknown_type", "unknown message type " + SafeDump(json(type)), "/type",
                   "set_params or set_rate");
  } catch (const ApiError& error) {
    session->Send(ErrorFrame(request_id, error));
  }
}

}  // namespace

std::vector<WebSocketRoute> ApiWebSocketRoutes(std::shared_ptr<const ApiContext> context) {
  WebSocketRoute route;
  route.pattern = "/ws/runs/{id}";
  route.known_query = std::vector<std::string>{"rate"};
  route.accept = [context](const RouteRequest& request) -> std::optional<Response> {
    const std::int64_t id = ParseRunId(request.Param("id"));
    ParseViewerRate(request.Query("rate"));
    if (!context->store) throw ApiError(http::status::service_unavailable, "no_store", "this server runs without a store");
    if (!context->store->GetRun(id)) throw RunNotFoundError(id);
    if (auto broadcaster = context->runs ? context->runs->Broadcaster(id) : nullptr;
        broadcaster && broadcaster->viewer_count() >= context->max_viewers_per_run)
      throw TooManyViewersError(*context, id);
    return std::nullopt;
  };
  route.on_open = [context](const std::shared_ptr<WebSocketSession>& session) { OnOpen(*context, session); };
  route.on_message = [context](const std::shared_ptr<WebSocketSession>& session, std::string_view text) {
    OnMessage(*context, session, text);
  };
  route.on_close = [](const std::shared_ptr<WebSocketSession>& session) {
    if (auto live = LiveViewerOf(*session)) live->broadcaster->Leave(session.get());
    session->route_state.reset();
  };
  route.on_server_stop = [](const std::shared_ptr<WebSocketSession>& session) {
    if (auto live = LiveViewerOf(*session)) live->broadcaster->ServerStopping(session.get());
  };
  route.idle_timeout = context->viewer_idle_timeout;
  return {route, ControllerWebSocketRoute(context)};
}

}  // namespace wmrlab

#include "server/api_routes.h"

#include <charconv>
#include <cmath>
#include <initializer_list>
#include <limits>

#include "server/json_response.h"
#include "sim/validation.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

json Optional(const std::optional<std::int64_t>& value) { return value ? json(*value) : json(nullptr); }
json Optional(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }
json Optional(const std::optional<std::string>& value) { return value ? json(*value) : json(nullptr); }

std::string Quoted(const std::string& text) { return RenderValue(json(text)); }

// Refuses query parameters the route does not know ("token" is always allowed: the router
// reads it).
void RequireKnownQuery(const RouteRequest& request, std::initializer_list<std::string_view> known) {
  for (const auto& [key, value] : request.query) {
    if (key == "token") continue;
    bool found = false;
    std::string names;
    for (std::string_view name : known) {
      found = found || key == name;
      names += (names.empty() ? "" : ", ") + std::string(name);
    }
    if (!found)
      throw ApiError(http::status::bad_request, "unknown_parameter", "unknown query parameter " + Quoted(key), key,
                     names.empty() ? "this route takes no query parameters" : "known: " + names);
  }
}

std::int64_t ParseInteger(const std::string& text, const std::string& field, std::int64_t minimum, std::int64_t maximum) {
  std::int64_t value = 0;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (text.empty() || result.ec != std::errc() || result.ptr != end || value < minimum || value > maximum)
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   field + " must be an integer from " + std::to_string(minimum) + " to " + std::to_string(maximum) +
                       ", got " + Quoted(text),
                   field);
  return value;
}

std::optional<std::int64_t> OptionalInteger(const RouteRequest& request, const std::string& name, std::int64_t minimum,
                                            std::int64_t maximum) {
  auto text = request.Query(name);
  if (!text) return std::nullopt;
  return ParseInteger(*text, name, minimum, maximum);
}

std::optional<double> OptionalFinite(const RouteRequest& request, const std::string& name) {
  auto text = request.Query(name);
  if (!text) return std::nullopt;
  double value = 0;
  const char* end = text->data() + text->size();
  const auto result = std::from_chars(text->data(), end, value);
  if (text->empty() || result.ec != std::errc() || result.ptr != end || !std::isfinite(value))
    throw ApiError(http::status::bad_request, "invalid_parameter", name + " must be a finite number, got " + Quoted(*text),
                   name);
  return value;
}

std::vector<std::string> SplitList(const std::string& text, const std::string& field) {
  std::vector<std::string> items;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    std::string item = text.substr(start, comma - start);
    if (item.empty())
      throw ApiError(http::status::bad_request, "invalid_parameter",
                     field + " must be a comma-separated list without empty items, got " + Quoted(text), field);
    items.push_back(std::move(item));
    start = comma + 1;
  }
  return items;
}

std::int64_t RunId(const RouteRequest& request) {
  return ParseInteger(request.Param("id"), "id", 1, std::numeric_limits<std::int64_t>::max());
}

Store& RequireStore(const ApiContext& context) {
  if (!context.store)
    throw ApiError(http::status::service_unavailable, "no_store", "this server runs without a store");
  return *context.store;
}

ApiError RunNotFound(std::int64_t id) {
  return ApiError(http::status::not_found, "run_not_found", "no run " + std::to_string(id), "id",
                  "GET /api/runs lists the stored runs");
}

}  // namespace

json RunToJson(const RunRecord& run, bool detail) {
  json out = {{"id", run.id},
              {"name", run.name},
              {"preset", Optional(run.preset)},
              {"controller", run.controller},
              {"status", run.status},
              {"message", run.message},
              {"created_at_ms", run.created_at_ms},
              {"started_at_ms", Optional(run.started_at_ms)},
              {"ended_at_ms", Optional(run.ended_at_ms)},
              {"code_version", run.code_version},
              {"end_time", Optional(run.end_time)},
              {"sample_count", run.sample_count},
              {"samples_dropped", run.samples_dropped},
              {"steps", Optional(run.steps)},
              {"wall_seconds", Optional(run.wall_seconds)}};
  if (detail) {
    out["scenario"] = run.scenario;
    out["channels"] = run.channels;
    out["metrics"] = run.metrics;
    out["event_count"] = run.event_count;
  }
  return out;
}

Response HandleHealth(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {});
  json body = {{"status", "ok"}, {"version", context.version}};
  if (context.store) body["store"] = {{"path", context.store->path()}};
  if (context.writer) {
    const StoreWriterStats stats = context.writer->stats();
    body["store"]["writer"] = {{"samples_written", stats.samples_written},
                               {"samples_dropped", stats.samples_dropped},
                               {"events_dropped", stats.events_dropped},
                               {"transactions", stats.transactions},
                               {"failed_transactions", stats.failed_transactions},
                               {"last_error", stats.last_error}};
  }
  return JsonResponse(http::status::ok, body);
}

Response HandleCatalog(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {});
  if (!context.catalog) throw ApiError(http::status::service_unavailable, "no_catalog", "no catalog is configured");
  return JsonResponse(http::status::ok, context.catalog());
}

Response HandleListRuns(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {"limit", "offset", "status", "controller", "preset", "name"});
  RunQuery query;
  query.limit = static_cast<int>(OptionalInteger(request, "limit", 1, kMaxRunsPageSize).value_or(50));
  query.offset = static_cast<int>(OptionalInteger(request, "offset", 0, std::numeric_limits<int>::max()).value_or(0));
  if (auto status = request.Query("status")) {
    query.statuses = SplitList(*status, "status");
    for (const auto& name : query.statuses) {
      if (IsKnownRunStatus(name)) continue;
      std::string known;
      for (const auto& k : KnownRunStatuses()) known += (known.empty() ? "" : ", ") + k;
      throw ApiError(http::status::bad_request, "invalid_parameter", "unknown run status " + Quoted(name), "status",
                     "known: " + known);
    }
  }
  query.controller = request.Query("controller");
  query.preset = request.Query("preset");
  query.name_contains = request.Query("name");

  const RunPage page = RequireStore(context).ListRuns(query);
  json runs = json::array();
  for (const auto& run : page.runs) runs.push_back(RunToJson(run, false));
  return JsonResponse(http::status::ok,
                      {{"runs", std::move(runs)}, {"total", page.total}, {"limit", query.limit}, {"offset", query.offset}});
}

Response HandleGetRun(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {});
  const std::int64_t id = RunId(request);
  auto run = RequireStore(context).GetRun(id);
  if (!run) throw RunNotFound(id);
  return JsonResponse(http::status::ok, RunToJson(*run, true));
}

Response HandleGetSeries(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {"channels", "max_points", "from", "to"});
  const std::int64_t id = RunId(request);
  SeriesQuery query;
  if (auto channels = request.Query("channels")) query.channels = SplitList(*channels, "channels");
  if (auto max_points = OptionalInteger(request, "max_points", 2, static_cast<std::int64_t>(kMaxSeriesPoints)))
    query.max_points = static_cast<std::size_t>(*max_points);
  query.t_from = OptionalFinite(request, "from");
  query.t_to = OptionalFinite(request, "to");
  if (query.t_from && query.t_to && *query.t_from > *query.t_to)
    throw ApiError(http::status::bad_request, "invalid_parameter", "from must not exceed to", "from");

  std::optional<Series> series;
  try {
    series = RequireStore(context).GetSeries(id, query);
  } catch (const UnknownChannelError& e) {
    std::string available;
    for (const auto& name : e.available()) available += (available.empty() ? "" : ", ") + name;
    throw ApiError(http::status::bad_request, "unknown_channel", "run " + std::to_string(id) + " has no channel " +
                   Quoted(e.channel()), "channels", available.empty() ? "the run has not recorded yet" : "available: " + available);
  }
  if (!series) throw RunNotFound(id);

  // Written directly rather than through a json DOM: a 100k-sample series is 100k numbers per
  // channel, and to_chars into one string is several times faster than building nodes.
  std::string body = "{\"run_id\":" + std::to_string(id) + ",\"channels\":" + SafeDump(series->channels) +
                     ",\"total_samples\":" + std::to_string(series->total_samples) +
                     ",\"window_samples\":" + std::to_string(series->window_samples) +
                     ",\"downsampled\":" + (series->downsampled ? "true" : "false") + ",\"downsampling\":" +
                     (series->downsampled ? "\"minmax\"" : "\"none\"") + ",\"values\":{";
  for (std::size_t c = 0; c < series->channels.size(); ++c) {
    if (c) body += ',';
    body += SafeDump(json(series->channels[c]));
    body += ':';
    AppendJsonNumbers(body, series->columns[c]);
  }
  body += "}}";
  return JsonTextResponse(http::status::ok, std::move(body));
}

Response HandleListEvents(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {"kind", "limit", "offset"});
  const std::int64_t id = RunId(request);
  const int limit = static_cast<int>(OptionalInteger(request, "limit", 1, 100000).value_or(1000));
  const int offset = static_cast<int>(OptionalInteger(request, "offset", 0, std::numeric_limits<int>::max()).value_or(0));
  Store& store = RequireStore(context);
  if (!store.GetRun(id)) throw RunNotFound(id);
  json events = json::array();
  for (const auto& event : store.ListEvents(id, request.Query("kind"), limit, offset))
    events.push_back({{"id", event.id}, {"t", event.t}, {"kind", event.kind}, {"data", event.data}});
  return JsonResponse(http::status::ok, {{"run_id", id}, {"events", std::move(events)}, {"limit", limit}, {"offset", offset}});
}

Response HandleDeleteRun(const ApiContext& context, const RouteRequest& request) {
  RequireKnownQuery(request, {});
  const std::int64_t id = RunId(request);
  switch (RequireStore(context).DeleteRun(id)) {
    case Store::DeleteResult::kDeleted: return JsonResponse(http::status::ok, {{"deleted", id}});
    case Store::DeleteResult::kNotFound: throw RunNotFound(id);
    case Store::DeleteResult::kActive:
      throw ApiError(http::status::conflict, "run_active", "run " + std::to_string(id) + " is queued or running", "id",
                     "stop the run first, then delete it");
  }
  throw ApiError(http::status::internal_server_error, "internal", "unexpected delete result");
}

std::vector<Route> ApiRoutes(std::shared_ptr<const ApiContext> context) {
  auto bind = [context](Response (*handler)(const ApiContext&, const RouteRequest&)) {
    return [context, handler](const RouteRequest& request) { return handler(*context, request); };
  };
  return {
      {http::verb::get, "/api/health", bind(&HandleHealth), false},
      {http::verb::get, "/api/catalog", bind(&HandleCatalog), false},
      {http::verb::get, "/api/runs", bind(&HandleListRuns), false},
      {http::verb::get, "/api/runs/{id}", bind(&HandleGetRun), false},
      {http::verb::get, "/api/runs/{id}/series", bind(&HandleGetSeries), false},
      {http::verb::get, "/api/runs/{id}/events", bind(&HandleListEvents), false},
      {http::verb::delete_, "/api/runs/{id}", bind(&HandleDeleteRun), true},
  };
}

}  // namespace wmrlab

#include "server/api/api_routes.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "server/api/request_parts.h"
#include "server/api/series_stream.h"
#include "server/common/json_response.h"
#include "sim/validation.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

json Optional(const std::optional<std::int64_t>& value) { return value ? json(*value) : json(nullptr); }
json Optional(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }
json Optional(const std::optional<std::string>& value) { return value ? json(*value) : json(nullptr); }

std::int64_t RunId(const RouteRequest& request) { return ParseRunId(request.Param("id")); }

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
    out["channel_units"] = run.channel_units;
    out["metrics"] = run.metrics;
    out["event_count"] = run.event_count;
    out["manifest"] = run.manifest;
  }
  return out;
}

Response HandleHealth(const ApiContext& context, const RouteRequest& /*request*/) {
  json body = {{"status", "ok"}, {"version", context.version}};
  if (context.store)
    body["store"] = {{"path", context.store->path()},
                     // "ok", "storage_full" (cannot write) or "over_size_cap": write routes answer 507 unless "ok"
                     {"state", context.store->write_state()},
                     {"size_bytes", context.store->last_size()},
                     {"max_bytes", context.store->max_bytes()}};
  if (context.writer) {
    const StoreWriterStats stats = context.writer->stats();
    body["store"]["writer"] = {{"samples_written", stats.samples_written},
                               {"samples_dropped", stats.samples_dropped},
                               {"events_dropped", stats.events_dropped},
                               {"transactions", stats.transactions},
                               {"failed_transactions", stats.failed_transactions},
                               {"records_pending", stats.records_pending},
                               {"last_error", stats.last_error}};
  }
  return JsonResponse(http::status::ok, body);
}

Response HandleCatalog(const ApiContext& context, const RouteRequest& /*request*/) {
  if (!context.catalog) throw ApiError(http::status::service_unavailable, "no_catalog", "no catalog is configured");
  return JsonResponse(http::status::ok, context.catalog());
}

Response HandleListRuns(const ApiContext& context, const RouteRequest& request) {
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
  const std::int64_t id = RunId(request);
  Store& store = RequireStore(context);
  auto run = store.GetRun(id);
  if (!run) throw RunNotFoundError(id);
  json body = RunToJson(*run, true);
  // The first events inline, so that one GET shows the run whole (scenario, metrics, events,
  // channels); all of them, paged, from /api/runs/{id}/events.
  json events = json::array();
  for (const auto& event : store.ListEvents(id, std::nullopt, kRunEventsInline, 0))
    events.push_back({{"id", event.id}, {"t", event.t}, {"kind", event.kind}, {"data", event.data}});
  body["events"] = std::move(events);
  return JsonResponse(http::status::ok, body);
}

Response HandleGetSeries(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = RunId(request);
  const std::string format = request.Query("format").value_or("json");
  if (format != "json" && format != "csv" && format != "f64")
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "format must be json, csv or f64, got " + Quoted(format), "format");
  SeriesQuery query;
  if (auto channels = request.Query("channels")) query.channels = SplitList(*channels, "channels");
  if (auto max_points = OptionalInteger(request, "max_points", 2, static_cast<std::int64_t>(kMaxSeriesPoints)))
    query.max_points = static_cast<std::size_t>(*max_points);
  query.t_from = OptionalFinite(request, "from");
  query.t_to = OptionalFinite(request, "to");
  if (query.t_from && query.t_to && *query.t_from > *query.t_to)
    throw ApiError(http::status::bad_request, "invalid_parameter", "from must not exceed to", "from");

  // Located first (t's chunk index only), then read a few chunks at a time (server/api/series_stream.h):
  // streamed as it is read, or min/max-downsampled on the way into max_points rows, which are
  // then answered whole (max_points bounds them).
  Store& store = RequireStore(context);
  const SeriesFormat series_format =
      format == "csv" ? SeriesFormat::kCsv : format == "f64" ? SeriesFormat::kFloat64 : SeriesFormat::kJson;
  try {
    std::optional<SeriesPlan> plan = store.PlanSeries(id, query);
    if (!plan) throw RunNotFoundError(id);
    if (!query.max_points || plan->window_samples <= *query.max_points)
      return StreamedSeriesResponse(store, id, std::move(*plan), series_format);
    return SeriesResponse(id, DownsampleSeries(store, id, *plan, *query.max_points), series_format);
  } catch (const UnknownChannelError& e) {
    std::string available;
    for (const auto& name : e.available()) available += (available.empty() ? "" : ", ") + name;
    throw ApiError(http::status::bad_request, "unknown_channel", "run " + std::to_string(id) + " has no channel " +
                   Quoted(e.channel()), "channels", available.empty() ? "the run has not recorded yet" : "available: " + available);
  }
}

Response HandleListEvents(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = RunId(request);
  const int limit = static_cast<int>(OptionalInteger(request, "limit", 1, 100000).value_or(1000));
  const int offset = static_cast<int>(OptionalInteger(request, "offset", 0, std::numeric_limits<int>::max()).value_or(0));
  Store& store = RequireStore(context);
  if (!store.GetRun(id)) throw RunNotFoundError(id);
  json events = json::array();
  for (const auto& event : store.ListEvents(id, request.Query("kind"), limit, offset))
    events.push_back({{"id", event.id}, {"t", event.t}, {"kind", event.kind}, {"data", event.data}});
  return JsonResponse(http::status::ok, {{"run_id", id}, {"events", std::move(events)}, {"limit", limit}, {"offset", offset}});
}

Response HandleDeleteRun(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = RunId(request);
  switch (RequireStore(context).DeleteRun(id)) {
    case Store::DeleteResult::kDeleted: return JsonResponse(http::status::ok, {{"deleted", id}});
    case Store::DeleteResult::kNotFound: throw RunNotFoundError(id);
    case Store::DeleteResult::kActive:
      throw ApiError(http::status::conflict, "run_active", "run " + std::to_string(id) + " is queued or running", "id",
                     "stop the run first, then delete it");
  }
  throw ApiError(http::status::internal_server_error, "internal", "unexpected delete result");
}

namespace {

// The one route table: method, path, handler, whether it changes state, and what
// /api/openapi.json says of it.
struct RouteSpec {
  http::verb method;
  const char* pattern;
  Response (*handler)(const ApiContext&, const RouteRequest&);
  bool mutating;
  const char* summary;
  std::vector<const char*> query;
  const char* body;  // request body description, or nullptr
  std::vector<int> statuses;
};

Response HandleOpenApi(const ApiContext& context, const RouteRequest& /*request*/) {
  return JsonResponse(http::status::ok, OpenApiDocument(context.version));
}

const std::vector<RouteSpec>& RouteSpecs() {
  static const std::vector<RouteSpec> specs = {
      {http::verb::get, "/api/health", &HandleHealth, false, "server health, version and store writer counters", {},
       nullptr, {200}},
      {http::verb::get, "/api/catalog", &HandleCatalog, false,
       "plants, references, disturbances and controllers with their parameter schemas", {}, nullptr, {200}},
      {http::verb::get, "/api/presets", &HandleListPresets, false, "the shipped scenarios: name, description, plant, controller",
       {}, nullptr, {200}},
      {http::verb::get, "/api/presets/{name}", &HandleGetPreset, false, "one preset's full scenario JSON", {}, nullptr,
       {200, 400, 404}},
      {http::verb::get, "/api/runs", &HandleListRuns, false, "stored runs, newest first",
       {"limit", "offset", "status", "controller", "preset", "name"}, nullptr, {200, 400}},
      {http::verb::post, "/api/runs", &HandleCreateRun, true,
       "start a run: it starts at once or queues; every scenario problem is reported here",
       {}, "a scenario, or {\"preset\": name, \"overrides\": {\"/json/pointer\": value}}", {201, 400, 404, 413, 429}},
      {http::verb::get, "/api/runs/{id}", &HandleGetRun, false, "one run: scenario, status, timing, channels, metrics", {},
       nullptr, {200, 400, 404}},
      {http::verb::delete_, "/api/runs/{id}", &HandleDeleteRun, true, "delete a run with its samples, metrics and events",
       {}, nullptr, {200, 400, 404, 409}},
      {http::verb::get, "/api/runs/{id}/series", &HandleGetSeries, false,
       "recorded samples, columnar JSON (min/max-downsampled to max_points), CSV, or f64: raw little-endian "
       "doubles channel after channel, layout in the X-Wmrlab-Channels and X-Wmrlab-Rows headers",
       {"channels", "max_points", "from", "to", "format"}, nullptr, {200, 400, 404}},
      {http::verb::get, "/api/runs/{id}/events", &HandleListEvents, false, "the run's events (parameter changes, ...)",
       {"kind", "limit", "offset"}, nullptr, {200, 400, 404}},
      {http::verb::post, "/api/runs/{id}/stop", &HandleStopRun, true, "stop a queued or running run", {}, nullptr,
       {202, 400, 404, 409}},
      {http::verb::patch, "/api/runs/{id}/params", &HandleChangeParams, true,
       "live tuning: validated now, applied at the next control tick, stored as an event", {},
       "{\"params\": {...}} (a cascade nests {\"outer\": {...}} / {\"inner\": {...}})", {200, 400, 404, 409}},
      {http::verb::get, "/api/compare", &HandleCompare, false,
       "runs side by side: scenario differences, parameters, metric table with the best per column (json, csv, latex)",
       {"ids", "batch", "tuning", "preset", "status", "controller", "name", "limit", "offset", "metrics", "format"}, nullptr,
       {200, 400, 404}},
      {http::verb::get, "/api/compare/bands", &HandleCompareBands, false,
       "Monte Carlo band of one channel over runs: mean, 95 % confidence band of the mean, min, max",
       {"ids", "batch", "tuning", "preset", "status", "controller", "name", "limit", "offset", "channel", "points"}, nullptr,
       {200, 400, 404}},
      {http::verb::get, "/api/golden", &HandleListGolden, false, "the golden (baseline) run of each preset", {}, nullptr,
       {200}},
      {http::verb::get, "/api/presets/{name}/golden", &HandleGetGolden, false, "a preset's golden run", {}, nullptr,
       {200, 404}},
      {http::verb::put, "/api/presets/{name}/golden", &HandleSetGolden, true, "mark an ended run as the preset's baseline",
       {}, "{\"run_id\": id}", {200, 400, 404, 409}},
      {http::verb::delete_, "/api/presets/{name}/golden", &HandleClearGolden, true, "unmark the preset's baseline", {},
       nullptr, {200, 404}},
      {http::verb::post, "/api/runs/{id}/check", &HandleCheckRun, true,
       "check a run against a baseline with abs/rel/time tolerances per channel and metric: pass/fail, first violations",
       {}, "{\"baseline\", \"default\", \"channels\", \"metrics\", \"only_listed\"} (all optional)", {200, 400, 404, 409}},
      {http::verb::post, "/api/runs/{id}/rerun", &HandleRerun, true,
       "run the stored scenario again, replaying its live parameter changes at their ticks (bit for bit)", {},
       "{\"replay_events\": true} (optional)", {201, 400, 404, 429}},
      {http::verb::get, "/api/runs/{id}/manifest", &HandleManifest, false,
       "the run's reproducibility manifest: scenario hash, seed, code and solver versions", {}, nullptr, {200, 404}},
      {http::verb::post, "/api/runs/{id}/promote", &HandlePromote, true,
       "turn the run's scenario with its final gains into a new (stored) preset", {},
       "{\"name\": preset name, \"description\": text}", {201, 400, 404, 409}},
      {http::verb::get, "/api/runs/{id}/export", &HandleExportRun, false,
       "the whole run as one JSON document (record, manifest, events, every sample) or, with format=mcap, as an MCAP "
       "file for Foxglove/Lichtblick (docs/foxglove.md)", {"format"}, nullptr, {200, 400, 404}},
      {http::verb::post, "/api/batches", &HandleCreateBatch, true,
       "start a batch: base scenario x grid | random | lhs | list over declared parameters x seeds", {},
       "see docs/research-api.md", {201, 400, 429}},
      {http::verb::get, "/api/batches", &HandleListBatches, false, "batches, newest first, with progress",
       {"limit", "offset"}, nullptr, {200, 400}},
      {http::verb::get, "/api/batches/{id}", &HandleGetBatch, false,
       "a batch's progress (done / running / queued / failed, ETA) and members", {"members"}, nullptr, {200, 400, 404}},
      {http::verb::post, "/api/batches/{id}/cancel", &HandleCancelBatch, true,
       "cancel a batch: in-flight members stop within a step, no more start", {}, nullptr, {202, 404, 409}},
      {http::verb::post, "/api/tunings", &HandleCreateTuning, true,
       "start an automatic tuning of gains with an NLopt derivative-free algorithm; every trial a stored run", {},
       "see docs/research-api.md", {201, 400, 429}},
      {http::verb::get, "/api/tunings", &HandleListTunings, false, "tunings, newest first", {"limit", "offset"}, nullptr,
       {200, 400}},
      {http::verb::get, "/api/tunings/{id}", &HandleGetTuning, false, "a tuning's trials, objective history and best gains",
       {}, nullptr, {200, 404}},
      {http::verb::post, "/api/tunings/{id}/cancel", &HandleCancelTuning, true, "stop a tuning", {}, nullptr,
       {202, 404, 409}},
      {http::verb::post, "/api/tunings/{id}/apply", &HandleApplyTuning, true, "start a run with the best gains found", {},
       nullptr, {201, 404, 409, 429}},
      {http::verb::get, "/api/openapi.json", &HandleOpenApi, false, "this document", {}, nullptr, {200}},
  };
  return specs;
}

}  // namespace

json OpenApiDocument(const std::string& version) {
  json paths = json::object();
  for (const RouteSpec& spec : RouteSpecs()) {
    std::string path = spec.pattern;
    json operation = {{"summary", spec.summary}, {"responses", json::object()}};
    json parameters = json::array();
    for (std::size_t open = path.find('{'); open != std::string::npos; open = path.find('{', open + 1)) {
      const std::string name = path.substr(open + 1, path.find('}', open) - open - 1);
      parameters.push_back({{"name", name}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}});
    }
    for (const char* name : spec.query)
      parameters.push_back({{"name", name}, {"in", "query"}, {"required", std::string(name) == "ids"},
                            {"schema", {{"type", "string"}}}});
    if (!parameters.empty()) operation["parameters"] = std::move(parameters);
    if (spec.body)
      operation["requestBody"] = {{"required", true}, {"description", spec.body},
                                  {"content", {{"application/json", {{"schema", {{"type", "object"}}}}}}}};
    for (int status : spec.statuses)
      operation["responses"][std::to_string(status)] = {
          {"description", status < 400 ? "success" : "error: {\"error\": {\"code\", \"message\", \"field\", \"hint\"}}"}};
    std::string method(ToStd(http::to_string(spec.method)));
    for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    paths[path][method] = std::move(operation);
  }
  paths["/ws/runs/{id}"]["get"] = {
      {"summary", "WebSocket (upgrade): hello, live sample/event frames at ?rate= Hz (default 30), a final status; "
                  "client messages set_params and set_rate"},
      {"parameters", json::array({{{"name", "id"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}},
                                  {{"name", "rate"}, {"in", "query"}, {"required", false}, {"schema", {{"type", "number"}}}}})},
      {"responses", {{"101", {{"description", "switching protocols"}}}, {"404", {{"description", "no such run"}}}}}};
  return {{"openapi", "3.0.3"},
          {"info", {{"title", "wmrlab"}, {"version", version},
                    {"description", "Wheeled mobile robot simulations under robust controllers: runs, live viewing, tuning, store"}}},
          {"paths", std::move(paths)}};
}

namespace {

// The routes whose handlers read many rows or build scenarios: they run on the HTTP server's
// request pool, never on an I/O thread (server/transport/http_server.h), so that health, the page and the
// live viewers stay responsive while they work. Health, catalog, presets and static files are
// light and stay inline.
bool RunsOffTheIoThreads(const RouteSpec& spec) {
  static const std::vector<std::pair<http::verb, std::string_view>> kHeavy = {
      {http::verb::get, "/api/runs"},
      {http::verb::post, "/api/runs"},
      {http::verb::get, "/api/runs/{id}"},
      {http::verb::get, "/api/runs/{id}/series"},
      {http::verb::get, "/api/runs/{id}/events"},
      {http::verb::get, "/api/runs/{id}/export"},
      {http::verb::get, "/api/runs/{id}/manifest"},
      {http::verb::post, "/api/runs/{id}/check"},
      {http::verb::post, "/api/runs/{id}/rerun"},
      {http::verb::get, "/api/compare"},
      {http::verb::get, "/api/compare/bands"},
      {http::verb::post, "/api/batches"},
      {http::verb::post, "/api/tunings"},
      {http::verb::post, "/api/tunings/{id}/apply"},
  };
  return std::any_of(kHeavy.begin(), kHeavy.end(),
                     [&](const auto& heavy) { return heavy.first == spec.method && heavy.second == spec.pattern; });
}

}  // namespace

std::vector<Route> ApiRoutes(std::shared_ptr<const ApiContext> context) {
  std::vector<Route> routes;
  for (const RouteSpec& spec : RouteSpecs()) {
    auto handler = spec.handler;
    routes.push_back({spec.method, spec.pattern,
                      [context, handler](const RouteRequest& request) { return handler(*context, request); },
                      spec.mutating, RunsOffTheIoThreads(spec),
                      std::vector<std::string>(spec.query.begin(), spec.query.end())});
  }
  return routes;
}

}  // namespace wmrlab

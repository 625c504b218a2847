#include "server/api/api_routes.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "server/api/openapi_document.h"
#include "server/api/request_parts.h"
#include "server/api/series_stream.h"
#include "server/common/json_response.h"
#include "sim/channel_meanings.h"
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
              {"wall_seconds", Optional(run.wall_seconds)},
              {"tags", run.tags},
              {"note", run.note}};
  if (detail) {
    out["scenario"] = run.scenario;
    out["channels"] = run.channels;
    out["channel_units"] = run.channel_units;
    out["channel_meta"] = ChannelMetaJson(run.channels, run.channel_units, run.scenario);  // charts8: units, codes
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

// HandleListRuns and HandlePatchRun: server/api/run_handlers.cc (the run query, the labels).

namespace {

Response RunResponse(const ApiContext& context, std::int64_t id) {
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

}  // namespace

Response HandleGetRun(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = RunId(request);
  // Ended: no longer queued or running here (RunManager forgets a run only once its end is in
  // the store).
  return AnswerWhenEnded(
      context, request, EndKind::kRun, id, [&context, id] { return !context.runs || !context.runs->IsActive(id); },
      [&context, id] { return RunResponse(context, id); });
}

namespace {

// The unit of each of `channels` from the run's channel table ("" unknown, as for runs stored
// before units were).
std::vector<std::string> UnitsOfSeries(Store& store, std::int64_t id, const std::vector<std::string>& channels) {
  std::vector<std::string> units(channels.size());
  if (auto run = store.GetRun(id))
    for (std::size_t c = 0; c < channels.size(); ++c)
      for (std::size_t i = 0; i < run->channels.size() && i < run->channel_units.size(); ++i)
        if (run->channels[i] == channels[c]) units[c] = run->channel_units[i];
  return units;
}

}  // namespace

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
  const bool with_units = OptionalInteger(request, "units", 0, 1).value_or(0) == 1;  // charts8: units row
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
    const std::vector<std::string> units = with_units ? UnitsOfSeries(store, id, plan->channels) : std::vector<std::string>{};
    if (!query.max_points || plan->window_samples <= *query.max_points)
      return StreamedSeriesResponse(store, id, std::move(*plan), series_format, kStreamPieceValues, units);
    return SeriesResponse(id, DownsampleSeries(store, id, *plan, *query.max_points), series_format, units);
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
// /api/openapi.json says of it: its typed query parameters (the router accepts exactly these
// keys), request and response schemas (server/api/openapi_schemas.cc) and the statuses only this
// route answers (server/api/openapi_document.h adds those every route shares).
struct RouteSpec {
  http::verb method;
  const char* pattern;
  Response (*handler)(const ApiContext&, const RouteRequest&);
  bool mutating;
  const char* summary;
  std::vector<QueryParameter> query;
  const char* body;  // the request body's schema, or "" for none
  std::vector<int> statuses;
  const char* response;  // the success body's schema
  std::vector<std::string> other_media = {};
  bool body_optional = false;
};

using Type = QueryParameter::Type;

QueryParameter Integer(const char* name, std::int64_t minimum, std::int64_t maximum, const char* description,
                       std::optional<std::int64_t> fallback = std::nullopt) {
  QueryParameter parameter{name, Type::kInteger, description, static_cast<double>(minimum),
                           static_cast<double>(maximum)};
  if (fallback) parameter.default_value = *fallback;
  return parameter;
}
QueryParameter Text(const char* name, const char* description) { return {name, Type::kString, description}; }
QueryParameter Choice(const char* name, std::vector<std::string> allowed, const char* fallback, const char* description) {
  QueryParameter parameter{name, Type::kString, description};
  parameter.allowed = std::move(allowed);
  parameter.default_value = fallback;
  return parameter;
}
QueryParameter Limit(std::int64_t maximum, std::int64_t fallback) {
  return Integer("limit", 1, maximum, "page size", fallback);
}
QueryParameter Offset() { return Integer("offset", 0, std::numeric_limits<int>::max(), "items to skip", 0); }
// Answers when the object ends or after this many seconds (0..300), whichever comes first.
QueryParameter Wait() {
  return {"wait", Type::kNumber, "seconds to wait for the object to end before answering (0 to 300)", 0.0, 300.0};
}
// The run selection of /api/compare and /api/compare/bands: exactly one of ids, batch, tuning
// or a filter.
std::vector<QueryParameter> Selection() {
  QueryParameter ids = Text("ids", "run ids, comma-separated (at most 500); or name the runs by batch, tuning or a filter");
  return {ids,
          Integer("batch", 1, std::numeric_limits<std::int64_t>::max(), "a batch's member runs"),
          Integer("tuning", 1, std::numeric_limits<std::int64_t>::max(), "a tuning's trial runs"),
          Text("preset", "filter: runs of this preset"),
          Text("status", "filter: run statuses, comma-separated"),
          Text("controller", "filter: controller type"),
          Text("name", "filter: name contains"),
          Integer("limit", 1, 500, "page size (default 500 for batch and tuning, 50 for a filter; not with ids)"),
          Integer("offset", 0, std::numeric_limits<int>::max(), "runs to skip (not with ids)")};
}
std::vector<QueryParameter> Plus(std::vector<QueryParameter> list, std::vector<QueryParameter> more) {
  list.insert(list.end(), more.begin(), more.end());
  return list;
}

Response HandleOpenApi(const ApiContext& context, const RouteRequest& /*request*/) {
  return JsonResponse(http::status::ok, OpenApiDocument(context.version));
}

const std::vector<RouteSpec>& RouteSpecs() {
  using verb = http::verb;
  static const std::vector<RouteSpec> specs = {
      {verb::get, "/api/health", &HandleHealth, false, "server health, version and store writer counters", {}, "", {200},
       "Health"},
      {verb::get, "/api/catalog", &HandleCatalog, false,
       "plants, references, disturbances and controllers with their parameter schemas", {}, "", {200, 503}, "Catalog"},
      {verb::get, "/api/presets", &HandleListPresets, false, "the shipped and promoted scenarios: name, description, plant, controller",
       {}, "", {200, 503}, "PresetList"},
      {verb::get, "/api/presets/{name}", &HandleGetPreset, false, "one preset's full scenario JSON", {}, "",
       {200, 404, 503}, "Scenario"},
      {verb::get, "/api/runs", &HandleListRuns, false, "stored runs, newest first, or as a query selects and sorts them",
       {Limit(kMaxRunsPageSize, 50), Offset(), Text("status", "run statuses, comma-separated (finished,diverged)"),
        Text("controller", "controller type"), Text("preset", "preset name"), Text("name", "name contains"),
        // issue 12 run table (server/research/run_query.h)
        Text("filter", "a query: controller = rmpc and metrics.errors.position_error.rms < 0.05 and tag = thesis "
                       "(at most 2000 characters; docs/research-api.md \"Run query\")"),
        Text("metrics", "metric pointers to return with each run, comma-separated (/errors/position_error/rms; at most 32)"),
        Text("sort", "a field (name, created, status, ...), params.<path>, metrics.<path> or a metric pointer"),
        Choice("order", {"asc", "desc"}, "desc", "sort direction")},
       "", {200, 400}, "RunList"},
      {verb::patch, "/api/runs/{id}", &HandlePatchRun, true, "rename a run, set its tags or its note", {},
       "PatchRunRequest", {200, 400, 404, 507}, "RunSummary"},
      {verb::post, "/api/runs", &HandleCreateRun, true,
       "start a run: it starts at once or queues; every scenario problem is reported here", {}, "CreateRunRequest",
       {201, 400, 404, 429, 507}, "Submitted"},
      {verb::get, "/api/runs/{id}", &HandleGetRun, false, "one run: scenario, status, timing, channels, metrics, events",
       {Wait()}, "", {200}, "RunDetail"},
      {verb::delete_, "/api/runs/{id}", &HandleDeleteRun, true, "delete a run with its samples, metrics and events", {},
       "", {200, 409}, "Deleted"},
      {verb::get, "/api/runs/{id}/series", &HandleGetSeries, false,
       "recorded samples, columnar JSON (min/max-downsampled to max_points), CSV, or f64: raw little-endian "
       "doubles channel after channel, layout in the X-Wmrlab-Channels and X-Wmrlab-Rows headers",
       {Text("channels", "channel names, comma-separated (default: all)"),
        Integer("max_points", 2, static_cast<std::int64_t>(kMaxSeriesPoints), "downsample (min/max) to at most this many rows"),
        {"from", Type::kNumber, "window start, simulated s"}, {"to", Type::kNumber, "window end, simulated s"},
        Choice("format", {"json", "csv", "f64"}, "json", "json, csv or f64 (raw little-endian doubles)"),
        Integer("units", 0, 1, "1: add the channels' units (CSV: a second header row; JSON: \"units\"; f64: X-Wmrlab-Units)")},
       "", {200, 400}, "Series", {"text/csv", "application/octet-stream"}},
      {verb::get, "/api/runs/{id}/events", &HandleListEvents, false, "the run's events (parameter changes, ...)",
       {Text("kind", "only events of this kind (params_changed, ...)"), Limit(100000, 1000), Offset()}, "", {200, 400},
       "EventList"},
      {verb::post, "/api/runs/{id}/stop", &HandleStopRun, true, "stop a queued or running run (no body, or {})", {}, "", {202, 400, 409},
       "Accepted"},
      {verb::patch, "/api/runs/{id}/params", &HandleChangeParams, true,
       "live tuning: validated now, applied at the next control tick, stored as an event", {}, "ParamsRequest",
       {200, 400, 409, 507}, "ParamsAccepted"},
      {verb::get, "/api/compare", &HandleCompare, false,
       "runs side by side: scenario differences, parameters, metric table with the best per column (json, csv, latex)",
       Plus(Selection(), {Text("metrics", "metric pointers, comma-separated, to restrict the table"),
                          Choice("format", {"json", "csv", "latex"}, "json", "json, csv or latex")}),
       "", {200, 400, 404}, "Comparison", {"text/csv", "application/x-tex"}},
      {verb::get, "/api/compare/bands", &HandleCompareBands, false,
       "Monte Carlo band of one channel over runs: mean, 95 % confidence band of the mean, min, max",
       Plus(Selection(), {[] {
                            QueryParameter channel = Text("channel", "the channel (x_e, ...)");
                            channel.required = true;
                            return channel;
                          }(),
                          Integer("points", 2, 5000, "time grid points", 200)}),
       "", {200, 400, 404}, "Bands"},
      // Compare at scale (issue 12): every compared run's samples in one request.
      {verb::get, "/api/compare/series", &HandleCompareSeries, false,
       "the samples of every selected run in one answer (min/max-downsampled to max_points each); a run "
       "lacking a channel names it in missing",
       Plus(Selection(), {[] {
                            QueryParameter channels = Text("channels", "channel names, comma-separated (1 to 32)");
                            channels.required = true;
                            return channels;
                          }(),
                          Integer("max_points", 2, 5000, "rows per run at most (runs x columns x max_points <= 2000000)", 500)}),
       "", {200, 400, 404}, "CompareSeries"},
      {verb::get, "/api/golden", &HandleListGolden, false, "the golden (baseline) run of each preset", {}, "", {200, 503},
       "GoldenList"},
      {verb::get, "/api/presets/{name}/golden", &HandleGetGolden, false, "a preset's golden run", {}, "", {200, 400, 404, 503},
       "Golden"},
      {verb::put, "/api/presets/{name}/golden", &HandleSetGolden, true, "mark an ended run as the preset's baseline", {},
       "GoldenRequest", {200, 400, 404, 409, 503, 507}, "Golden"},
      {verb::delete_, "/api/presets/{name}/golden", &HandleClearGolden, true, "unmark the preset's baseline", {}, "",
       {200, 400, 404, 503}, "Golden"},
      {verb::post, "/api/runs/{id}/check", &HandleCheckRun, true,
       "check a run against a baseline with abs/rel/time tolerances per channel and metric: pass/fail, first violations",
       {}, "CheckRequest", {200, 400, 404, 409}, "CheckReport", {}, true},
      {verb::post, "/api/runs/{id}/rerun", &HandleRerun, true,
       "run the stored scenario again, replaying its live parameter changes at their ticks (bit for bit)", {},
       "RerunRequest", {201, 400, 429, 507}, "Submitted", {}, true},
      {verb::get, "/api/runs/{id}/manifest", &HandleManifest, false,
       "the run's reproducibility manifest: scenario hash, seed, code and solver versions", {}, "", {200, 404},
       "Manifest"},
      {verb::post, "/api/runs/{id}/promote", &HandlePromote, true,
       "turn the run's scenario with its final gains into a new (stored) preset", {}, "PromoteRequest",
       {201, 400, 409, 507}, "Promoted"},
      {verb::get, "/api/runs/{id}/export", &HandleExportRun, false,
       "the whole run as one JSON document (record, manifest, events, every sample) or, with format=mcap, as an MCAP "
       "file for Foxglove/Lichtblick (docs/foxglove.md); streamed either way",
       {Choice("format", {"json", "mcap"}, "json", "json, or mcap (application/octet-stream)")}, "", {200, 400},
       "RunExport", {"application/octet-stream"}},
      {verb::post, "/api/batches", &HandleCreateBatch, true,
       "start a batch: base scenario x grid | random | lhs | list over declared parameters x seeds", {}, "BatchSpec",
       {201, 400, 429, 503, 507}, "BatchCreated"},
      {verb::get, "/api/batches", &HandleListBatches, false, "batches, newest first, with progress",
       {Limit(500, 50), Offset()}, "", {200, 400, 503}, "BatchList"},
      {verb::get, "/api/batches/{id}", &HandleGetBatch, false,
       "a batch's progress (done / running / queued / failed, ETA) and members",
       {[] {
          QueryParameter members = Integer("members", 0, 1, "1: list the members; 0: progress only", 1);
          members.allowed = {"0", "1"};
          return members;
        }(),
        Wait()},
       "", {200, 400, 503}, "Batch"},
      {verb::post, "/api/batches/{id}/cancel", &HandleCancelBatch, true,
       "cancel a batch: in-flight members stop within a step, no more start", {}, "", {202, 409, 503}, "Accepted"},
      {verb::post, "/api/tunings", &HandleCreateTuning, true,
       "start an automatic tuning of gains with an NLopt derivative-free algorithm; every trial a stored run", {},
       "TuningSpec", {201, 400, 429, 503, 507}, "TuningCreated"},
      {verb::get, "/api/tunings", &HandleListTunings, false, "tunings, newest first", {Limit(500, 50), Offset()}, "",
       {200, 400, 503}, "TuningList"},
      {verb::get, "/api/tunings/{id}", &HandleGetTuning, false, "a tuning's trials, objective history and best gains",
       {Wait()}, "", {200, 503}, "Tuning"},
      {verb::post, "/api/tunings/{id}/cancel", &HandleCancelTuning, true, "stop a tuning", {}, "", {202, 409, 503},
       "Accepted"},
      {verb::post, "/api/tunings/{id}/apply", &HandleApplyTuning, true, "start a run with the best gains found", {}, "",
       {201, 409, 429, 503, 507}, "Submitted"},
      // Studies (issue 16; server/api/study_handlers.cc, docs/studies.md).
      {verb::post, "/api/studies", &HandleCreateStudy, true,
       "run a study (studies/NAME.json): one batch per runs group, then its verdicts and report", {}, "StudyRequest",
       {201, 400, 404, 429, 503, 507}, "StudyCreated"},
      {verb::get, "/api/studies", &HandleListStudies, false,
       "every study file (paper, claim, where, paper values, expected verdicts) with its last full and reduced results",
       {}, "", {200, 503}, "StudyCatalog"},
      {verb::get, "/api/studies/{id}", &HandleGetStudy, false,
       "a study's status and progress (like a batch), its batch ids and, once ended, report.json", {}, "",
       {200, 400, 404, 503}, "Study"},
      {verb::post, "/api/studies/{id}/cancel", &HandleCancelStudy, true, "cancel a running study's batches", {}, "",
       {202, 400, 409, 503}, "Accepted"},
      {verb::get, "/api/studies/{id}/files/{file}", &HandleStudyFile, false,
       "a file of the study's report: report.md, report.tex, report.json or <metric>.svg", {}, "", {200, 400, 404, 503},
       "StudyFile", {"text/markdown", "application/x-tex", "image/svg+xml"}},
      {verb::get, "/api/openapi.json", &HandleOpenApi, false, "this document (OpenAPI 3.1)", {}, "", {200}, "OpenApi"},
  };
  return specs;
}

// The routes whose handlers read many rows or build scenarios: they run on the HTTP server's
// request pool, never on an I/O thread (server/transport/http_server.h), so that health, the page and the
// live viewers stay responsive while they work. Health, catalog, presets and static files are
// light and stay inline.
bool RunsOffTheIoThreads(const RouteSpec& spec) {
  static const std::vector<std::pair<http::verb, std::string_view>> kHeavy = {
      {http::verb::get, "/api/runs"},
      {http::verb::post, "/api/runs"},
      {http::verb::get, "/api/runs/{id}"},
      {http::verb::patch, "/api/runs/{id}"},  // a write on the store's one write connection
      {http::verb::get, "/api/runs/{id}/series"},
      {http::verb::get, "/api/runs/{id}/events"},
      {http::verb::get, "/api/runs/{id}/export"},
      {http::verb::get, "/api/runs/{id}/manifest"},
      {http::verb::post, "/api/runs/{id}/check"},
      {http::verb::post, "/api/runs/{id}/rerun"},
      {http::verb::get, "/api/compare"},
      {http::verb::get, "/api/compare/bands"},
      {http::verb::get, "/api/compare/series"},
      {http::verb::post, "/api/batches"},
      {http::verb::post, "/api/batches/{id}/cancel"},  // a Slurm batch's cancel runs scancel
      {http::verb::post, "/api/tunings"},
      {http::verb::post, "/api/tunings/{id}/apply"},
      {http::verb::post, "/api/studies"},                   // reads the study file, starts its batches
      {http::verb::get, "/api/studies"},                    // reads every study file and the last reports
      {http::verb::get, "/api/studies/{id}"},
      {http::verb::post, "/api/studies/{id}/cancel"},
      {http::verb::get, "/api/studies/{id}/files/{file}"},
  };
  return std::any_of(kHeavy.begin(), kHeavy.end(),
                     [&](const auto& heavy) { return heavy.first == spec.method && heavy.second == spec.pattern; });
}

}  // namespace

std::vector<OperationDeclaration> ApiOperations() {
  std::vector<OperationDeclaration> operations;
  for (const RouteSpec& spec : RouteSpecs()) {
    OperationDeclaration operation{spec.method, spec.pattern, spec.summary, spec.query, spec.body};
    operation.request_optional = spec.body_optional;
    operation.response_schema = spec.response;
    operation.statuses = spec.statuses;
    operation.other_media = spec.other_media;
    operation.mutating = spec.mutating;
    operation.offload = RunsOffTheIoThreads(spec);
    operation.needs_token = !(spec.method == http::verb::get && std::string_view(spec.pattern) == "/api/health");
    operations.push_back(std::move(operation));
  }
  OperationDeclaration viewer{http::verb::get, "/ws/runs/{id}",
                              "WebSocket (upgrade): hello, live sample/event frames at ?rate= Hz, a final status; "
                              "client messages set_params and set_rate (server/api/run_viewer.cc)",
                              {{"rate", Type::kNumber, "frames per second, Hz", 0.1, 120.0, {}, 30.0}}};
  viewer.statuses = {101, 400, 404, 426, 503};
  viewer.websocket = true;
  operations.push_back(std::move(viewer));
  OperationDeclaration control{http::verb::get, "/ws/runs/{id}/control",
                               "WebSocket (upgrade, subprotocol wmrlab.controller.v1): the link of the run's external "
                               "controller: hello, then setup, one step/command pair per tick, end "
                               "(docs/external-controllers.md; server/api/controller_socket.cc)",
                               {}};
  control.statuses = {101, 400, 404, 409, 426};
  control.websocket = true;
  operations.push_back(std::move(control));
  // server/foxglove/foxglove_server.h: the live view of every active run, or (?replay) a stored one.
  OperationDeclaration foxglove{
      http::verb::get, "/foxglove",
      "Foxglove WebSocket protocol (upgrade, subprotocol foxglove.websocket.v1; docs/foxglove.md): every queued or "
      "running run live at ?rate= Hz, or with ?replay=RUN_ID a stored run replayed at ?speed= times simulated time "
      "with the time capability",
      {{"rate", Type::kNumber, "live view: sample frames per second per run, Hz (not with replay)", 0.1, 120.0, {}, 30.0},
       {"replay", Type::kInteger, "replay this stored, ended run instead of the live view", 1.0,
        static_cast<double>(std::numeric_limits<std::int64_t>::max())},
       {"speed", Type::kNumber, "replay: times simulated time, above 0 and at most 100 (only with replay)", 0.0, 100.0,
        {}, 1.0}}};
  foxglove.statuses = {101, 400, 404, 409, 426};
  foxglove.websocket = true;
  operations.push_back(std::move(foxglove));
  return operations;
}

json OpenApiDocument(const std::string& version) { return BuildOpenApiDocument(ApiOperations(), version); }

std::vector<Route> ApiRoutes(std::shared_ptr<const ApiContext> context) {
  ConnectEndWaiters(*context);
  std::vector<Route> routes;
  for (const RouteSpec& spec : RouteSpecs()) {
    auto handler = spec.handler;
    std::vector<std::string> known;
    for (const QueryParameter& parameter : spec.query) known.push_back(parameter.name);
    routes.push_back({spec.method, spec.pattern,
                      [context, handler](const RouteRequest& request) { return handler(*context, request); },
                      spec.mutating, RunsOffTheIoThreads(spec), std::move(known)});
  }
  return routes;
}

}  // namespace wmrlab

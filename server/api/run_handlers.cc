// The handlers that start, stop, tune and compare runs, and serve the presets (declared in
// server/api/api_routes.h, bound in its route table).

#include <algorithm>
#include <limits>
#include <set>

#include "server/api/api_routes.h"
#include "server/api/queue_refusal.h"
#include "server/api/request_parts.h"
#include "server/api/writable_store.h"
#include "server/common/json_response.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/scenario_source.h"
#include "server/research/run_query.h"
#include "server/storage/research_store.h"
#include "server/storage/run_metadata.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::string EscapePointerToken(const std::string& token) {
  std::string out;
  for (char c : token) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

json LoadPreset(const ApiContext& context, const json& name, const std::string& field) {
  if (!name.is_string())
    throw ApiError(http::status::bad_request, "invalid_type", "preset must be a string, got " + std::string(name.type_name()),
                   field, "GET /api/presets lists the names");
  const std::string text = name.get<std::string>();
  const PresetLibrary& presets = RequirePresets(context);
  if (IsValidPresetName(text) && !presets.Contains(text) && context.research)
    if (auto promoted = context.research->PromotedPreset(text)) return *promoted;  // made by POST /api/runs/{id}/promote
  if (!IsValidPresetName(text) || !presets.Contains(text))
    throw ApiError(http::status::not_found, "preset_not_found", "no preset " + SafeDump(name), field,
                   "GET /api/presets lists the names");
  try {
    return presets.Load(text);
  } catch (const InputError& e) {
    throw ApiError(http::status::internal_server_error, "preset_unreadable", e.what(), field);
  }
}

// One entry of GET /api/presets: {name, title, description, plant, controller}, read without
// assuming the document is a valid scenario.
json PresetSummary(const std::string& name, const json& scenario) {
  auto text = [&](const char* key) { return scenario.contains(key) && scenario[key].is_string() ? scenario[key] : json(""); };
  auto type = [&](const char* key) {
    return scenario.contains(key) && scenario[key].is_object() && scenario[key].contains("type") ? scenario[key]["type"]
                                                                                                : json(nullptr);
  };
  return {{"name", name}, {"title", text("name")}, {"description", text("description")},
          {"plant", type("plant")}, {"controller", type("controller")}};
}

[[noreturn]] void ThrowLabelProblem(const RunLabelProblem& problem) {
  throw ApiError(http::status::bad_request, "invalid_label", problem.message + ": must be " + problem.rule, problem.field,
                 problem.rule);
}

// 400 invalid_query: the message names the character (1-based), `position` gives it 0-based.
Response InvalidQueryResponse(const QueryError& e) {
  json error = {{"code", "invalid_query"}, {"message", e.what()}, {"field", "filter"},
                {"hint", "fields: id, name, preset, controller, status, note, tag, created, params.<path>, "
                         "metrics.<path>; operators = != < <= > >= ~; and, or, parentheses"},
                {"position", e.position()}};
  return JsonResponse(http::status::bad_request, {{"error", std::move(error)}});
}

}  // namespace

Response SubmitRunResponse(RunManager& runs, const json& scenario, RunManager::SubmitOptions options, const json& extra) {
  try {
    const RunManager::Submitted submitted = runs.Submit(scenario, std::move(options));
    json body = {{"id", submitted.id}, {"status", submitted.status}};
    body.update(extra);
    return JsonResponse(http::status::created, body);
  } catch (const ValidationError& e) {
    return ScenarioErrorResponse(e.issues());
  } catch (const QueueFullError& e) {
    return TooManyQueuedResponse(e);
  }
}

Response HandleCreateRun(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  RunManager& runs = RequireRuns(context);
  const json body = RequireObjectBody(request);
  // {"preset", "overrides"}, {"scenario"} or the scenario itself, under the one set of rules of
  // server/scenarios/scenario_source.h; every problem of the source is reported at once.
  if (body.contains("preset")) RequirePresets(context);
  // The run's labels sit beside preset/overrides/scenario; in a bare scenario, `name` is the
  // scenario's own (and so the run's), tags and note sit beside it.
  const bool sourced_body = body.contains("preset") || body.contains("scenario");
  json source = body;
  RunLabels labels;
  json label_fields = json::object();
  for (const char* key : {"name", "tags", "note"})
    if (source.contains(key) && (sourced_body || std::string_view(key) != "name")) {
      label_fields[key] = source[key];
      source.erase(key);
    }
  if (auto problem = ParseRunLabels(label_fields, labels)) ThrowLabelProblem(*problem);
  ValidationIssues issues;
  SourcedScenario sourced =
      ScenarioFromSource(source, "", MakePresetLoader(context.presets, context.research), issues, BareScenario::kAllowed);
  if (sourced.unknown_preset)
    throw ApiError(http::status::not_found, "preset_not_found", "no preset " + SafeDump(body["preset"]), "/preset",
                   "GET /api/presets lists the names");
  if (!sourced.ok) return ScenarioErrorResponse(issues.issues());
  RunManager::SubmitOptions options;
  options.preset = std::move(sourced.preset);
  options.name = std::move(labels.name);
  if (labels.tags) options.tags = std::move(*labels.tags);
  if (labels.note) options.note = std::move(*labels.note);
  return SubmitRunResponse(runs, sourced.scenario, std::move(options));
}

Response HandleListRuns(const ApiContext& context, const RouteRequest& request) {
  RunListRequest query;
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
  query.filter = request.Query("filter").value_or("");
  if (auto metrics = request.Query("metrics")) query.metrics = SplitList(*metrics, "metrics");
  query.sort = request.Query("sort");
  const std::string order = request.Query("order").value_or("desc");
  if (order != "asc" && order != "desc")
    throw ApiError(http::status::bad_request, "invalid_parameter", "order must be asc or desc, got " + Quoted(order),
                   "order");
  query.ascending = order == "asc";

  RunListPage page;
  try {
    page = ListRunsByQuery(RequireStore(context), query);
  } catch (const QueryError& e) {
    return InvalidQueryResponse(e);
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    if (what == "sort")
      throw ApiError(http::status::bad_request, "invalid_parameter", "sort " + Quoted(*query.sort) + " names no field",
                     "sort", "a field (id, name, preset, controller, status, note, created), params.<path>, "
                             "metrics.<path> or a metric pointer (/errors/position_error/rms)");
    throw ApiError(http::status::bad_request, "invalid_parameter", what, "metrics",
                   "metric pointers such as /errors/position_error/rms, comma-separated");
  }
  json runs = json::array();
  for (const auto& row : page.rows) {
    json entry = RunToJson(row.run, false);
    if (!query.metrics.empty()) entry["metric_values"] = row.metric_values;
    runs.push_back(std::move(entry));
  }
  return JsonResponse(http::status::ok,
                      {{"runs", std::move(runs)}, {"total", page.total}, {"limit", query.limit}, {"offset", query.offset}});
}

Response HandlePatchRun(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  const std::int64_t id = ParseRunId(request.Param("id"));
  const json body = RequireObjectBody(request);
  for (const auto& [key, value] : body.items())
    if (key != "name" && key != "tags" && key != "note")
      throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + SafeDump(json(key)),
                     "/" + EscapePointerToken(key), "a run's labels are name, tags and note");
  RunLabels labels;
  if (auto problem = ParseRunLabels(body, labels)) ThrowLabelProblem(*problem);
  if (labels.empty())
    throw ApiError(http::status::bad_request, "missing_field", "nothing to change", "",
                   "send any of {\"name\": ..., \"tags\": [...], \"note\": ...}");
  Store& store = RequireStore(context);
  if (!UpdateRunLabels(store, id, labels)) throw RunNotFoundError(id);
  auto run = store.GetRun(id);
  if (!run) throw RunNotFoundError(id);
  return JsonResponse(http::status::ok, RunToJson(*run, false));
}

Response HandleStopRun(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  // No body, or an empty object: a stop has no options, and a field sent here would be ignored silently.
  const json body = OptionalObjectBody(request);
  if (!body.empty()) {
    const std::string key = body.begin().key();
    throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + SafeDump(json(key)) + ": a stop takes no body",
                   "/" + EscapePointerToken(key), "send no body (or {})");
  }
  RunManager& runs = RequireRuns(context);
  if (runs.Stop(id)) return JsonResponse(http::status::accepted, {{"id", id}, {"status", "stopping"}});
  if (!context.store || !context.store->GetRun(id)) throw RunNotFoundError(id);
  throw ApiError(http::status::conflict, "run_not_active", "run " + std::to_string(id) + " has already ended", "id",
                 "only a queued or running run can be stopped");
}

Response HandleChangeParams(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  const std::int64_t id = ParseRunId(request.Param("id"));
  const json body = RequireObjectBody(request);
  for (const auto& [key, value] : body.items())
    if (key != "params")
      throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + SafeDump(json(key)), "/" + EscapePointerToken(key),
                     "the body is {\"params\": {...}}");
  if (!body.contains("params"))
    throw ApiError(http::status::bad_request, "missing_field", "params is required", "/params",
                   "the body is {\"params\": {...}}");
  if (!body["params"].is_object() || body["params"].empty())
    throw ApiError(http::status::bad_request, "invalid_type", "params must be a non-empty object", "/params",
                   "e.g. {\"params\": {\"k1\": 2}}");
  RunManager& runs = RequireRuns(context);
  const RunManager::ChangeOutcome outcome = runs.ChangeParameters(id, body["params"]);
  switch (outcome.result) {
    case RunManager::ChangeResult::kAccepted:
      return JsonResponse(http::status::ok, {{"accepted", true}, {"params", body["params"]}});
    case RunManager::ChangeResult::kRejected: {
      // The same code as the WebSocket's set_params error frame (docs/research-api.md "Errors").
      return ValidationErrorResponse(outcome.issues.issues(), "invalid_params");
    }
    case RunManager::ChangeResult::kNotStarted:
      throw ApiError(http::status::conflict, "run_not_started", "run " + std::to_string(id) + " is still queued", "id",
                     "change its parameters once it runs, or start it with them");
    case RunManager::ChangeResult::kNotActive: break;
  }
  if (!context.store || !context.store->GetRun(id)) throw RunNotFoundError(id);
  throw ApiError(http::status::conflict, "run_not_active", "run " + std::to_string(id) + " has already ended", "id",
                 "only a running run can be tuned");
}

Response HandleListPresets(const ApiContext& context, const RouteRequest& /*request*/) {
  const PresetLibrary& presets = RequirePresets(context);
  json list = json::array();
  for (const std::string& name : presets.Names()) {
    try {
      list.push_back(PresetSummary(name, presets.Load(name)));
    } catch (const InputError&) {
      // An unreadable file is not a preset; GET /api/presets/{name} reports its error.
    }
  }
  if (context.research)
    for (const std::string& name : context.research->PromotedPresetNames()) {
      auto scenario = context.research->PromotedPreset(name);
      if (!scenario || !scenario->is_object()) continue;
      json summary = PresetSummary(name, *scenario);
      summary["source"] = "promoted";
      list.push_back(std::move(summary));
    }
  return JsonResponse(http::status::ok, {{"presets", std::move(list)}});
}

Response HandleGetPreset(const ApiContext& context, const RouteRequest& request) {
  return JsonResponse(http::status::ok, LoadPreset(context, json(request.Param("name")), "name"));
}

}  // namespace wmrlab

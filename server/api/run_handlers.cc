// The handlers that start, stop, tune and compare runs, and serve the presets (declared in
// server/api/api_routes.h, bound in its route table).

#include <algorithm>
#include <set>

#include "server/api/api_routes.h"
#include "server/api/queue_refusal.h"
#include "server/api/request_parts.h"
#include "server/api/writable_store.h"
#include "server/common/json_response.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/scenario_source.h"
#include "server/storage/research_store.h"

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
  ValidationIssues issues;
  SourcedScenario sourced =
      ScenarioFromSource(body, "", MakePresetLoader(context.presets, context.research), issues, BareScenario::kAllowed);
  if (sourced.unknown_preset)
    throw ApiError(http::status::not_found, "preset_not_found", "no preset " + SafeDump(body["preset"]), "/preset",
                   "GET /api/presets lists the names");
  if (!sourced.ok) return ScenarioErrorResponse(issues.issues());
  RunManager::SubmitOptions options;
  options.preset = std::move(sourced.preset);
  return SubmitRunResponse(runs, sourced.scenario, std::move(options));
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

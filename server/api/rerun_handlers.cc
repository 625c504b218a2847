// The research loop's handlers that reproduce and hand out one run (docs/research-api.md):
// rerun and replay, the reproducibility manifest, promote to a preset, the whole-run export.
// Declared in server/api/api_routes.h, bound in its route table.

#include <algorithm>
#include <cmath>
#include <limits>

#include "controllers/assembly/simulation_builder.h"
#include "server/api/api_routes.h"
#include "server/api/queue_refusal.h"
#include "server/api/request_parts.h"
#include "server/api/series_stream.h"
#include "server/api/writable_store.h"
#include "server/common/json_response.h"
#include "server/foxglove/mcap_export.h"
#include "server/research/batch_manager.h"
#include "server/research/compare.h"
#include "server/research/golden_check.h"
#include "server/research/tuning_manager.h"
#include "server/scenarios/json_file.h"
#include "server/storage/research_store.h"

namespace wmrlab {

using json = nlohmann::json;

Response HandleRerun(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  const std::int64_t id = ParseRunId(request.Param("id"));
  const json body = OptionalObjectBody(request);
  bool replay = true;
  for (const auto& [key, value] : body.items()) {
    if (key != "replay_events")
      throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + Quoted(key), "/" + PointerToken(key),
                     "the body is {\"replay_events\": true|false}");
    if (!value.is_boolean())
      throw ApiError(http::status::bad_request, "invalid_field", "replay_events must be true or false, got " + SafeDump(value),
                     "/replay_events");
    replay = value.get<bool>();
  }
  Store& store = RequireStore(context);
  const RunRecord run = RequireRun(store, id);
  RunManager::SubmitOptions options;
  options.preset = run.preset;
  options.replayed_from = id;
  if (replay)
    for (const EventRecord& event : store.ListEvents(id, std::string("params_changed"), std::numeric_limits<int>::max(), 0))
      if (event.data.is_object() && event.data.contains("params"))
        options.scheduled_changes.push_back({event.t, event.data["params"]});
  const std::size_t replayed = options.scheduled_changes.size();
  return SubmitRunResponse(RequireRuns(context), run.scenario, std::move(options),
                           {{"source", id}, {"events_replayed", replayed}});
}

Response HandleManifest(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  const RunRecord run = RequireRun(RequireStore(context), id);
  if (run.manifest.is_null())
    throw ApiError(http::status::not_found, "no_manifest", "run " + std::to_string(id) + " predates manifests", "id");
  return JsonResponse(http::status::ok, run.manifest);
}

Response HandlePromote(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  const std::int64_t id = ParseRunId(request.Param("id"));
  const json body = RequireObjectBody(request);
  for (const auto& [key, value] : body.items())
    if (key != "name" && key != "description")
      throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + Quoted(key), "/" + PointerToken(key),
                     "the body is {\"name\": preset name, \"description\": text}");
  if (!body.contains("name") || !body["name"].is_string() || !IsValidPresetName(body["name"].get<std::string>()))
    throw ApiError(http::status::bad_request, "invalid_field",
                   "name must be a preset name (letters, digits, '-', '_', '.'), got " +
                       (body.contains("name") ? SafeDump(body["name"]) : std::string("nothing")),
                   "/name");
  if (body.contains("description") && !body["description"].is_string())
    throw ApiError(http::status::bad_request, "invalid_field", "description must be a string", "/description");
  const std::string name = body["name"].get<std::string>();
  Store& store = RequireStore(context);
  const RunRecord run = RequireRun(store, id);
  if (context.presets && context.presets->Contains(name))
    throw ApiError(http::status::conflict, "preset_exists", "a shipped preset is named " + Quoted(name), "/name");
  json scenario = run.scenario;
  const auto events = store.ListEvents(id, std::string("params_changed"), std::numeric_limits<int>::max(), 0);
  if (!events.empty() && events.back().data.is_object() && events.back().data.contains("parameters"))
    scenario["controller"]["params"] = events.back().data["parameters"];  // the gains in force at the end
  scenario["name"] = name;
  scenario["description"] = body.contains("description")
                                ? body["description"].get<std::string>()
                                : "Promoted from run " + std::to_string(id) + " (" + run.name + ") with its final gains (" +
                                      std::to_string(events.size()) + " live changes).";
  try {
    scenario = ToJson(ParseScenario(scenario));
  } catch (const ValidationError& e) {
    return ScenarioErrorResponse(e.issues());
  }
  if (!RequireResearch(context).AddPromotedPreset(name, scenario, id))
    throw ApiError(http::status::conflict, "preset_exists", "a promoted preset is named " + Quoted(name), "/name");
  return JsonResponse(http::status::created, {{"preset", name}, {"source_run", id}, {"events_applied", events.size()},
                                              {"controller", scenario["controller"]}});
}

Response HandleExportRun(const ApiContext& context, const RouteRequest& request) {
  const std::string format = request.Query("format").value_or("json");
  if (format != "json" && format != "mcap")
    throw ApiError(http::status::bad_request, "invalid_parameter", "format must be json or mcap, got " + Quoted(format),
                   "format", "CSV: GET /api/runs/{id}/series?format=csv");
  const std::int64_t id = ParseRunId(request.Param("id"));
  Store& store = RequireStore(context);
  RunRecord run = RequireRun(store, id);
  // Streamed, a few chunks at a time (server/api/series_stream.h): a run of millions of samples is
  // never held whole.
  std::optional<SeriesPlan> plan = store.PlanSeries(id, SeriesQuery{});
  if (!plan) throw RunNotFoundError(id);
  if (format == "mcap") {
    // The MCAP file of server/foxglove/mcap_export.h, piece by piece as the JSON export.
    class McapBody final : public BodyProducer {
     public:
      McapBody(Store& s, RunRecord r, SeriesPlan p) : export_(s, std::move(r), std::move(p)) {}
      std::optional<std::string> Next() override { return export_.Next(); }
      std::size_t peak_bytes() const override { return export_.peak_bytes(); }

     private:
      McapRunExport export_;
    };
    Response head{http::status::ok, 11};
    head.set(http::field::content_type, "application/octet-stream");
    head.set(http::field::content_disposition, "attachment; filename=\"" + McapFileName(id) + "\"");
    return StreamOrBuffer(std::move(head), std::make_shared<McapBody>(store, std::move(run), std::move(*plan)));
  }
  Response head = JsonTextResponse(http::status::ok, {});
  head.set(http::field::content_disposition, "inline; filename=\"run-" + std::to_string(id) + ".json\"");
  return StreamOrBuffer(std::move(head), MakeExportProducer(store, std::move(run), std::move(*plan)));
}

}  // namespace wmrlab

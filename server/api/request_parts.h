#pragma once
// Reading a request's parts and the context's services the same way in every handler file:
// bounded integers, finite numbers, comma-separated lists, object bodies, the run an id names.
// Each refusal is an ApiError naming the parameter, the value given and the rule.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/common/http_types.h"
#include "server/transport/router.h"

namespace wmrlab {

struct ApiContext;
struct RunRecord;
class ApiError;
class PresetLibrary;
class ResearchStore;
class RunManager;
class Store;

// An integer in [minimum, maximum]; otherwise 400 invalid_parameter naming `field`.
std::int64_t ParseInteger(const std::string& text, const std::string& field, std::int64_t minimum,
                          std::int64_t maximum);
// An id >= 1 (a run, batch or tuning id, in the path or a query value) named `field`.
std::int64_t PositiveId(const std::string& text, const std::string& field);
// The path's {id} as a run id (field "id").
std::int64_t ParseRunId(const std::string& text);
// A query integer in [minimum, maximum]; nullopt when absent.
std::optional<std::int64_t> OptionalInteger(const RouteRequest& request, const std::string& name,
                                            std::int64_t minimum, std::int64_t maximum);
// As OptionalInteger, `fallback` when absent.
int QueryInteger(const RouteRequest& request, const std::string& name, int fallback, int minimum, int maximum);
// A finite query number; nullopt when absent.
std::optional<double> OptionalFinite(const RouteRequest& request, const std::string& name);
// "a,b,c" -> {a, b, c}; an empty item is a 400 naming `field`.
std::vector<std::string> SplitList(const std::string& text, const std::string& field);

// The body as a JSON object (400 invalid_json / invalid_body otherwise).
nlohmann::json RequireObjectBody(const RouteRequest& request);
// As RequireObjectBody; an empty body is {}.
nlohmann::json OptionalObjectBody(const RouteRequest& request);

// The context's parts a route needs; a server started without one answers 503 (no_store,
// no_research, no_runs, no_presets).
Store& RequireStore(const ApiContext& context);
ResearchStore& RequireResearch(const ApiContext& context);
RunManager& RequireRuns(const ApiContext& context);
const PresetLibrary& RequirePresets(const ApiContext& context);

// 404 run_not_found for run `id`.
ApiError RunNotFoundError(std::int64_t id);
// The stored run `id`, or RunNotFoundError.
RunRecord RequireRun(Store& store, std::int64_t id);

// 200 with a text body (CSV, LaTeX) of `content_type`, shown inline as `filename` when given.
Response TextResponse(std::string body, const char* content_type, const std::string& filename = {});

}  // namespace wmrlab

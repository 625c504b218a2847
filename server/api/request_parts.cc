#include "server/api/request_parts.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "server/api/api_routes.h"
#include "server/common/json_response.h"

namespace wmrlab {

using json = nlohmann::json;

std::int64_t ParseInteger(const std::string& text, const std::string& field, std::int64_t minimum,
                          std::int64_t maximum) {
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

std::int64_t PositiveId(const std::string& text, const std::string& field) {
  return ParseInteger(text, field, 1, std::numeric_limits<std::int64_t>::max());
}

std::int64_t ParseRunId(const std::string& text) { return PositiveId(text, "id"); }

std::optional<std::int64_t> OptionalInteger(const RouteRequest& request, const std::string& name,
                                            std::int64_t minimum, std::int64_t maximum) {
  auto text = request.Query(name);
  if (!text) return std::nullopt;
  return ParseInteger(*text, name, minimum, maximum);
}

int QueryInteger(const RouteRequest& request, const std::string& name, int fallback, int minimum, int maximum) {
  const auto value = OptionalInteger(request, name, minimum, maximum);
  return value ? static_cast<int>(*value) : fallback;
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

json RequireObjectBody(const RouteRequest& request) {
  json body = ParseJsonBody(request.http.body());
  if (!body.is_object())
    throw ApiError(http::status::bad_request, "invalid_body",
                   "the body must be a JSON object, got " + std::string(body.type_name()), "", "send {...}");
  return body;
}

json OptionalObjectBody(const RouteRequest& request) {
  if (request.http.body().empty()) return json::object();
  return RequireObjectBody(request);
}

Store& RequireStore(const ApiContext& context) {
  if (!context.store) throw ApiError(http::status::service_unavailable, "no_store", "this server runs without a store");
  return *context.store;
}

ResearchStore& RequireResearch(const ApiContext& context) {
  if (!context.research)
    throw ApiError(http::status::service_unavailable, "no_research", "this server has no research store");
  return *context.research;
}

RunManager& RequireRuns(const ApiContext& context) {
  if (!context.runs) throw ApiError(http::status::service_unavailable, "no_runs", "this server does not run simulations");
  return *context.runs;
}

const PresetLibrary& RequirePresets(const ApiContext& context) {
  if (!context.presets) throw ApiError(http::status::service_unavailable, "no_presets", "no preset directory is configured");
  return *context.presets;
}

ApiError RunNotFoundError(std::int64_t id) {
  return ApiError(http::status::not_found, "run_not_found", "no run " + std::to_string(id), "id",
                  "GET /api/runs lists the stored runs");
}

RunRecord RequireRun(Store& store, std::int64_t id) {
  auto run = store.GetRun(id);
  if (!run) throw RunNotFoundError(id);
  return std::move(*run);
}

Response TextResponse(std::string body, const char* content_type, const std::string& filename) {
  Response response{http::status::ok, 11};
  response.set(http::field::content_type, content_type);
  if (!filename.empty()) response.set(http::field::content_disposition, "inline; filename=\"" + filename + "\"");
  response.body() = std::move(body);
  response.prepare_payload();
  return response;
}

}  // namespace wmrlab

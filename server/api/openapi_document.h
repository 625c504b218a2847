#pragma once
// Builds GET /api/openapi.json (OpenAPI 3.1, JSON Schema 2020-12) from the route table's
// declarations (server/api/api_routes.cc): each route's summary, typed query parameters, request
// and response schemas (server/api/openapi_schemas.h) and the statuses it answers. The route
// table also derives the router's accepted query keys from the same declarations, so the
// document and the unknown_parameter check cannot disagree.
//
// What every route shares is added here, from the router's rules (server/transport/router.h):
// 400 unknown_parameter, 401 and the bearerAuth scheme (all but GET /api/health), 403
// cross_origin and 421 misdirected_host, 500; for a route with a body 413 and 415; for an
// offloaded route 503 busy; for a route with an {id} 404.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/common/http_types.h"

namespace wmrlab {

// A query parameter a route reads: its name and the JSON Schema facts of its value.
struct QueryParameter {
  enum class Type { kInteger, kNumber, kString, kBoolean };
  std::string name = {};
  Type type = Type::kString;
  std::string description = {};
  std::optional<double> minimum = std::nullopt, maximum = std::nullopt;
  std::vector<std::string> allowed = {};  // an enum of the value's text forms; empty: any
  std::optional<nlohmann::json> default_value = std::nullopt;
  bool required = false;
};

// One operation of the document.
struct OperationDeclaration {
  http::verb method = http::verb::get;
  std::string pattern = {};  // "/api/runs/{id}"; {id} is an integer >= 1, {name} a preset name
  std::string summary = {};
  std::vector<QueryParameter> query = {};
  std::string request_schema = {};   // a components/schemas name; "" when the route takes no body
  bool request_optional = false;       // the body may be left out (rerun, check)
  std::string response_schema = {};  // the JSON body of its success statuses; "" for none
  std::vector<int> statuses = {};    // success and route-specific error statuses
  std::vector<std::string> other_media = {};  // success media types beside JSON (text/csv, ...)
  bool mutating = false;
  bool offload = false;
  bool websocket = false;  // an upgrade: 101, no JSON success body
  bool needs_token = true;  // false: GET /api/health, open to anyone
};

// The name of an operation as generated clients call it ("getRunsByIdSeries").
std::string OperationId(http::verb method, const std::string& pattern);

nlohmann::json BuildOpenApiDocument(const std::vector<OperationDeclaration>& operations, const std::string& version);

}  // namespace wmrlab

#include "server/api/openapi_document.h"

#include <algorithm>
#include <cctype>
#include <limits>
#include <set>
#include <stdexcept>

#include "server/api/openapi_schemas.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

json Ref(const std::string& schema) { return {{"$ref", "#/components/schemas/" + schema}}; }

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::string Capitalized(std::string text) {
  if (!text.empty()) text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return text;
}

// The path parameters the API uses; a pattern with any other is a programming error (the C++
// test builds the document from the whole table).
json PathParameter(const std::string& name) {
  if (name == "id")
    return {{"name", name}, {"in", "path"}, {"required", true},
            {"description", "a run, batch or tuning id"},
            {"schema", {{"type", "integer"}, {"format", "int64"}, {"minimum", 1}}}};
  if (name == "name")
    return {{"name", name}, {"in", "path"}, {"required", true},
            {"description", "a preset name (GET /api/presets lists them)"},
            {"schema", {{"type", "string"}, {"pattern", "^[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}$"}}}};
  if (name == "file")  // GET /api/studies/{id}/files/{file} (server/api/study_handlers.cc)
    return {{"name", name}, {"in", "path"}, {"required", true},
            {"description", "a file of a study's report: report.md, report.tex, report.json or <metric>.svg"},
            {"schema", {{"type", "string"}, {"pattern", "^[A-Za-z0-9_.-]{1,100}$"}}}};
  throw std::logic_error("openapi: untyped path parameter {" + name + "}");
}

// An integer bound kept as a double: int64's maximum reads back as 2^63, which a plain cast
// cannot represent (undefined behaviour, found by the fuzz build's UBSan), so the ends saturate.
std::int64_t IntegerBound(double value) {
  if (value >= 9223372036854775807.0) return std::numeric_limits<std::int64_t>::max();
  if (value <= -9223372036854775808.0) return std::numeric_limits<std::int64_t>::min();
  return static_cast<std::int64_t>(value);
}

json QueryParameterJson(const QueryParameter& parameter) {
  static const char* const kTypes[] = {"integer", "number", "string", "boolean"};
  json schema = {{"type", kTypes[static_cast<int>(parameter.type)]}};
  if (parameter.minimum) schema["minimum"] = *parameter.minimum;
  if (parameter.maximum) schema["maximum"] = *parameter.maximum;
  if (parameter.type == QueryParameter::Type::kInteger) {
    if (parameter.minimum) schema["minimum"] = IntegerBound(*parameter.minimum);
    if (parameter.maximum) schema["maximum"] = IntegerBound(*parameter.maximum);
  }
  if (!parameter.allowed.empty()) {
    json values = json::array();
    for (const std::string& text : parameter.allowed)
      values.push_back(parameter.type == QueryParameter::Type::kInteger ? json(std::stoll(text)) : json(text));
    schema["enum"] = std::move(values);
  }
  if (parameter.default_value) schema["default"] = *parameter.default_value;
  json out = {{"name", parameter.name}, {"in", "query"}, {"required", parameter.required}, {"schema", std::move(schema)}};
  if (!parameter.description.empty()) out["description"] = parameter.description;
  return out;
}

const char* StatusDescription(int status) {
  switch (status) {
    case 101: return "switching protocols: the WebSocket is open";
    case 200: return "ok";
    case 201: return "created";
    case 202: return "accepted: it ends within about a control step";
    case 400: return "bad request: the error names the field, the value and the rule (a bad id, query, body)";
    case 401: return "unauthorized: the server has a token and the request did not carry it as Authorization: Bearer";
    case 403: return "cross_origin: an Origin header that is not one of this server's";
    case 404: return "not found (run_not_found, preset_not_found, batch_not_found, ...)";
    case 409: return "conflict with the object's state (run_active, run_not_active, preset_exists, ...)";
    case 413: return "body_too_large";
    case 415: return "unsupported_media_type: a body whose Content-Type is not application/json";
    case 421: return "misdirected_host: the Host header is not one this server answers to (DNS rebinding)";
    case 426: return "upgrade_required: a plain GET of a WebSocket endpoint";
    case 429: return "too_many_queued: retry after the seconds in Retry-After";
    case 500: return "internal";
    case 503: return "busy, too many viewers or connections, or a component this server lacks";
    case 507: return "storage_full: the store cannot take new work (GET /api/health shows its state)";
    default: return "see the error body";
  }
}

// The first example a schema carries, for the media type of a request or success body.
std::optional<json> FirstExample(const std::string& schema) {
  const json& schemas = OpenApiSchemas();
  if (!schemas.contains(schema) || !schemas[schema].contains("examples")) return std::nullopt;
  return schemas[schema]["examples"].front();
}

json Responses(const OperationDeclaration& operation) {
  std::set<int> statuses(operation.statuses.begin(), operation.statuses.end());
  statuses.insert({400, 403, 421, 500});  // 400: every route declares its query keys; any other is refused
  if (operation.needs_token) statuses.insert(401);
  if (!operation.request_schema.empty()) statuses.insert({400, 413, 415});
  if (operation.offload) statuses.insert(503);
  if (operation.pattern.find("{id}") != std::string::npos) statuses.insert({400, 404});
  json responses = json::object();
  for (int status : statuses) {
    json response = {{"description", StatusDescription(status)}};
    if (status >= 400) {
      response["content"] = {{"application/json", {{"schema", Ref("Error")}}}};
    } else if (!operation.response_schema.empty()) {
      json content = {{"application/json", {{"schema", Ref(operation.response_schema)}}}};
      if (auto example = FirstExample(operation.response_schema)) content["application/json"]["example"] = *example;
      for (const std::string& media : operation.other_media)
        content[media] = {{"schema", {{"type", "string"}, {"contentMediaType", media}}}};
      response["content"] = std::move(content);
    }
    if (status == 429)
      response["headers"] = {{"Retry-After", {{"description", "seconds"}, {"schema", {{"type", "integer"}, {"minimum", 1}}}}}};
    if (status == 401)
      response["headers"] = {{"WWW-Authenticate", {{"schema", {{"type", "string"}, {"const", "Bearer"}}}}}};
    responses[std::to_string(status)] = std::move(response);
  }
  return responses;
}

std::string Tag(const std::string& pattern) {
  // "/api/runs/{id}/series" -> "runs"; "/ws/runs/{id}" -> "live".
  if (pattern.rfind("/ws/", 0) == 0 || pattern == "/foxglove") return "live";
  const std::size_t start = pattern.find('/', 1) + 1;
  std::string tag = pattern.substr(start, pattern.find('/', start) - start);
  if (tag == "compare" || tag == "golden") return "research";
  if (tag == "openapi.json" || tag == "health" || tag == "catalog") return "server";
  return tag;
}

}  // namespace

std::string OperationId(http::verb method, const std::string& pattern) {
  std::string id = Lower(std::string(ToStd(http::to_string(method))));
  std::size_t start = 1;
  bool first = true;
  while (start <= pattern.size()) {
    std::size_t slash = std::min(pattern.find('/', start), pattern.size());
    std::string segment = pattern.substr(start, slash - start);
    start = slash + 1;
    if (first && (segment == "api" || segment == "ws")) {
      first = false;
      if (segment == "ws") id += "Ws";
      continue;
    }
    first = false;
    if (segment.size() > 2 && segment.front() == '{') segment = "By" + Capitalized(segment.substr(1, segment.size() - 2));
    std::string clean;
    bool upper = true;
    for (char c : segment) {
      if (!std::isalnum(static_cast<unsigned char>(c))) {
        upper = true;
        continue;
      }
      clean += upper ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
      upper = false;
    }
    id += clean;
  }
  return id;
}

json BuildOpenApiDocument(const std::vector<OperationDeclaration>& operations, const std::string& version) {
  json paths = json::object();
  for (const OperationDeclaration& operation : operations) {
    json parameters = json::array();
    const std::string& path = operation.pattern;
    for (std::size_t open = path.find('{'); open != std::string::npos; open = path.find('{', open + 1))
      parameters.push_back(PathParameter(path.substr(open + 1, path.find('}', open) - open - 1)));
    for (const QueryParameter& parameter : operation.query) parameters.push_back(QueryParameterJson(parameter));
    json item = {{"operationId", OperationId(operation.method, path)},
                 {"summary", operation.summary},
                 {"tags", json::array({Tag(path)})},
                 {"responses", Responses(operation)}};
    if (!parameters.empty()) item["parameters"] = std::move(parameters);
    if (!operation.request_schema.empty()) {
      json media = {{"schema", Ref(operation.request_schema)}};
      if (auto example = FirstExample(operation.request_schema)) media["example"] = *example;
      item["requestBody"] = {{"required", !operation.request_optional}, {"content", {{"application/json", std::move(media)}}}};
    }
    // Reads need the token only when the server has one; mutating routes always list it (a
    // client configured with a token sends it), health never.
    if (!operation.needs_token) item["security"] = json::array();
    else if (operation.mutating) item["security"] = json::array({{{"bearerAuth", json::array()}}});
    else item["security"] = json::array({json::object(), {{"bearerAuth", json::array()}}});
    paths[path][Lower(std::string(ToStd(http::to_string(operation.method))))] = std::move(item);
  }
  return {
      {"openapi", "3.1.0"},
      {"info",
       {{"title", "wmrlab"},
        {"version", version},
        {"description",
         "Wheeled mobile robot simulations under research controllers: runs, live viewing, research campaigns, "
         "store. Authentication: when the server is started with a token (WMRLAB_TOKEN), every route needs it as "
         "`Authorization: Bearer <token>` except GET /api/health and the dashboard's static page (the WebSocket "
         "upgrade takes ?token= instead, as browsers cannot set headers there); without a token no route needs "
         "one. Non-finite numbers are the strings \"NaN\", \"Infinity\", \"-Infinity\". Errors are always "
         "{\"error\": {\"code\", \"message\", \"field\", \"hint\"}} (schema Error)."}}},
      {"servers", json::array({{{"url", "/"}, {"description", "the server that answered this document"}}})},
      {"paths", std::move(paths)},
      {"components",
       {{"schemas", OpenApiSchemas()},
        {"securitySchemes",
         {{"bearerAuth",
           {{"type", "http"}, {"scheme", "bearer"},
            {"description", "the server's token (WMRLAB_TOKEN); required only when the server has one"}}}}}}}};
}

}  // namespace wmrlab

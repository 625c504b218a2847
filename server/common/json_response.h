#pragma once
// JSON in and out of the HTTP API, made safe in one place:
// - every JSON response is dumped with invalid UTF-8 replaced (U+FFFD), never thrown on; NaN and
//   ±Inf are written as the strings "NaN", "Infinity", "-Infinity" (server/common/json_output.h);
// - errors always have the shape {"error": {"code", "message", "field", "hint"}} (field as
//   ApiError says, hint null when none; "issues" added for validation problems, each in the one
//   shape of sim/issue_json.h);
// - request bodies are parsed with a nesting-depth cap (kMaxJsonDepth), checked by a SAX pass
//   before any DOM is built: nlohmann-json 3.11.2 overflows the stack copying or dumping input
//   nested ~100 000 deep, so such input must never become a json value;
// - header values never carry CR/LF (Beast 1.74 writes them through): HeadersAreSafe() checks a
//   response before it leaves the router.

#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/common/http_types.h"
#include "sim/validation.h"

namespace wmrlab {

inline constexpr std::size_t kMaxJsonDepth = 64;

// What error.field says (docs/research-api.md, "Errors"): a JSON Pointer into the request body
// when the body is at fault ("" for the whole body, "/duration", "/overrides/~1dt"); the bare
// name of the query or path parameter ("limit", "id"); the header's name ("Host", "Origin",
// "Content-Type", "Authorization", "Upgrade"; "headers" for the header section as a whole);
// "method" or "target" for the request line; null (no field given) when the request is not at
// fault (a 500, a 503 of a missing component).
// A request the API refuses: becomes an error response with this status.
class ApiError : public std::runtime_error {
 public:
  ApiError(http::status status, std::string code, std::string message, std::optional<std::string> field = std::nullopt,
           std::string hint = {});
  http::status status() const { return status_; }
  const std::string& code() const { return code_; }
  // "" both for the whole body and for no field: has_field() tells them apart.
  const std::string& field() const { return field_; }
  bool has_field() const { return has_field_; }
  const std::string& hint() const { return hint_; }

 private:
  http::status status_;
  std::string code_, field_, hint_;
  bool has_field_;
};

// dump() with invalid UTF-8 replaced; non-finite numbers become "NaN" / "Infinity" / "-Infinity".
std::string SafeDump(const nlohmann::json& value);

// Appends [v0,v1,...] with the shortest round-trip representation of each double, "NaN" /
// "Infinity" / "-Infinity" (strings) for the non-finite ones.
void AppendJsonNumbers(std::string& out, std::span<const double> values);
// The same numbers without the brackets, comma-separated, so that one array can be written in
// pieces; `first` says whether no value was written yet (and is cleared once one is).
void AppendJsonNumberList(std::string& out, std::span<const double> values, bool& first);

// A text (a query value, a header, a name) as a JSON string for a message: at most ~80
// characters, invalid UTF-8 replaced (RenderValue of sim/validation.h).
std::string Quoted(std::string_view text);

Response JsonResponse(http::status status, const nlohmann::json& body);
// A response whose body is JSON text already produced safely (SafeDump / AppendJsonNumbers).
Response JsonTextResponse(http::status status, std::string body);
// `field`: see ApiError; nullopt writes null, "" the whole body.
Response ErrorResponse(http::status status, std::string_view code, std::string_view message,
                       std::optional<std::string_view> field = std::nullopt, std::string_view hint = {});
Response ErrorResponse(const ApiError& error);
// The error object for validation problems: {"code", "message" (every issue's, "; "-joined),
// "field" (the first issue's pointer, "" for the whole body), "hint" (`single_hint` for one
// issue, null when empty; "N problems..." for several), "issues" (IssuesJson)}. HTTP bodies and
// WebSocket error frames both use it.
nlohmann::json ValidationErrorObject(std::string_view code, const std::vector<ValidationIssue>& issues,
                                     std::string_view single_hint = {});
// 400 {"error": ValidationErrorObject(code, issues, single_hint)}.
Response ValidationErrorResponse(const std::vector<ValidationIssue>& issues, std::string_view code = "invalid",
                                 std::string_view single_hint = {});
// A scenario's validation problems: 400 with code "invalid_scenario".
Response ScenarioErrorResponse(const std::vector<ValidationIssue>& issues);

// Parses a request body as JSON: empty, malformed or deeper than max_depth input throws ApiError
// (400, code "invalid_json" or "too_deep", with the byte offset in the message).
nlohmann::json ParseJsonBody(std::string_view body, std::size_t max_depth = kMaxJsonDepth);

// Removes CR, LF and other control characters (keeps tab) from a would-be header value.
std::string SanitizeHeaderValue(std::string_view value);
// True when no header name or value of `response` holds CR, LF or NUL.
bool HeadersAreSafe(const Response& response);

}  // namespace wmrlab

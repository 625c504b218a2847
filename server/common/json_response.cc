#include "server/common/json_response.h"

#include <cmath>

#include "server/common/json_number.h"
#include "server/common/json_output.h"
#include "sim/issue_json.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// Counts nesting while nlohmann's SAX parser reads the input; stops it at the first value
// nested deeper than the cap, and keeps the parser's own message on a syntax error.
class DepthLimitedSax : public nlohmann::json_sax<json> {
 public:
  explicit DepthLimitedSax(std::size_t max_depth) : max_depth_(max_depth) {}

  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return Enter(); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return Leave(); }
  bool start_array(std::size_t) override { return Enter(); }
  bool end_array() override { return Leave(); }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& error) override {
    syntax_error_ = error.what();
    position_ = position;
    return false;
  }

  bool too_deep() const { return too_deep_; }
  const std::string& syntax_error() const { return syntax_error_; }
  std::size_t position() const { return position_; }

 private:
  bool Enter() {
    if (++depth_ > max_depth_) {
      too_deep_ = true;
      return false;
    }
    return true;
  }
  bool Leave() {
    --depth_;
    return true;
  }

  std::size_t max_depth_;
  std::size_t depth_ = 0;
  bool too_deep_ = false;
  std::string syntax_error_;
  std::size_t position_ = 0;
};

json NullIfEmpty(std::string_view text) { return text.empty() ? json(nullptr) : json(std::string(text)); }

void SetCommonHeaders(Response& response, std::string_view content_type) {
  response.set(http::field::content_type, ToBeast(content_type));
  response.set(http::field::cache_control, "no-store");
  response.set("X-Content-Type-Options", "nosniff");
}

}  // namespace

ApiError::ApiError(http::status status, std::string code, std::string message, std::optional<std::string> field,
                   std::string hint)
    : std::runtime_error(std::move(message)),
      status_(status),
      code_(std::move(code)),
      field_(field.value_or(std::string())),
      hint_(std::move(hint)),
      has_field_(field.has_value()) {}

std::string SafeDump(const json& value) { return DumpJson(value); }

void AppendJsonNumberList(std::string& out, std::span<const double> values, bool& first) {
  AppendJsonNumberText(out, values, first);
}

void AppendJsonNumbers(std::string& out, std::span<const double> values) {
  out.reserve(out.size() + values.size() * (kMaxJsonNumberChars + 1) + 2);
  out += '[';
  bool first = true;
  AppendJsonNumberList(out, values, first);
  out += ']';
}

std::string Quoted(std::string_view text) { return RenderValue(json(std::string(text))); }

Response JsonTextResponse(http::status status, std::string body) {
  Response response{status, 11};
  SetCommonHeaders(response, "application/json; charset=utf-8");
  response.body() = std::move(body);
  response.prepare_payload();
  return response;
}

Response JsonResponse(http::status status, const json& body) { return JsonTextResponse(status, SafeDump(body)); }

Response ErrorResponse(http::status status, std::string_view code, std::string_view message,
                       std::optional<std::string_view> field, std::string_view hint) {
  return JsonResponse(status, json{{"error",
                                    {{"code", std::string(code)},
                                     {"message", std::string(message)},
                                     {"field", field ? json(std::string(*field)) : json(nullptr)},
                                     {"hint", NullIfEmpty(hint)}}}});
}

Response ErrorResponse(const ApiError& error) {
  return ErrorResponse(error.status(), error.code(), error.what(),
                       error.has_field() ? std::optional<std::string_view>(error.field()) : std::nullopt, error.hint());
}

json ValidationErrorObject(std::string_view code, const std::vector<ValidationIssue>& issues,
                          std::string_view single_hint) {
  std::string message;
  for (const auto& issue : issues) message += (message.empty() ? "" : "; ") + issue.Message();
  return {{"code", std::string(code)},
          {"message", message.empty() ? std::string("invalid request") : message},
          {"field", issues.empty() ? json(nullptr) : json(issues.front().pointer)},
          {"hint", issues.size() > 1 ? json(std::to_string(issues.size()) + " problems; all are listed in issues")
                                     : NullIfEmpty(single_hint)},
          {"issues", IssuesJson(issues)}};
}

Response ValidationErrorResponse(const std::vector<ValidationIssue>& issues, std::string_view code,
                                 std::string_view single_hint) {
  return JsonResponse(http::status::bad_request, json{{"error", ValidationErrorObject(code, issues, single_hint)}});
}

Response ScenarioErrorResponse(const std::vector<ValidationIssue>& issues) {
  return ValidationErrorResponse(issues, "invalid_scenario", "GET /api/catalog lists every parameter with its range");
}

json ParseJsonBody(std::string_view body, std::size_t max_depth) {
  if (body.empty())
    throw ApiError(http::status::bad_request, "invalid_json", "the request body is empty", "",
                   "send a JSON document with Content-Type: application/json");
  DepthLimitedSax sax(max_depth);
  const bool ok = json::sax_parse(body.begin(), body.end(), &sax);
  if (sax.too_deep())
    throw ApiError(http::status::bad_request, "too_deep",
                   "the request body nests deeper than " + std::to_string(max_depth) + " levels", "",
                   "flatten the document");
  if (!ok) {
    const std::string detail = sax.syntax_error().empty() ? std::string("malformed JSON") : sax.syntax_error();
    throw ApiError(http::status::bad_request, "invalid_json",
                   "the request body is not valid JSON (at byte " + std::to_string(sax.position()) + "): " + detail, "");
  }
  // Depth is bounded now, so building the DOM (and later copying or dumping it) is safe.
  return json::parse(body.begin(), body.end());
}

std::string SanitizeHeaderValue(std::string_view value) {
  std::string clean;
  clean.reserve(value.size());
  for (char c : value) {
    const auto byte = static_cast<unsigned char>(c);
    if ((byte < 0x20 && c != '\t') || byte == 0x7F) continue;
    clean += c;
  }
  return clean;
}

bool HeadersAreSafe(const Response& response) {
  auto unsafe = [](std::string_view text) { return text.find_first_of(std::string_view("\r\n\0", 3)) != text.npos; };
  for (const auto& field : response) {
    if (unsafe(ToStd(field.name_string())) || unsafe(ToStd(field.value()))) return false;
  }
  return !unsafe(ToStd(response.reason()));
}

}  // namespace wmrlab

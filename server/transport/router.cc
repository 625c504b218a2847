#include "server/transport/router.h"

#include <algorithm>
#include <cctype>
#include <exception>

#include "server/common/json_response.h"
#include "sim/validation.h"

namespace wmrlab {
namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decodes; '+' becomes a space when `plus_is_space` (query strings). Refuses a bad
// escape, an encoded NUL, and (for paths) an encoded '/', which would change the segmentation.
std::optional<std::string> Decode(std::string_view text, bool plus_is_space) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '%') {
      if (i + 2 >= text.size()) return std::nullopt;  // needs two hex digits after '%'
      const int hi = HexValue(text[i + 1]), lo = HexValue(text[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      const char decoded = static_cast<char>(hi * 16 + lo);
      if (decoded == '\0' || (!plus_is_space && decoded == '/')) return std::nullopt;
      out += decoded;
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out += ' ';
    } else if (c == '\0') {
      return std::nullopt;
    } else {
      out += c;
    }
  }
  return out;
}

bool StartsWith(std::string_view text, std::string_view prefix) { return text.substr(0, prefix.size()) == prefix; }

std::string_view Trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

bool IsApiPath(std::string_view path) {
  return path == "/api" || StartsWith(path, "/api/") || StartsWith(path, "/ws/");
}

// What anyone may read without the token: the health probe and the dashboard's own files
// (which hold no data; the page asks for the token).
bool IsOpenWithoutToken(http::verb method, std::string_view path) {
  if (method != http::verb::get) return false;
  return path == "/api/health" || !IsApiPath(path);
}

Response TokenRefusal(std::string_view field, std::string_view message, std::string_view hint) {
  Response response = ErrorResponse(http::status::unauthorized, "unauthorized", message, field, hint);
  response.set(http::field::www_authenticate, "Bearer");
  return response;
}

// 400 unknown_parameter for the first query key that `known` does not list ("token" aside:
// the router reads it itself).
std::optional<Response> RefuseUnknownQuery(const std::map<std::string, std::string>& query,
                                           const std::optional<std::vector<std::string>>& known) {
  if (!known) return std::nullopt;
  for (const auto& [key, value] : query) {
    if (key == "token" || std::find(known->begin(), known->end(), key) != known->end()) continue;
    std::string names;
    for (const std::string& name : *known) names += (names.empty() ? "" : ", ") + name;
    return ErrorResponse(http::status::bad_request, "unknown_parameter", "unknown query parameter " + Quoted(key), key,
                         names.empty() ? "this route takes no query parameters" : "known: " + names);
  }
  return std::nullopt;
}

// True when the Sec-WebSocket-Protocol header(s) list `subprotocol` among their comma-separated
// names.
bool OffersSubprotocol(const Request& request, std::string_view subprotocol) {
  const auto [first, last] = request.equal_range(http::field::sec_websocket_protocol);
  for (auto field = first; field != last; ++field) {
    std::string_view rest = ToStd(field->value());
    while (!rest.empty()) {
      const std::size_t comma = rest.find(',');
      if (Trim(rest.substr(0, comma)) == subprotocol) return true;
      rest = comma == rest.npos ? std::string_view() : rest.substr(comma + 1);
    }
  }
  return false;
}

Response FinishResponse(Response response, bool head) {
  if (!HeadersAreSafe(response))
    response = ErrorResponse(http::status::internal_server_error, "internal", "a response header was unsafe");
  if (head) {
    // HEAD: the same headers, announcing the length of the body it does not send.
    const std::size_t length = response.body().size();
    response.body().clear();
    response.content_length(length);
  }
  return response;
}

}  // namespace

const std::string& RouteRequest::Param(const std::string& name) const {
  static const std::string kEmpty;
  auto it = path_params.find(name);
  return it == path_params.end() ? kEmpty : it->second;
}

std::optional<std::string> RouteRequest::Query(const std::string& name) const {
  auto it = query.find(name);
  if (it == query.end()) return std::nullopt;
  return it->second;
}

std::optional<ParsedTarget> ParseTarget(std::string_view target) {
  if (target.empty() || target.front() != '/') return std::nullopt;
  const std::size_t question = target.find('?');
  const std::string_view raw_path = target.substr(0, question);
  auto path = Decode(raw_path, /*plus_is_space=*/false);
  if (!path) return std::nullopt;
  ParsedTarget parsed{std::move(*path), {}};
  if (question == target.npos) return parsed;
  std::string_view rest = target.substr(question + 1);
  const std::size_t hash = rest.find('#');
  rest = rest.substr(0, hash);
  while (!rest.empty()) {
    const std::size_t amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    rest = amp == rest.npos ? std::string_view() : rest.substr(amp + 1);
    if (pair.empty()) continue;
    const std::size_t equals = pair.find('=');
    auto key = Decode(pair.substr(0, equals), true);
    auto value = Decode(equals == pair.npos ? std::string_view() : pair.substr(equals + 1), true);
    if (!key || !value) return std::nullopt;
    parsed.query.emplace(std::move(*key), std::move(*value));  // first one wins
  }
  return parsed;
}

std::optional<std::map<std::string, std::string>> MatchPattern(std::string_view pattern, std::string_view path) {
  std::map<std::string, std::string> params;
  std::size_t p = 0, s = 0;
  while (true) {
    const bool pattern_done = p >= pattern.size(), path_done = s >= path.size();
    if (pattern_done || path_done) {
      if (pattern_done && path_done) return params;
      return std::nullopt;
    }
    if (pattern[p] != '/' || path[s] != '/') return std::nullopt;
    ++p;
    ++s;
    const std::size_t p_end = std::min(pattern.find('/', p), pattern.size());
    const std::size_t s_end = std::min(path.find('/', s), path.size());
    const std::string_view expected = pattern.substr(p, p_end - p);
    const std::string_view segment = path.substr(s, s_end - s);
    if (expected.size() >= 2 && expected.front() == '{' && expected.back() == '}') {
      if (segment.empty()) return std::nullopt;
      params.emplace(std::string(expected.substr(1, expected.size() - 2)), std::string(segment));
    } else if (expected != segment) {
      return std::nullopt;
    }
    p = p_end;
    s = s_end;
  }
}

bool TokenMatches(std::string_view presented, std::string_view expected) {
  if (expected.empty()) return false;
  // Every byte of the presented token is compared (with the expected one, repeated), and the
  // lengths are folded in: the time depends on the presented length only.
  std::size_t difference = presented.size() ^ expected.size();
  for (std::size_t i = 0; i < presented.size(); ++i)
    difference |= static_cast<unsigned char>(presented[i]) ^ static_cast<unsigned char>(expected[i % expected.size()]);
  return difference == 0;
}

bool IsJsonContentType(std::string_view content_type) {
  const std::string_view media_type = Trim(content_type.substr(0, content_type.find(';')));
  constexpr std::string_view kJson = "application/json";
  if (media_type.size() != kJson.size()) return false;
  for (std::size_t i = 0; i < kJson.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(media_type[i])) != kJson[i]) return false;
  return true;
}

Router::Router(std::vector<Route> routes, std::vector<WebSocketRoute> websocket_routes, RouterOptions options)
    : routes_(std::move(routes)),
      websocket_routes_(std::move(websocket_routes)),
      options_(std::move(options)),
      hosts_(options_.allowed_hosts),
      origins_(options_.allowed_origins) {}

void Router::Bind(std::string_view address, unsigned short port) const {
  std::lock_guard<std::mutex> lock(hosts_mutex_);
  hosts_.Bind(address, port);
}

std::optional<Response> Router::CheckHostAndOrigin(const Request& request, bool listed_origins) const {
  std::lock_guard<std::mutex> lock(hosts_mutex_);
  auto host = request.find(http::field::host);
  if (host == request.end() || !hosts_.AllowsHost(ToStd(host->value()))) {
    const std::string what =
        host == request.end() ? "the request has no Host header" : "Host " + Quoted(ToStd(host->value())) + " is not a name";
    return ErrorResponse(http::status::misdirected_request, "misdirected_host",
                         what + " this server answers to (allowed: " + hosts_.Describe() + ")", "Host",
                         "to reach this server under another name, start it with --allowed-host NAME (or "
                         "WMRLAB_ALLOWED_HOSTS=NAME,...)");
  }
  auto origin = request.find(http::field::origin);
  if (origin != request.end() && !hosts_.AllowsOrigin(ToStd(origin->value())) &&
      !(listed_origins && origins_.Allows(ToStd(origin->value()))))
    return ErrorResponse(http::status::forbidden, "cross_origin",
                         "Origin " + Quoted(ToStd(origin->value())) +
                             " is not this server's own: requests from other web pages are refused (allowed: http:// + " +
                             hosts_.Describe() + ")",
                         "Origin",
                         "open the dashboard from one of the allowed addresses (a hosted viewer's WebSocket to "
                         "/foxglove needs wmrlab serve --allow-origin ORIGIN)");
  return std::nullopt;
}

bool Router::HasBearerToken(const Request& request) const {
  auto authorization = request.find(http::field::authorization);
  if (authorization == request.end()) return false;
  const std::string_view value = ToStd(authorization->value());
  constexpr std::string_view kBearer = "Bearer ";
  return StartsWith(value, kBearer) && TokenMatches(value.substr(kBearer.size()), options_.token);
}

Response Router::Handle(const Request& request) const {
  const bool head = request.method() == http::verb::head;
  try {
    return FinishResponse(Dispatch(request), head);
  } catch (const std::exception& e) {
    return FinishResponse(ErrorResponse(http::status::internal_server_error, "internal", e.what()), head);
  }
}

Response Router::Dispatch(const Request& request) const {
  if (auto refusal = CheckHostAndOrigin(request)) return std::move(*refusal);
  auto target = ParseTarget(ToStd(request.target()));
  if (!target)
    return ErrorResponse(http::status::bad_request, "bad_target", "the request target is not a valid path", "target",
                         "use an absolute path with valid percent-escapes (no encoded '/' or NUL)");
  const http::verb method = request.method() == http::verb::head ? http::verb::get : request.method();

  if (!options_.token.empty() && !IsOpenWithoutToken(method, target->path)) {
    if (target->query.count("token"))
      return TokenRefusal("token", "?token= is accepted only on the WebSocket upgrade: in a REST URL it ends up in logs "
                                   "and Referer headers",
                          "send Authorization: Bearer <token> instead");
    if (!HasBearerToken(request))
      return TokenRefusal("Authorization", "this server requires a token on every route but /api/health",
                          "send Authorization: Bearer <token>");
  }

  std::vector<std::string> allowed;
  for (const Route& route : routes_) {
    auto params = MatchPattern(route.pattern, target->path);
    if (!params) continue;
    if (route.method != method) {
      allowed.emplace_back(ToStd(http::to_string(route.method)));
      continue;
    }
    if (!request.body().empty() || request.chunked()) {
      auto content_type = request.find(http::field::content_type);
      if (content_type == request.end() || !IsJsonContentType(ToStd(content_type->value())))
        return ErrorResponse(http::status::unsupported_media_type, "unsupported_media_type",
                             content_type == request.end()
                                 ? "a request body must be JSON, and this one has no Content-Type"
                                 : "a request body must be JSON, and this one's Content-Type is " +
                                       Quoted(ToStd(content_type->value())),
                             "Content-Type", "send Content-Type: application/json");
    }
    if (auto refusal = RefuseUnknownQuery(target->query, route.known_query)) return std::move(*refusal);
    RouteRequest route_request{request, target->path, std::move(*params), target->query};
    try {
      return route.handler(route_request);
    } catch (const ApiError& e) {
      return ErrorResponse(e);
    } catch (const ValidationError& e) {
      return ValidationErrorResponse(e.issues());
    } catch (const std::exception& e) {
      return ErrorResponse(http::status::internal_server_error, "internal", e.what());
    }
  }
  if (!allowed.empty()) {
    std::string allow;
    for (const auto& name : allowed) allow += (allow.empty() ? "" : ", ") + name;
    if (std::find(allowed.begin(), allowed.end(), "GET") != allowed.end()) allow += ", HEAD";
    Response response = ErrorResponse(http::status::method_not_allowed, "method_not_allowed",
                                      "this path does not accept " + std::string(ToStd(request.method_string())),
                                      "method", "allowed: " + allow);
    response.set(http::field::allow, allow);  // method names from our own table
    return response;
  }
  {  // a plain GET of a WebSocket endpoint (/ws/runs/{id}, /foxglove)
    for (const auto& route : websocket_routes_)
      if (MatchPattern(route.pattern, target->path))
        return ErrorResponse(http::status::upgrade_required, "upgrade_required",
                             "this path is a WebSocket endpoint", "Upgrade", "connect with a WebSocket client");
  }
  if (IsApiPath(target->path))
    return ErrorResponse(http::status::not_found, "not_found", "no route for " + target->path, "target");
  if (method == http::verb::get && options_.static_files) return options_.static_files->Serve(target->path);
  return ErrorResponse(http::status::not_found, "not_found", "no route for " + target->path, "target");
}

bool Router::Offloads(const Request& request) const {
  auto target = ParseTarget(ToStd(request.target()));
  if (!target) return false;
  const http::verb method = request.method() == http::verb::head ? http::verb::get : request.method();
  for (const Route& route : routes_)
    if (route.method == method && MatchPattern(route.pattern, target->path)) return route.offload;
  return false;
}

Router::UpgradeDecision Router::Upgrade(const Request& request) const {
  UpgradeDecision decision;
  // Whether the target is a route that takes the operator's listed foreign origins (only the
  // Origin check depends on it; the target itself is judged below, after Host and Origin).
  bool listed_origins = false;
  if (!origins_.empty())
    if (auto target = ParseTarget(ToStd(request.target())))
      for (const WebSocketRoute& route : websocket_routes_)
        if (route.listed_origins && MatchPattern(route.pattern, target->path)) listed_origins = true;
  if (auto refusal = CheckHostAndOrigin(request, listed_origins)) {
    decision.refusal = FinishResponse(std::move(*refusal), false);
    return decision;
  }
  auto target = ParseTarget(ToStd(request.target()));
  if (!target) {
    decision.refusal = ErrorResponse(http::status::bad_request, "bad_target", "the request target is not a valid path",
                                     "target");
    return decision;
  }
  for (const WebSocketRoute& route : websocket_routes_) {
    auto params = MatchPattern(route.pattern, target->path);
    if (!params) continue;
    // Browsers cannot set headers on a WebSocket handshake: here (only) ?token= is accepted.
    auto query_token = target->query.find("token");
    const bool has_token = options_.token.empty() || HasBearerToken(request) ||
                           (query_token != target->query.end() && TokenMatches(query_token->second, options_.token));
    if (!has_token) {
      decision.refusal = TokenRefusal("Authorization", "this server requires a token",
                                      "pass ?token=<token> or Authorization: Bearer <token>");
    } else if (!route.subprotocol.empty() && !OffersSubprotocol(request, route.subprotocol)) {
      decision.refusal = ErrorResponse(http::status::bad_request, "missing_subprotocol",
                                       "this endpoint speaks only the WebSocket subprotocol " + Quoted(route.subprotocol) +
                                           ", and the upgrade does not offer it",
                                       "Sec-WebSocket-Protocol", "send Sec-WebSocket-Protocol: " + route.subprotocol);
    } else if (auto refusal = RefuseUnknownQuery(target->query, route.known_query)) {
      decision.refusal = std::move(*refusal);
    } else {
      RouteRequest route_request{request, target->path, *params, target->query};
      try {
        if (route.accept) decision.refusal = route.accept(route_request);
      } catch (const ApiError& e) {
        decision.refusal = ErrorResponse(e);
      } catch (const std::exception& e) {
        decision.refusal = ErrorResponse(http::status::internal_server_error, "internal", e.what());
      }
      if (!decision.refusal) {
        decision.route = &route;
        decision.path_params = std::move(*params);
        // The query reaches the session too, each key prefixed with '?' so that it cannot
        // shadow a path parameter.
        for (const auto& [key, value] : target->query) decision.path_params.emplace("?" + key, value);
      }
    }
    if (decision.refusal) decision.refusal = FinishResponse(std::move(*decision.refusal), false);
    return decision;
  }
  decision.refusal = ErrorResponse(http::status::not_found, "not_found", "no WebSocket endpoint at " + target->path, "target");
  return decision;
}

}  // namespace wmrlab

#pragma once
// One explicit route table. A route is a method, a path pattern ("/api/runs/{id}/series": a
// {name} segment captures one path segment) and a handler: a plain function from the parsed
// request to a response, testable without sockets. The router owns what every route shares:
// target parsing (percent-decoding, query string), 404/405 with JSON bodies, the token on
// mutating routes and WebSocket upgrades, a same-origin check for browsers, static files for
// every GET outside /api/ and /ws/, exceptions turned into error responses, and a last check
// that no header carries CR/LF.

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/http_types.h"
#include "server/static_files.h"

namespace wmrlab {

// The parsed parts of a request that handlers read.
struct RouteRequest {
  const Request& http;
  std::string path;                                // percent-decoded
  std::map<std::string, std::string> path_params;  // from {name} segments, decoded
  std::map<std::string, std::string> query;        // decoded; a repeated key keeps its first value

  const std::string& Param(const std::string& name) const;
  std::optional<std::string> Query(const std::string& name) const;
};

using RouteHandler = std::function<Response(const RouteRequest&)>;

struct Route {
  http::verb method;
  std::string pattern;
  RouteHandler handler;
  // Changes state (POST/PUT/PATCH/DELETE): needs the token when one is set.
  bool mutating = false;
  // Heavy (reads many samples, builds a scenario...): the HTTP session runs it on its request
  // pool (server/request_pool.h) instead of an I/O thread.
  bool offload = false;
};

class WebSocketSession;

// A WebSocket endpoint. `accept` runs before the upgrade and may refuse it with a response
// (e.g. 404 for an unknown run); the callbacks run on the session's strand.
struct WebSocketRoute {
  std::string pattern;
  std::function<std::optional<Response>(const RouteRequest&)> accept;
  std::function<void(const std::shared_ptr<WebSocketSession>&)> on_open;
  std::function<void(const std::shared_ptr<WebSocketSession>&, std::string_view text)> on_message;
  std::function<void(const std::shared_ptr<WebSocketSession>&)> on_close;
};

struct RouterOptions {
  std::string token;  // empty: no token required
  std::shared_ptr<const StaticFiles> static_files;  // null: no static files
};

class Router {
 public:
  Router(std::vector<Route> routes, std::vector<WebSocketRoute> websocket_routes, RouterOptions options);

  // Answers a plain HTTP request. Never throws; the response is complete (payload prepared)
  // except for version and keep-alive, which the session sets.
  Response Handle(const Request& request) const;

  struct UpgradeDecision {
    const WebSocketRoute* route = nullptr;           // set when accepted
    std::map<std::string, std::string> path_params;  // of the accepted route, plus "?key" per query key
    std::optional<Response> refusal;                 // set when refused
  };
  // Decides a WebSocket upgrade request: route, token, origin and the route's own check.
  UpgradeDecision Upgrade(const Request& request) const;

  // True when the request goes to a route marked `offload` (method and path match; nothing
  // else is checked here, Handle still does every check).
  bool Offloads(const Request& request) const;

  const std::vector<Route>& routes() const { return routes_; }
  const std::vector<WebSocketRoute>& websocket_routes() const { return websocket_routes_; }

 private:
  Response Dispatch(const Request& request) const;
  bool HasToken(const Request& request, const std::map<std::string, std::string>& query) const;

  std::vector<Route> routes_;
  std::vector<WebSocketRoute> websocket_routes_;
  RouterOptions options_;
};

// Splits "/a/b?x=1&y=%20" into the decoded path and query; nullopt when the target is not an
// origin-form path or holds a bad or NUL percent-escape.
struct ParsedTarget {
  std::string path;
  std::map<std::string, std::string> query;
};
std::optional<ParsedTarget> ParseTarget(std::string_view target);

// Matches a decoded path against a pattern; returns the captured {name} segments.
std::optional<std::map<std::string, std::string>> MatchPattern(std::string_view pattern, std::string_view path);

// Same-origin check for browser requests: true when the request has no Origin header, or its
// Origin's host[:port] equals the Host header.
bool IsSameOrigin(const Request& request);

}  // namespace wmrlab

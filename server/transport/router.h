#pragma once
// One explicit route table. A route is a method, a path pattern ("/api/runs/{id}/series": a
// {name} segment captures one path segment) and a handler: a plain function from the parsed
// request to a response, testable without sockets. The router owns what every route shares:
// target parsing (percent-decoding, query string), 404/405 with JSON bodies, static files for
// every GET outside /api/ and /ws/, exceptions turned into error responses, a last check that no
// header carries CR/LF, and the checks that keep foreign web pages and strangers out, in this
// order, on every request (routes, static files and WebSocket upgrades alike), and last, for a
// route that declares its query keys, 400 unknown_parameter for any other key (a typo such as
// ?limt=5 is reported, not silently ignored; "token" is always allowed):
//   421 misdirected_host  the Host header is not one this server answers to (server/transport/host_allowlist.h:
//                         DNS rebinding);
//   403 cross_origin      an Origin header that is not http://<an allowed host> (nor, on the upgrade
//                         of a route with listed_origins, one of RouterOptions::allowed_origins);
//   401 unauthorized      a token is set and the request does not carry it: every route but
//                         GET /api/health and the static page. REST takes it only as
//                         `Authorization: Bearer`; ?token= only on the WebSocket upgrade (browsers
//                         cannot set headers there; in a REST URL it would end up in logs and
//                         Referer headers). Compared in constant time;
//   415 unsupported_media_type  a request with a body whose Content-Type is not application/json
//                         (a foreign page's form or text/plain "simple request" is never one).

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/common/http_types.h"
#include "server/transport/host_allowlist.h"
#include "server/transport/static_files.h"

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
  // pool (server/transport/request_pool.h) instead of an I/O thread.
  bool offload = false;
  // The query keys the route reads; any other is refused before the handler runs. nullopt:
  // any key passes.
  std::optional<std::vector<std::string>> known_query = std::nullopt;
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
  // The server is stopping: the route may queue last frames (a run viewer's final status); the
  // session then closes with "going away" once they are written (or the stop grace runs out).
  std::function<void(const std::shared_ptr<WebSocketSession>&)> on_server_stop;
  // A connection on which no message has been sent or received for this long is closed; pings
  // at half of it detect a dead peer. 0: Beast's suggested server timeouts only.
  std::chrono::seconds idle_timeout{0};
  // As Route::known_query, checked before `accept`.
  std::optional<std::vector<std::string>> known_query = std::nullopt;
  // Non-empty: the upgrade must offer this subprotocol in Sec-WebSocket-Protocol (400
  // missing_subprotocol otherwise, after the token, before `accept`), and the answer names it.
  std::string subprotocol = {};
  // Binary messages (null: ignored). Last, so that positional initialisers keep their meaning.
  std::function<void(const std::shared_ptr<WebSocketSession>&, std::string_view bytes)> on_binary_message = nullptr;
  // The upgrade also takes the foreign origins of RouterOptions::allowed_origins (a hosted viewer
  // the operator lets in, --allow-origin); other routes never do.
  bool listed_origins = false;
};

struct RouterOptions {
  std::string token;  // empty: no token required
  std::shared_ptr<const StaticFiles> static_files;  // null: no static files
  // Host names (with or without :port) allowed beside the loopback ones; see HostAllowlist.
  std::vector<std::string> allowed_hosts;
  // Foreign origins ("https://app.foxglove.dev") taken on the upgrades of routes with
  // listed_origins; see OriginAllowlist. Throws std::invalid_argument from the Router's
  // constructor for one that is not an origin.
  std::vector<std::string> allowed_origins;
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
  // Decides a WebSocket upgrade request: route, host, origin, token and the route's own check.
  UpgradeDecision Upgrade(const Request& request) const;

  // Tells the router the address and port the server bound (HttpServer::Start, before it
  // accepts), so that Host and Origin are compared with that port. Thread-safe.
  void Bind(std::string_view address, unsigned short port) const;
  // True when the request goes to a route marked `offload` (method and path match; nothing
  // else is checked here, Handle still does every check).
  bool Offloads(const Request& request) const;

  const std::vector<Route>& routes() const { return routes_; }
  const std::vector<WebSocketRoute>& websocket_routes() const { return websocket_routes_; }

 private:
  Response Dispatch(const Request& request) const;
  // The 421 / 403 refusal for a request whose Host or Origin is not allowed.
  // `listed_origins`: the upgrade of a route that takes RouterOptions::allowed_origins too.
  std::optional<Response> CheckHostAndOrigin(const Request& request, bool listed_origins = false) const;
  bool HasBearerToken(const Request& request) const;

  std::vector<Route> routes_;
  std::vector<WebSocketRoute> websocket_routes_;
  RouterOptions options_;
  mutable std::mutex hosts_mutex_;  // Bind() may run while requests are answered
  mutable HostAllowlist hosts_;
  OriginAllowlist origins_;  // never changes after construction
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

// Compares a presented token with the expected one in time that depends only on the presented
// token's length (neither the content nor the expected length leaks). False when `expected` is
// empty.
bool TokenMatches(std::string_view presented, std::string_view expected);

// True when a Content-Type value is application/json, parameters (; charset=utf-8) allowed.
bool IsJsonContentType(std::string_view content_type);

}  // namespace wmrlab

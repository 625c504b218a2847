// Over 500 lines: each refusal of a stranger over real sockets, one test per rule, on one fixture.
// Who may talk to the server, over loopback with the real API: Host allowlist (DNS rebinding),
// Origin, Content-Type on bodies, the token on reads; the viewer cap, the idle viewer timeout,
// the final status frame when the server stops; and, as pure functions, the host parser, the
// token comparison and the viewer rate schedule.

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/live/broadcaster.h"
#include "server/transport/host_allowlist.h"
#include "server/transport/http_server.h"
#include "server/live/publish_schedule.h"
#include "server/transport/router.h"
#include "server/live/run_manager.h"
#include "server/cli/serve_command.h"
#include "server/transport/static_files.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "tests/server/transport/loopback_clients.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/server_fixture.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;
using ::testing::HasSubstr;
using Headers = std::map<std::string, std::string>;
using Clock = std::chrono::steady_clock;

// One request with exactly the headers given (a Host among them, or none).
http::response<http::string_body> SendRaw(unsigned short port, http::verb method, const std::string& target,
                                          const Headers& headers, const std::string& body = {}) {
  net::io_context context;
  beast::tcp_stream stream(context);
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  Request request{method, target, 11};
  for (const auto& [name, value] : headers) request.set(name, value);
  if (!body.empty()) {
    request.body() = body;
    request.prepare_payload();
  }
  http::write(stream, request);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(64u << 20);
  http::read(stream, buffer, parser);
  return parser.release();
}

// A WebSocket handshake with the headers given; returns the server's HTTP answer (101 when
// upgraded) and, when upgraded, leaves the stream open in `ws`.
struct Handshake {
  int status = 0;
  std::string body;
};
Handshake TryUpgrade(websocket::stream<beast::tcp_stream>& ws, unsigned short port, const std::string& host,
                     const std::string& target, const Headers& headers = {}) {
  beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(10));
  beast::get_lowest_layer(ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::get_lowest_layer(ws).expires_never();
  ws.set_option(websocket::stream_base::timeout{std::chrono::seconds(10), std::chrono::seconds(30), false});
  ws.set_option(websocket::stream_base::decorator([headers](websocket::request_type& request) {
    for (const auto& [name, value] : headers) request.set(name, value);
  }));
  websocket::response_type response;
  beast::error_code ec;
  ws.handshake(response, host, target, ec);
  return {static_cast<int>(response.result_int()), response.body()};
}
// The same handshake as a plain request, to read a refusal's status and body (Beast's client
// handshake does not hand them back).
Handshake TryUpgrade(unsigned short port, const std::string& host, const std::string& target,
                     const Headers& headers = {}) {
  Headers upgrade = headers;
  upgrade["Host"] = host;
  upgrade["Connection"] = "Upgrade";
  upgrade["Upgrade"] = "websocket";
  upgrade["Sec-WebSocket-Key"] = "dGhlIHNhbXBsZSBub25jZQ==";
  upgrade["Sec-WebSocket-Version"] = "13";
  net::io_context context;
  beast::tcp_stream stream(context);
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  Request request{http::verb::get, target, 11};
  for (const auto& [name, value] : upgrade) request.set(name, value);
  http::write(stream, request);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  http::read_header(stream, buffer, parser);
  if (parser.get().result_int() != 101) http::read(stream, buffer, parser);
  return {static_cast<int>(parser.get().result_int()), parser.get().body()};
}

json ErrorOf(const std::string& body) {
  const json parsed = json::parse(body, nullptr, false);
  return parsed.is_object() && parsed.contains("error") ? parsed["error"] : json();
}

std::string LongRun(double duration = 60) {
  return json{{"preset", "kanayama-circle"}, {"overrides", {{"/realtime_factor", 1}, {"/duration", duration}}}}.dump();
}

struct TransportConfig {
  std::string token;
  std::vector<std::string> allowed_hosts;
  std::size_t max_viewers_per_run = 16;
  std::chrono::seconds viewer_idle_timeout{300};
  int workers = 2;
};

class TransportTest : public ::testing::Test {
 protected:
  void Start(const TransportConfig& config = TransportConfig()) {
    testing::TestServerOptions options;
    options.runs = RunManagerOptions{config.workers};
    options.static_files = true;
    options.router.token = config.token;
    options.router.allowed_hosts = config.allowed_hosts;
    options.http.token = config.token;
    options.http.stop_grace = std::chrono::milliseconds(5000);
    options.max_viewers_per_run = config.max_viewers_per_run;
    options.viewer_idle_timeout = config.viewer_idle_timeout;
    server_.Start(std::move(options));
    token_ = config.token;
  }
  unsigned short port() const { return server_.port(); }
  std::string Self() const { return "127.0.0.1:" + std::to_string(port()); }
  Headers Good() const {
    Headers headers{{"Host", Self()}};
    if (!token_.empty()) headers["Authorization"] = "Bearer " + token_;
    return headers;
  }
  Headers Json(Headers headers) const {
    headers["Content-Type"] = "application/json";
    return headers;
  }

  std::int64_t StartRun(const std::string& body) {
    auto response = SendRaw(port(), http::verb::post, "/api/runs", Json(Good()), body);
    EXPECT_EQ(response.result_int(), 201) << response.body();
    return json::parse(response.body()).value("id", std::int64_t{0});
  }
  void StopRun(std::int64_t id) {
    SendRaw(port(), http::verb::post, "/api/runs/" + std::to_string(id) + "/stop", Good());
  }

  testing::TestServer server_;
  std::string token_;
};

// ---- defect 4: DNS rebinding ----

TEST_F(TransportTest, ForeignHostGets421OnEveryRouteFileAndUpgrade) {
  Start();
  const std::int64_t id = StartRun(LongRun());
  const std::string run = "/api/runs/" + std::to_string(id);
  const std::string evil = "evil.example:" + std::to_string(port());
  const Headers rebinding{{"Host", evil}, {"Origin", "http://" + evil}, {"Content-Type", "application/json"}};
  struct Probe {
    http::verb method;
    std::string target, body;
  };
  const std::vector<Probe> probes = {
      {http::verb::post, "/api/runs", LongRun(1)},
      {http::verb::delete_, run, ""},
      {http::verb::patch, run + "/params", R"({"params": {"k1": 2}})"},
      {http::verb::post, "/api/batches", R"({"base": {"preset": "kanayama-circle"}, "sweep": {"/duration": [1, 2]}})"},
      {http::verb::post, run + "/stop", ""},
      {http::verb::get, "/api/health", ""},
      {http::verb::get, "/api/runs", ""},
      {http::verb::get, "/api/catalog", ""},
      {http::verb::get, run, ""},
      {http::verb::get, run + "/series", ""},
      {http::verb::get, run + "/events", ""},
      {http::verb::get, run + "/export", ""},
      {http::verb::get, "/api/presets", ""},
      {http::verb::get, "/api/compare?ids=" + std::to_string(id), ""},
      {http::verb::get, "/", ""},
      {http::verb::get, "/app.js", ""},
  };
  int refused = 0;
  for (const Probe& probe : probes) {
    auto response = SendRaw(port(), probe.method, probe.target, rebinding, probe.body);
    EXPECT_EQ(response.result_int(), 421) << probe.target << ": " << response.body();
    const json error = ErrorOf(response.body());
    EXPECT_EQ(error.value("code", ""), "misdirected_host") << probe.target;
    EXPECT_EQ(error.value("field", ""), "Host") << probe.target;
    EXPECT_THAT(error.value("hint", ""), HasSubstr("--allowed-host")) << probe.target;
    refused += response.result_int() == 421;
  }
  const Handshake upgrade = TryUpgrade(port(), evil, "/ws/runs/" + std::to_string(id), {{"Origin", "http://" + evil}});
  EXPECT_EQ(upgrade.status, 421) << upgrade.body;
  refused += upgrade.status == 421;
  // No Host at all is no better.
  EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/health", {}).result_int(), 421);
  std::printf("[figure] rebinding probes refused with 421: %d of %zu\n", refused, probes.size() + 1);
  // The run is untouched: still there, still live.
  auto still = SendRaw(port(), http::verb::get, run, Good());
  EXPECT_EQ(still.result_int(), 200);
  EXPECT_EQ(json::parse(still.body())["status"], "running");
  StopRun(id);
}

TEST_F(TransportTest, LoopbackNamesAndAllowedHostsAreServedOthersNot) {
  TransportConfig config;
  config.allowed_hosts = {"lab.example", "Other.Example:8443"};
  Start(config);
  const std::string p = std::to_string(port());
  for (const std::string& host : std::vector<std::string>{"127.0.0.1:" + p, "localhost:" + p, "LOCALHOST:" + p, "[::1]:" + p,
                                 "lab.example:" + p, "other.example:8443"})
    EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/health", {{"Host", host}}).result_int(), 200) << host;
  const std::string other_port = std::to_string(port() == 65535 ? 65534 : port() + 1);
  for (const std::string& host : std::vector<std::string>{"127.0.0.1:" + other_port, "localhost", "127.0.0.1", "lab.example:" + other_port,
                                 "other.example:" + p, "evil.example:" + p, "localhost.:" + p, "user@localhost:" + p,
                                 "127.0.0.2:" + p, ""})
    EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/health", {{"Host", host}}).result_int(), 421) << host;
}

TEST_F(TransportTest, ForeignOriginGets403EvenOnReads) {
  Start();
  const std::int64_t id = StartRun(LongRun());
  const std::string p = std::to_string(port());
  const std::string other_port = std::to_string(port() == 65535 ? 65534 : port() + 1);
  for (const std::string& origin : std::vector<std::string>{"http://evil.example:" + p, "null", "https://127.0.0.1:" + p,
                                   "http://127.0.0.1:" + other_port, "http://localhost:" + other_port,
                                   "file://", "http://127.0.0.1:" + p + "/x"}) {
    Headers headers = Good();
    headers["Origin"] = origin;
    for (const std::string& target : std::vector<std::string>{"/api/runs", "/api/runs/" + std::to_string(id) + "/series", "/"}) {
      auto response = SendRaw(port(), http::verb::get, target, headers);
      EXPECT_EQ(response.result_int(), 403) << origin << " " << target << ": " << response.body();
      EXPECT_EQ(ErrorOf(response.body()).value("code", ""), "cross_origin");
      EXPECT_EQ(ErrorOf(response.body()).value("field", ""), "Origin");
    }
    EXPECT_EQ(SendRaw(port(), http::verb::post, "/api/runs", Json(headers), LongRun(1)).result_int(), 403) << origin;
    EXPECT_EQ(TryUpgrade(port(), Self(), "/ws/runs/" + std::to_string(id), {{"Origin", origin}}).status, 403) << origin;
  }
  // The dashboard's own origins, under any of the server's names.
  for (const std::string& origin : std::vector<std::string>{"http://127.0.0.1:" + p, "http://localhost:" + p, "http://[::1]:" + p}) {
    Headers headers = Good();
    headers["Origin"] = origin;
    EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/runs", headers).result_int(), 200) << origin;
  }
  StopRun(id);
}

TEST_F(TransportTest, BodyWithoutJsonContentTypeGets415) {
  Start();
  const std::string body = LongRun(0.5);
  for (const std::string& type : std::vector<std::string>{"", "text/plain", "application/x-www-form-urlencoded", "multipart/form-data",
                                 "application/jsonx", "text/json"}) {
    Headers headers = Good();
    if (!type.empty()) headers["Content-Type"] = type;
    auto response = SendRaw(port(), http::verb::post, "/api/runs", headers, body);
    EXPECT_EQ(response.result_int(), 415) << "'" << type << "': " << response.body();
    EXPECT_EQ(ErrorOf(response.body()).value("code", ""), "unsupported_media_type");
    EXPECT_EQ(ErrorOf(response.body()).value("field", ""), "Content-Type");
  }
  Headers charset = Good();
  charset["Content-Type"] = "Application/JSON; charset=utf-8";
  auto created = SendRaw(port(), http::verb::post, "/api/runs", charset, body);
  ASSERT_EQ(created.result_int(), 201) << created.body();
  const std::string run = "/api/runs/" + json::parse(created.body())["id"].dump();
  EXPECT_EQ(SendRaw(port(), http::verb::patch, run + "/params", Good(), R"({"params": {"k1": 2}})").result_int(), 415);
  // No body, no Content-Type needed.
  EXPECT_NE(SendRaw(port(), http::verb::post, run + "/stop", Good()).result_int(), 415);
}

// ---- defect 8: the token ----

TEST_F(TransportTest, WithATokenEveryRouteButHealthAndThePageNeedsTheBearerHeader) {
  TransportConfig config;
  config.token = "s3cret-token";
  Start(config);
  const std::int64_t id = StartRun(LongRun(0.2));
  const std::string run = "/api/runs/" + std::to_string(id);
  const Headers anonymous{{"Host", Self()}};
  int refused = 0;
  const std::vector<std::string> reads = {"/api/runs", run, run + "/series", run + "/series?format=csv", run + "/export",
                                          run + "/events", "/api/catalog", "/api/presets", "/api/nothing-here"};
  for (const std::string& target : reads) {
    auto response = SendRaw(port(), http::verb::get, target, anonymous);
    EXPECT_EQ(response.result_int(), 401) << target << ": " << response.body();
    EXPECT_EQ(ErrorOf(response.body()).value("code", ""), "unauthorized") << target;
    EXPECT_EQ(ErrorOf(response.body()).value("field", ""), "Authorization") << target;
    refused += response.result_int() == 401;
    // ?token= on REST is refused even when it is right: it would end up in logs and Referers.
    const char* separator = target.find('?') == std::string::npos ? "?" : "&";
    response = SendRaw(port(), http::verb::get, target + separator + "token=s3cret-token", anonymous);
    EXPECT_EQ(response.result_int(), 401) << target;
    EXPECT_EQ(ErrorOf(response.body()).value("field", ""), "token") << target;
  }
  EXPECT_EQ(SendRaw(port(), http::verb::post, "/api/runs", Json(anonymous), LongRun(1)).result_int(), 401);
  Headers wrong = Json(anonymous);
  for (const std::string& bad : std::vector<std::string>{"Bearer s3cret-tokem", "Bearer s3cret", "Bearer s3cret-token-and-more", "s3cret-token",
                                "Bearer "}) {
    wrong["Authorization"] = bad;
    EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/runs", wrong).result_int(), 401) << bad;
  }
  EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/runs", Good()).result_int(), 200);
  EXPECT_EQ(SendRaw(port(), http::verb::get, run + "/series", Good()).result_int(), 200);
  // Open: the health probe and the dashboard (opened as /?token=...; it asks with the header).
  EXPECT_EQ(SendRaw(port(), http::verb::get, "/api/health", anonymous).result_int(), 200);
  EXPECT_EQ(SendRaw(port(), http::verb::get, "/", anonymous).result_int(), 200);
  EXPECT_EQ(SendRaw(port(), http::verb::get, "/?token=s3cret-token", anonymous).result_int(), 200);
  EXPECT_EQ(SendRaw(port(), http::verb::get, "/js/api.js", anonymous).result_int(), 200);
  // The WebSocket upgrade: ?token= (browsers cannot set headers there) or the header.
  const std::string ws = "/ws/runs/" + std::to_string(id);
  EXPECT_EQ(TryUpgrade(port(), Self(), ws).status, 401);
  EXPECT_EQ(TryUpgrade(port(), Self(), ws + "?token=s3cret-tokem").status, 401);
  EXPECT_EQ(TryUpgrade(port(), Self(), ws + "?token=s3cret-token").status, 101);
  EXPECT_EQ(TryUpgrade(port(), Self(), ws, {{"Authorization", "Bearer s3cret-token"}}).status, 101);
  std::printf("[figure] token-less reads refused with 401: %d of %zu\n", refused, reads.size());
}

TEST(TokenMatchesTest, ComparesWholeTokens) {
  EXPECT_TRUE(TokenMatches("abc", "abc"));
  EXPECT_FALSE(TokenMatches("abd", "abc"));
  EXPECT_FALSE(TokenMatches("ab", "abc"));
  EXPECT_FALSE(TokenMatches("abcabc", "abc"));  // the expected token repeated is not it
  EXPECT_FALSE(TokenMatches("", "abc"));
  EXPECT_FALSE(TokenMatches("", ""));  // no token configured matches nothing
}

TEST(JsonContentTypeTest, AcceptsParametersAndCase) {
  EXPECT_TRUE(IsJsonContentType("application/json"));
  EXPECT_TRUE(IsJsonContentType("application/json; charset=utf-8"));
  EXPECT_TRUE(IsJsonContentType(" Application/Json ;charset=UTF-8"));
  EXPECT_FALSE(IsJsonContentType("application/json-patch+json"));
  EXPECT_FALSE(IsJsonContentType("text/plain"));
  EXPECT_FALSE(IsJsonContentType(""));
}

TEST(HostAllowlistTest, ParsesNamesAddressesAndPorts) {
  auto parsed = ParseHostAndPort("LocalHost:8080");
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->host, "localhost");
  EXPECT_EQ(parsed->port, 8080u);
  parsed = ParseHostAndPort("[::1]");
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->host, "[::1]");
  EXPECT_FALSE(parsed->port);
  for (const char* bad : {"", ":80", "a:0", "a:65536", "a:8o", "a b", "a/b", "u@a", "[::1", "[]:80", "[::1]x", "a:"})
    EXPECT_FALSE(ParseHostAndPort(bad)) << bad;

  HostAllowlist list({"lab.example", "fe80::1", "[fe80::2]:9000"});
  EXPECT_TRUE(list.AllowsHost("lab.example:1234"));  // unbound: the port is not compared yet
  list.Bind("10.0.0.5", 8080);
  EXPECT_TRUE(list.AllowsHost("10.0.0.5:8080"));
  EXPECT_TRUE(list.AllowsHost("lab.example:8080"));
  EXPECT_FALSE(list.AllowsHost("lab.example:1234"));
  EXPECT_TRUE(list.AllowsHost("[fe80::1]:8080"));
  EXPECT_TRUE(list.AllowsHost("[fe80::2]:9000"));
  EXPECT_FALSE(list.AllowsHost("[fe80::2]:8080"));
  EXPECT_TRUE(list.AllowsOrigin("http://localhost:8080"));
  EXPECT_FALSE(list.AllowsOrigin("https://localhost:8080"));
  EXPECT_FALSE(list.AllowsOrigin("null"));
  EXPECT_THAT(list.Describe(), HasSubstr("localhost:8080"));
  EXPECT_THAT(list.Describe(), HasSubstr("10.0.0.5:8080"));

  HostAllowlist wildcard;
  wildcard.Bind("0.0.0.0", 80);
  EXPECT_FALSE(wildcard.AllowsHost("0.0.0.0:80"));
  EXPECT_TRUE(wildcard.AllowsHost("localhost"));  // port 80 is the default one
  EXPECT_THROW(HostAllowlist({"bad name"}), std::invalid_argument);
}

// ---- defect 5 (viewers): cap and idle timeout ----

TEST_F(TransportTest, ViewersBeyondThePerRunCapGet503BeforeTheUpgrade) {
  TransportConfig config;
  config.max_viewers_per_run = 2;
  Start(config);
  const std::int64_t id = StartRun(LongRun());
  const std::string target = "/ws/runs/" + std::to_string(id);
  net::io_context context;
  std::vector<std::unique_ptr<websocket::stream<beast::tcp_stream>>> viewers;
  for (int i = 0; i < 2; ++i) {
    viewers.push_back(std::make_unique<websocket::stream<beast::tcp_stream>>(context));
    ASSERT_EQ(TryUpgrade(*viewers.back(), port(), Self(), target).status, 101);
    beast::flat_buffer buffer;
    viewers.back()->read(buffer);  // hello: joined
    EXPECT_THAT(beast::buffers_to_string(buffer.data()), HasSubstr("\"hello\""));
  }
  int refused = 0;
  for (int i = 0; i < 5; ++i) {
    const Handshake third = TryUpgrade(port(), Self(), target);
    EXPECT_EQ(third.status, 503) << third.body;
    EXPECT_EQ(ErrorOf(third.body).value("code", ""), "too_many_viewers");
    refused += third.status == 503;
  }
  std::printf("[figure] viewers beyond a cap of 2: %d of 5 refused with 503\n", refused);
  // A viewer leaving frees its seat (it leaves on the server's strand: retry a bounded number of times).
  viewers.front()->close(websocket::close_code::normal);
  int status = 0;
  for (int attempt = 0; attempt < 100 && status != 101; ++attempt) {
    status = TryUpgrade(port(), Self(), target).status;
    if (status != 101) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(status, 101);
  StopRun(id);
}

TEST_F(TransportTest, IdleViewerIsClosedButAWatchedRunIsNot) {
  // One worker and the thread kept for interactive runs: the third run stays queued, so its
  // viewer receives nothing at all.
  TransportConfig config;
  config.viewer_idle_timeout = std::chrono::seconds(1);
  config.workers = 1;
  Start(config);
  const std::int64_t running = StartRun(LongRun());
  const std::int64_t also_running = StartRun(LongRun());
  const std::int64_t queued = StartRun(LongRun());
  net::io_context context;
  websocket::stream<beast::tcp_stream> idle(context), watching(context);
  ASSERT_EQ(TryUpgrade(idle, port(), Self(), "/ws/runs/" + std::to_string(queued)).status, 101);
  ASSERT_EQ(TryUpgrade(watching, port(), Self(), "/ws/runs/" + std::to_string(running) + "?rate=10").status, 101);
  // Both clients read at once (a reading client answers the server's pings, as a browser does):
  // the idle one is closed by the server, the watching one keeps getting frames.
  beast::error_code idle_ec;
  std::thread idle_reader([&] {
    beast::flat_buffer idle_buffer;
    idle.read(idle_buffer, idle_ec);  // the client's own idle limit is 30 s; the server's is 1 s
  });
  // 30 frames at 10 Hz: well past the 1 s idle timeout.
  beast::flat_buffer buffer;
  beast::error_code ec;
  int frames = 0;
  for (; frames < 30; ++frames) {
    buffer.consume(buffer.size());
    watching.read(buffer, ec);
    if (ec) break;
  }
  idle_reader.join();
  // Ended by the server's close frame (the socket may be gone before the read reports "closed").
  EXPECT_TRUE(idle_ec);
  EXPECT_EQ(idle.reason().code, websocket::close_code::going_away);
  EXPECT_EQ(frames, 30) << ec.message();
  std::printf("[figure] idle viewer closed with code %d; watching viewer got %d frames\n",
              static_cast<int>(idle.reason().code), frames);
  StopRun(queued);
  StopRun(also_running);
  StopRun(running);
}

// ---- defect 10: the final status frame when the server stops ----

TEST_F(TransportTest, ViewersGetTheInterruptedStatusBeforeTheCloseWhenTheServerStops) {
  Start();
  const std::int64_t id = StartRun(LongRun());
  net::io_context context;
  websocket::stream<beast::tcp_stream> viewer(context);
  ASSERT_EQ(TryUpgrade(viewer, port(), Self(), "/ws/runs/" + std::to_string(id) + "?rate=20").status, 101);
  beast::flat_buffer buffer;
  viewer.read(buffer);
  ASSERT_THAT(beast::buffers_to_string(buffer.data()), HasSubstr("\"hello\""));
  server_.http().Stop();  // what SIGTERM does first
  json last;
  beast::error_code ec;
  int frames = 0;
  while (frames < 100000) {
    buffer.consume(buffer.size());
    viewer.read(buffer, ec);
    if (ec) break;
    last = json::parse(beast::buffers_to_string(buffer.data()));
    ++frames;
  }
  EXPECT_TRUE(ec);  // the close frame came (its code below); then the socket went
  EXPECT_EQ(viewer.reason().code, websocket::close_code::going_away);
  ASSERT_TRUE(last.is_object()) << "no frame between the hello and the close";
  EXPECT_EQ(last.value("type", ""), "status") << last;
  EXPECT_EQ(last.value("status", ""), "interrupted") << last;
  EXPECT_TRUE(last["end_time"].is_number()) << last;
  EXPECT_TRUE(last["metrics"].is_object()) << last;
  std::printf("[figure] last frame before close %d: %s\n", static_cast<int>(viewer.reason().code), last.dump().c_str());
}

// ---- defect 10: viewer rate drift ----

// Frames a schedule lets through when asked at each of `times`.
int CountDue(PublishSchedule& schedule, const std::vector<Clock::time_point>& times) {
  int due = 0;
  for (const auto& now : times) due += schedule.Due(now);
  return due;
}

TEST(PublishScheduleTest, DeliversTheAskedRateWhateverTheSamplePhaseAndJitter) {
  using std::chrono::microseconds;
  const Clock::time_point start{};
  const auto period = std::chrono::milliseconds(20);  // 50 Hz, over 10 s
  // Samples at 100 Hz (every 10 ms), at 50 Hz, and at 1 kHz, each with a deterministic jitter
  // of up to +-2 ms and a phase against the grid. (Samples exactly as frequent as the frames,
  // jittering around a quarter period before a slot, can lose frames: no grid avoids that.)
  for (const int sample_us : {10000, 20000, 1000}) {
    for (const int phase_us : {0, 3000, 9900, 12500}) {
      std::vector<Clock::time_point> times;
      for (int i = 0; i * sample_us < 10000000; ++i) {
        const int jitter = ((i * 7919) % 41 - 20) * 100;  // -2 .. +2 ms
        times.push_back(start + microseconds(phase_us + i * sample_us + (sample_us >= 10000 ? jitter : 0)));
      }
      PublishSchedule schedule(period, start);
      const int frames = CountDue(schedule, times);
      EXPECT_GE(frames, 499) << sample_us << " us samples, phase " << phase_us;
      EXPECT_LE(frames, 501) << sample_us << " us samples, phase " << phase_us;
    }
  }
  // Samples arriving a little late each time (as a loaded machine delivers them): the old rule,
  // next = now + period, lost a period in three here (every late sample pushed the next slot
  // past the following sample); on the grid every slot gets its frame.
  PublishSchedule schedule(period, start);
  std::vector<Clock::time_point> times;
  for (int i = 0; i < 1000; ++i) times.push_back(start + microseconds(i * 10000 + (i % 3) * 700));
  EXPECT_EQ(CountDue(schedule, times), 500);
}

TEST(PublishScheduleTest, SkipsMissedSlotsWithoutABurst) {
  const Clock::time_point start{};
  const auto period = std::chrono::milliseconds(20);
  PublishSchedule schedule(period, start);
  EXPECT_TRUE(schedule.Due(start));
  EXPECT_FALSE(schedule.Due(start + std::chrono::milliseconds(10)));
  // A stall of 1 s, then a sample every millisecond: one frame at once, then the grid again.
  int frames = 0;
  for (int ms = 1000; ms < 1100; ++ms) frames += schedule.Due(start + std::chrono::milliseconds(ms));
  // 1000 (the missed slots are not replayed), then the slots 1020, 1040, ... each taken a
  // quarter period early: 1015, 1035, 1055, 1075, 1095.
  EXPECT_EQ(frames, 6);
  // Slots stay on the original grid (multiples of 20 ms).
  EXPECT_EQ(std::chrono::duration_cast<std::chrono::milliseconds>(schedule.next() - start).count() % 20, 0);
}

TEST(BroadcasterViewersTest, CapsViewersAndSaysInterruptedWhenTheServerStops) {
  RunBroadcaster broadcaster(7);
  std::vector<std::string> sent;
  int closed = 0;
  auto handle = [&](const void* key) {
    return ViewerHandle{key, [&](Frame frame) { sent.push_back(*frame); }, [&] { ++closed; }};
  };
  int a = 0, b = 0, c = 0;
  EXPECT_TRUE(broadcaster.Join(handle(&a), 30, json{{"id", 7}}, 2));
  EXPECT_TRUE(broadcaster.Join(handle(&b), 30, json{{"id", 7}}, 2));
  EXPECT_FALSE(broadcaster.Join(handle(&c), 30, json{{"id", 7}}, 2));
  EXPECT_EQ(broadcaster.viewer_count(), 2u);
  EXPECT_TRUE(broadcaster.ServerStopping(&a));
  ASSERT_FALSE(sent.empty());
  const json status = json::parse(sent.back());
  EXPECT_EQ(status["type"], "status");
  EXPECT_EQ(status["status"], "interrupted");
  EXPECT_EQ(broadcaster.viewer_count(), 1u);
  EXPECT_FALSE(broadcaster.ServerStopping(&a));
  EXPECT_TRUE(broadcaster.Join(handle(&c), 30, json{{"id", 7}}, 2));
}

// ---- the options ----

TEST(ServeTransportOptionsTest, ParsesAllowedHostsViewerCapAndIdleTimeout) {
  ServeOptions options = ParseServeOptions(std::vector<std::string>{});
  EXPECT_TRUE(options.allowed_hosts.empty());
  EXPECT_EQ(options.max_viewers_per_run, 16u);
  EXPECT_EQ(options.viewer_idle_timeout, std::chrono::seconds(300));
  options = ParseServeOptions(std::vector<std::string>{"--allowed-host", "lab.example", "--allowed-host=b.example:81",
                                                       "--max-viewers-per-run", "3", "--viewer-idle-timeout=5"});
  EXPECT_EQ(options.allowed_hosts, (std::vector<std::string>{"lab.example", "b.example:81"}));
  EXPECT_EQ(options.max_viewers_per_run, 3u);
  EXPECT_EQ(options.viewer_idle_timeout, std::chrono::seconds(5));
  EXPECT_THROW(ParseServeOptions(std::vector<std::string>{"--allowed-host", "evil example"}), std::invalid_argument);
  EXPECT_THROW(ParseServeOptions(std::vector<std::string>{"--max-viewers-per-run", "0"}), std::invalid_argument);
  EXPECT_THROW(ParseServeOptions(std::vector<std::string>{"--viewer-idle-timeout", "-1"}), std::invalid_argument);
}

}  // namespace
}  // namespace wmrlab

// The server over loopback (127.0.0.1, port 0): real sockets, Beast clients with deadlines so
// a failure never hangs the test.

#include "server/transport/http_server.h"

#include <atomic>
#include <chrono>
#include <csignal>
#include <mutex>
#include <sstream>
#include <streambuf>
#include <string>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/cli/serve_command.h"
#include "server/common/beast.h"
#include "server/common/json_response.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/websocket_session.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/server_fixture.h"
#include "tests/server/transport/loopback_clients.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

// ---- clients ----

using HttpClient = testing::HttpTestClient;

http::response<http::string_body> Get(unsigned short port, const std::string& target) {
  return HttpClient(port).Send(http::verb::get, target);
}

class WebSocketClient {
 public:
  WebSocketClient(unsigned short port, const std::string& target) : ws_(context_) {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout{std::chrono::seconds(10), std::chrono::seconds(20), false});
    ws_.read_message_max(16u << 20);
    ws_.handshake(response_, "127.0.0.1:" + std::to_string(port), target);
  }

  std::string Read() {
    buffer_.consume(buffer_.size());
    ws_.read(buffer_);
    return beast::buffers_to_string(buffer_.data());
  }
  beast::error_code TryRead(std::string& text) {
    beast::error_code ec;
    buffer_.consume(buffer_.size());
    ws_.read(buffer_, ec);
    if (!ec) text = beast::buffers_to_string(buffer_.data());
    return ec;
  }
  void Write(const std::string& text) { ws_.write(net::buffer(text)); }
  websocket::close_reason reason() const { return ws_.reason(); }

 private:
  net::io_context context_;
  websocket::stream<beast::tcp_stream> ws_;
  websocket::response_type response_;
  beast::flat_buffer buffer_;
};

// ---- a server over a temporary store, with test WebSocket routes ----

// The last session a test route opened. Weak, as routes must hold sessions: a session must not
// outlive the server whose io_context its stream belongs to.
struct Opened {
  std::mutex mutex;
  std::weak_ptr<WebSocketSession> session;
};

class ServerTest : public ::testing::Test {
 protected:
  void StartServer(HttpServerOptions options = {}) {
    std::vector<Route> routes;
    routes.push_back({http::verb::post, "/api/echo",
                      [](const RouteRequest& request) {
                        return JsonResponse(http::status::ok, {{"echo", ParseJsonBody(request.http.body())}});
                      },
                      true});

    auto opened = opened_;
    std::vector<WebSocketRoute> websocket_routes;
    // Sends {n} numbered frames on open, echoes every message.
    websocket_routes.push_back(
        {"/ws/count/{n}",
         [](const RouteRequest& request) -> std::optional<Response> {
           if (request.Param("n").find_first_not_of("0123456789") != std::string::npos)
             return ErrorResponse(http::status::bad_request, "invalid_parameter", "n must be a count", "n");
           return std::nullopt;
         },
         [opened](const std::shared_ptr<WebSocketSession>& session) {
           const int n = std::stoi(session->path_params().at("n"));
           for (int i = 0; i < n; ++i) session->Send("frame " + std::to_string(i));
           std::lock_guard lock(opened->mutex);
           opened->session = session;
         },
         [](const std::shared_ptr<WebSocketSession>& session, std::string_view text) {
           session->Send("echo: " + std::string(text));
         },
         nullptr, nullptr, {}});
    // Floods a viewer with 64 KiB frames, then a small "last" frame.
    websocket_routes.push_back({"/ws/flood", nullptr,
                                [opened](const std::shared_ptr<WebSocketSession>& session) {
                                  auto payload = std::make_shared<const std::string>(64u << 10, 'x');
                                  for (int i = 0; i < kFloodFrames; ++i) session->Send(payload);
                                  session->Send("last");
                                  std::lock_guard lock(opened->mutex);
                                  opened->session = session;
                                },
                                nullptr, nullptr, nullptr, {}});
    testing::TestServerOptions server_options;
    server_options.runs = std::nullopt;
    server_options.websocket = false;
    server_options.version = "test-version";
    server_options.extra_routes = std::move(routes);
    server_options.extra_websocket_routes = std::move(websocket_routes);
    server_options.router.token = options.token;
    server_options.http = std::move(options);
    server_.Start(std::move(server_options));
    ASSERT_NE(server_.port(), 0);
  }

  unsigned short port() const { return server_.port(); }

  static constexpr int kFloodFrames = 2000;
  testing::TestServer server_{"server.db"};
  std::shared_ptr<Opened> opened_ = std::make_shared<Opened>();
};

json ErrorOf(const http::response<http::string_body>& response) { return json::parse(response.body())["error"]; }

TEST_F(ServerTest, HealthOverLoopbackWithKeepAlive) {
  StartServer();
  HttpClient client(port());
  for (int i = 0; i < 3; ++i) {  // one connection, three requests
    const auto response = client.Send(http::verb::get, "/api/health");
    ASSERT_EQ(response.result(), http::status::ok);
    EXPECT_THAT(std::string(ToStd(response[http::field::content_type])), HasSubstr("application/json"));
    const json body = json::parse(response.body());
    EXPECT_EQ(body["status"], "ok");
    EXPECT_EQ(body["version"], "test-version");
    EXPECT_TRUE(response.keep_alive());
  }
}

TEST_F(ServerTest, BadRequestsGet4xxJsonAndTheServerStaysUp) {
  StartServer();
  auto response = Get(port(), "/api/runs?limit=many");
  EXPECT_EQ(response.result(), http::status::bad_request);
  EXPECT_EQ(ErrorOf(response)["field"], "limit");

  response = Get(port(), "/api/runs/0");
  EXPECT_EQ(response.result(), http::status::bad_request);
  EXPECT_EQ(ErrorOf(response)["field"], "id");

  response = Get(port(), "/api/runs/41");
  EXPECT_EQ(response.result(), http::status::not_found);
  EXPECT_EQ(ErrorOf(response)["code"], "run_not_found");

  response = HttpClient(port()).Send(http::verb::post, "/api/echo", R"({"a": [1, 2,]})");
  EXPECT_EQ(response.result(), http::status::bad_request);
  EXPECT_EQ(ErrorOf(response)["code"], "invalid_json");

  // Deep nesting is refused before any DOM exists (it would crash nlohmann-json on dump).
  response = HttpClient(port()).Send(http::verb::post, "/api/echo", std::string(100000, '[') + std::string(100000, ']'));
  EXPECT_EQ(response.result(), http::status::bad_request);
  EXPECT_EQ(ErrorOf(response)["code"], "too_deep");

  response = HttpClient(port()).Send(http::verb::post, "/api/echo", std::string(R"({"s": ")") + "\xff\xfe" + "\"}");
  ASSERT_EQ(response.result(), http::status::bad_request);  // invalid UTF-8 is not JSON
  EXPECT_NO_THROW(json::parse(response.body()));

  response = HttpClient(port()).Send(http::verb::post, "/api/echo", R"({"s": "fine"})");
  ASSERT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(json::parse(response.body())["echo"]["s"], "fine");

  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

TEST_F(ServerTest, MalformedHttpGets400JsonAndClose) {
  StartServer();
  HttpClient client(port());
  client.WriteRaw("THIS IS NOT HTTP\r\n\r\n");
  const auto response = client.Read();
  EXPECT_EQ(response.result(), http::status::bad_request);
  EXPECT_EQ(ErrorOf(response)["code"], "bad_request");
  EXPECT_FALSE(response.keep_alive());
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

TEST_F(ServerTest, OversizedBodyGets413) {
  HttpServerOptions options;
  options.body_limit = 1024;
  StartServer(options);
  const auto response = HttpClient(port()).Send(http::verb::post, "/api/echo", std::string(4096, ' '));
  EXPECT_EQ(response.result(), http::status::payload_too_large);
  EXPECT_EQ(ErrorOf(response)["code"], "body_too_large");
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

// The body here is far larger than the socket buffers, so the client is still writing when the
// server answers: a server that closed at once would reset the connection and the client would
// see EPIPE or ECONNRESET instead of the 413 (it did, now and then, in CI).
TEST_F(ServerTest, OversizedBodyStillBeingSentGets413NotAReset) {
  HttpServerOptions options;
  options.body_limit = 1024;
  StartServer(options);
  for (int attempt = 0; attempt < 5; ++attempt) {
    const auto response = HttpClient(port()).Send(http::verb::post, "/api/echo", std::string(8u << 20, 'x'));
    EXPECT_EQ(response.result(), http::status::payload_too_large);
    EXPECT_EQ(ErrorOf(response)["code"], "body_too_large");
  }
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

TEST_F(ServerTest, SilentConnectionsTimeOut) {
  HttpServerOptions options;
  options.read_timeout = std::chrono::seconds(1);
  StartServer(options);
  HttpClient client(port());
  client.WriteRaw("GET /api/health HTTP/1.1\r\nHost: x\r\n");  // headers never finish
  const auto start = Clock::now();
  const beast::error_code ec = client.ReadUntilClosed(std::chrono::seconds(10));
  const double waited = std::chrono::duration<double>(Clock::now() - start).count();
  EXPECT_EQ(ec, net::error::eof) << ec.message();
  EXPECT_GT(waited, 0.5);
  EXPECT_LT(waited, 5.0);
}

TEST_F(ServerTest, TokenGuardsMutatingRoutesOverTheWire) {
  HttpServerOptions options;
  options.token = "wire-token";
  StartServer(options);
  auto response = HttpClient(port()).Send(http::verb::post, "/api/echo", "{}");
  EXPECT_EQ(response.result(), http::status::unauthorized);
  response = HttpClient(port()).Send(http::verb::post, "/api/echo", "{}", "wire-token");
  EXPECT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);  // reads stay open
  EXPECT_THROW(WebSocketClient(port(), "/ws/count/1"), boost::system::system_error);
  WebSocketClient client(port(), "/ws/count/1?token=wire-token");
  EXPECT_EQ(client.Read(), "frame 0");
}

TEST(ServerStartTest, RefusesNonLoopbackWithoutToken) {
  auto router = std::make_shared<const Router>(std::vector<Route>{}, std::vector<WebSocketRoute>{}, RouterOptions{});
  HttpServerOptions options;
  options.address = "0.0.0.0";
  options.port = 0;
  HttpServer server(options, router);
  try {
    server.Start();
    FAIL() << "listened on 0.0.0.0 without a token";
  } catch (const ServerStartError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not a loopback address"));
  }
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackAddress("127.9.9.9"));
  EXPECT_TRUE(IsLoopbackAddress("::1"));
  EXPECT_FALSE(IsLoopbackAddress("10.1.2.3"));
  EXPECT_FALSE(IsLoopbackAddress("::"));
  EXPECT_THROW(IsLoopbackAddress("localhost:80"), ServerStartError);
}

TEST(ServerStartTest, PortInUseIsReported) {
  auto router = std::make_shared<const Router>(std::vector<Route>{}, std::vector<WebSocketRoute>{}, RouterOptions{});
  HttpServerOptions options;
  options.port = 0;
  HttpServer first(options, router);
  first.Start();
  options.port = first.port();
  HttpServer second(options, router);
  EXPECT_THROW(second.Start(), ServerStartError);
  EXPECT_EQ(Get(first.port(), "/nothing").result(), http::status::not_found);
}

TEST_F(ServerTest, WebSocketUpgradeOnTheSamePort) {
  StartServer();
  WebSocketClient client(port(), "/ws/count/3");
  EXPECT_EQ(client.Read(), "frame 0");
  EXPECT_EQ(client.Read(), "frame 1");
  EXPECT_EQ(client.Read(), "frame 2");
  client.Write("hello");
  EXPECT_EQ(client.Read(), "echo: hello");
  // A plain GET to the same endpoint is told to upgrade; HTTP still works alongside.
  EXPECT_EQ(Get(port(), "/ws/count/3").result(), http::status::upgrade_required);
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

TEST_F(ServerTest, WebSocketRefusalsAreHttpResponses) {
  StartServer();
  try {
    WebSocketClient client(port(), "/ws/count/abc");
    FAIL() << "upgrade accepted";
  } catch (const boost::system::system_error& e) {
    EXPECT_EQ(e.code(), websocket::error::upgrade_declined) << e.what();
  }
  EXPECT_THROW(WebSocketClient(port(), "/ws/unknown"), boost::system::system_error);
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

TEST_F(ServerTest, SlowViewerLosesOldestFramesNotTheNewest) {
  HttpServerOptions options;
  options.websocket_queue_frames = 16;
  StartServer(options);
  WebSocketClient client(port(), "/ws/flood");
  // Do not read until the server has queued everything: socket buffers fill, the queue
  // overflows and drops.
  std::shared_ptr<WebSocketSession> session;
  for (int i = 0; i < 500 && !session; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::lock_guard lock(opened_->mutex);
    session = opened_->session.lock();
  }
  ASSERT_TRUE(session);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  int received = 0;
  std::string text;
  while (true) {
    ASSERT_FALSE(client.TryRead(text)) << "connection ended before the last frame";
    ++received;
    if (text == "last") break;
  }
  EXPECT_LT(received, kFloodFrames + 1);
  EXPECT_GT(session->frames_dropped(), 0u);
  EXPECT_EQ(session->frames_dropped() + static_cast<std::uint64_t>(received), static_cast<std::uint64_t>(kFloodFrames + 1));
  // The session is healthy after dropping: it still answers.
  client.Write("ping");  // no on_message on this route: simply ignored, the connection stays
  EXPECT_EQ(Get(port(), "/api/health").result(), http::status::ok);
}

TEST_F(ServerTest, StopClosesConnectionsGracefully) {
  HttpServerOptions options;
  options.stop_grace = std::chrono::milliseconds(5000);
  StartServer(options);
  WebSocketClient websocket_client(port(), "/ws/count/1");
  EXPECT_EQ(websocket_client.Read(), "frame 0");
  HttpClient idle(port());
  EXPECT_EQ(idle.Send(http::verb::get, "/api/health").result(), http::status::ok);  // then idle keep-alive

  std::atomic<bool> websocket_closed{false};
  std::thread reader([&] {
    std::string text;
    const beast::error_code ec = websocket_client.TryRead(text);  // answers the close frame
    websocket_closed = ec == websocket::error::closed;
  });
  const auto start = Clock::now();
  server_.http().Stop();
  server_.http().Wait();
  const double took = std::chrono::duration<double>(Clock::now() - start).count();
  reader.join();
  EXPECT_LT(took, 4.0) << "the stop waited for the grace period instead of closing";
  EXPECT_TRUE(websocket_closed);
  EXPECT_EQ(websocket_client.reason().code, websocket::close_code::going_away);
  EXPECT_EQ(idle.ReadUntilClosed(std::chrono::seconds(5)), net::error::eof);
  EXPECT_EQ(server_.http().connections(), 0u);
  // Nothing listens any more.
  net::io_context context;
  tcp::socket socket(context);
  beast::error_code ec;
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port()), ec);
  EXPECT_TRUE(ec);
  server_.Stop();
}

// ---- the serve command end to end, in-process ----

// A stream buffer several threads may write while the test reads it.
class SharedText : public std::streambuf {
 public:
  std::string text() const {
    std::lock_guard lock(mutex_);
    return text_;
  }

 protected:
  int_type overflow(int_type c) override {
    if (c != traits_type::eof()) {
      std::lock_guard lock(mutex_);
      text_ += traits_type::to_char_type(c);
    }
    return c;
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    std::lock_guard lock(mutex_);
    text_.append(s, static_cast<std::size_t>(n));
    return n;
  }

 private:
  mutable std::mutex mutex_;
  std::string text_;
};

TEST(ServeCommandTest, ParsesOptionsAndRefusesUnknownOnes) {
  const std::vector<std::string> args = {"--db", "x.db", "--port=0", "--address", "::1", "--threads", "3"};
  const ServeOptions options = ParseServeOptions(args);
  EXPECT_EQ(options.database, "x.db");
  EXPECT_EQ(options.http.port, 0);
  EXPECT_EQ(options.http.address, "::1");
  EXPECT_EQ(options.http.threads, 3);
  EXPECT_TRUE(options.http.handle_signals);
  EXPECT_THROW(ParseServeOptions(std::vector<std::string>{"--port", "70000"}), std::invalid_argument);
  EXPECT_THROW(ParseServeOptions(std::vector<std::string>{"--port"}), std::invalid_argument);
  EXPECT_THROW(ParseServeOptions(std::vector<std::string>{"--token", "x"}), std::invalid_argument);
  std::ostringstream out, err;
  EXPECT_EQ(ServeCommand(std::vector<std::string>{"--bogus"}, out, err), 2);
  EXPECT_THAT(err.str(), HasSubstr("unknown option '--bogus'"));
}

TEST(ServeCommandTest, ServesHealthAndCatalogAndStopsOnSigterm) {
  testing::ScratchDirectory dir("wmrlab_serve_test");
  const std::string database = (dir / "nested" / "runs.db").string();
  SharedText out_text, err_text;
  std::ostream out(&out_text), err(&err_text);
  std::atomic<int> exit_code{-1};
  std::thread serve([&] {
    const std::vector<std::string> args = {"--db", database, "--port", "0", "--web", (dir / "no-web").string()};
    exit_code = ServeCommand(args, out, err);
  });
  unsigned short port = 0;
  for (int i = 0; i < 500 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::string text = out_text.text();
    const auto at = text.find("http://127.0.0.1:");
    if (at != std::string::npos && text.find('/', at + 17) != std::string::npos)
      port = static_cast<unsigned short>(std::stoi(text.substr(at + 17)));
    if (exit_code != -1) break;
  }
  ASSERT_NE(port, 0) << out_text.text() << err_text.text();
  EXPECT_THAT(err_text.text(), HasSubstr("serving the API only"));

  auto response = Get(port, "/api/health");
  ASSERT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(json::parse(response.body())["status"], "ok");
  response = Get(port, "/api/catalog");
  ASSERT_EQ(response.result(), http::status::ok);
  const json catalog = json::parse(response.body());
  EXPECT_FALSE(catalog["plants"].empty());
  EXPECT_FALSE(catalog["controllers"].empty());
  response = Get(port, "/api/runs");
  ASSERT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(json::parse(response.body())["total"], 0);

  std::raise(SIGTERM);  // the server's signal_set turns it into a graceful stop
  serve.join();
  EXPECT_EQ(exit_code, 0) << err_text.text();
  EXPECT_THAT(out_text.text(), HasSubstr("stopped"));
  EXPECT_TRUE(std::filesystem::exists(database));
}

}  // namespace
}  // namespace wmrlab

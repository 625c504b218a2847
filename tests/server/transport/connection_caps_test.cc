// Connection caps (defect 5 of the trust issue): beyond the global or per-client cap a new
// connection gets a short 503 too_many_connections and is closed, a WebSocket keeps its place
// under the caps, places come back when connections close, descriptors return to their
// baseline after many connect/drop cycles, and a request's headers must arrive in time.

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/common/json_response.h"
#include "server/transport/http_server.h"
#include "server/transport/session_registry.h"
#include "tests/server/transport/loopback_clients.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using testing::HttpTestClient;
using testing::WebSocketTestClient;

std::size_t OpenDescriptors() {
  std::size_t count = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/fd")) ++count;
  return count;
}

// A raw connection that sends nothing and reads what the server says until it closes.
std::string ReadUntilClosed(unsigned short port, beast::error_code& ec) {
  net::io_context context;
  beast::tcp_stream stream(context);
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  std::string text;
  char buffer[4096];
  while (true) {
    const std::size_t n = stream.read_some(net::buffer(buffer), ec);
    text.append(buffer, n);
    if (ec) return text;
  }
}

class ConnectionCapsTest : public ::testing::Test {
 protected:
  void StartServer(HttpServerOptions options) {
    options.address = "127.0.0.1";
    options.port = 0;
    std::vector<Route> routes = {{http::verb::get, "/api/health", [](const RouteRequest&) {
                                    return JsonResponse(http::status::ok, {{"status", "ok"}});
                                  }}};
    WebSocketRoute idle;
    idle.pattern = "/ws/idle";
    std::vector<WebSocketRoute> websocket_routes = {idle};
    auto router = std::make_shared<const Router>(std::move(routes), std::move(websocket_routes), RouterOptions{});
    server_ = std::make_unique<HttpServer>(options, router);
    server_->Start();
  }
  void TearDown() override {
    if (server_) {
      server_->Stop();
      server_->Wait();
    }
  }
  // Bounded wait for the server to count at most `count` live connections.
  bool AwaitConnectionsAtMost(std::size_t count) {
    for (int poll = 0; poll < 2000; ++poll) {
      if (server_->connections() <= count) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  void ExpectRefused(const std::string& cap_in_message) {
    beast::error_code ec;
    const std::string text = ReadUntilClosed(server_->port(), ec);
    EXPECT_EQ(ec, net::error::eof) << ec.message();
    ASSERT_NE(text.find("HTTP/1.1 503"), std::string::npos) << text;
    EXPECT_NE(text.find("Retry-After: 1"), std::string::npos) << text;
    const json error = json::parse(text.substr(text.find("\r\n\r\n") + 4))["error"];
    EXPECT_EQ(error["code"], "too_many_connections");
    EXPECT_NE(error["message"].get<std::string>().find(cap_in_message), std::string::npos) << error;
  }

  std::unique_ptr<HttpServer> server_;
};

TEST(ConnectionLimiterTest, CountsInAllAndPerClient) {
  ConnectionLimiter limiter(3, 2);
  auto a1 = limiter.TryAcquire("10.0.0.1");
  auto a2 = limiter.TryAcquire("10.0.0.1");
  auto a3 = limiter.TryAcquire("10.0.0.1");
  EXPECT_TRUE(a1.slot && a2.slot);
  EXPECT_FALSE(a3.slot);
  EXPECT_NE(a3.refusal.find("maximum of 2"), std::string::npos) << a3.refusal;
  auto b1 = limiter.TryAcquire("10.0.0.2");
  EXPECT_TRUE(b1.slot);
  auto b2 = limiter.TryAcquire("10.0.0.2");
  EXPECT_FALSE(b2.slot);
  EXPECT_NE(b2.refusal.find("maximum of 3"), std::string::npos) << b2.refusal;
  EXPECT_EQ(limiter.live(), 3u);
  a1.slot.reset();
  EXPECT_EQ(limiter.live_for("10.0.0.1"), 1u);
  EXPECT_TRUE(limiter.TryAcquire("10.0.0.2").slot);
  b1.slot.reset();
  a2.slot.reset();
  EXPECT_EQ(limiter.live(), 0u);
  EXPECT_EQ(limiter.live_for("10.0.0.1"), 0u);
}

TEST_F(ConnectionCapsTest, OverThePerClientCapAConnectionGets503AndItsPlaceComesBack) {
  HttpServerOptions options;
  options.max_connections_per_client = 2;
  StartServer(options);
  auto first = std::make_unique<HttpTestClient>(server_->port());
  HttpTestClient second(server_->port());
  ASSERT_EQ(first->Send(http::verb::get, "/api/health").result(), http::status::ok);  // both held (keep-alive)
  ASSERT_EQ(second.Send(http::verb::get, "/api/health").result(), http::status::ok);
  ExpectRefused("maximum of 2 connections");
  first.reset();
  ASSERT_TRUE(AwaitConnectionsAtMost(1));
  EXPECT_EQ(HttpTestClient(server_->port()).Send(http::verb::get, "/api/health").result(), http::status::ok);
}

TEST_F(ConnectionCapsTest, OverTheGlobalCapAConnectionGets503) {
  HttpServerOptions options;
  options.max_connections = 3;
  StartServer(options);
  EXPECT_EQ(server_->effective_max_connections(), 3u);
  std::vector<std::unique_ptr<HttpTestClient>> held;
  for (int i = 0; i < 3; ++i) {
    held.push_back(std::make_unique<HttpTestClient>(server_->port()));
    ASSERT_EQ(held.back()->Send(http::verb::get, "/api/health").result(), http::status::ok);
  }
  ExpectRefused("maximum of 3 connections");
  held.clear();
  ASSERT_TRUE(AwaitConnectionsAtMost(0));
  EXPECT_EQ(HttpTestClient(server_->port()).Send(http::verb::get, "/api/health").result(), http::status::ok);
}

// An idle viewer keeps its place after the upgrade: the cap counts it until it closes.
TEST_F(ConnectionCapsTest, AWebSocketKeepsItsPlaceUnderTheCap) {
  HttpServerOptions options;
  options.max_connections_per_client = 1;
  StartServer(options);
  auto viewer = std::make_unique<WebSocketTestClient>(server_->port(), "/ws/idle");
  ExpectRefused("maximum of 1 connections");
  viewer.reset();
  ASSERT_TRUE(AwaitConnectionsAtMost(0));
  EXPECT_EQ(HttpTestClient(server_->port()).Send(http::verb::get, "/api/health").result(), http::status::ok);
}

TEST_F(ConnectionCapsTest, DescriptorsReturnToTheBaselineAfter1000ConnectDropCycles) {
  StartServer({});
  { HttpTestClient warm(server_->port()); warm.Send(http::verb::get, "/api/health"); }
  ASSERT_TRUE(AwaitConnectionsAtMost(0));
  const std::size_t baseline = OpenDescriptors();
  {
    net::io_context context;  // its own descriptors (epoll, eventfd) end with it, before the count
    const tcp::endpoint endpoint(net::ip::make_address("127.0.0.1"), server_->port());
    for (int cycle = 0; cycle < 1000; ++cycle) {
      tcp::socket socket(context);
      socket.connect(endpoint);
      if (cycle % 3 == 1) net::write(socket, net::buffer(std::string("GET /api/health HTTP/1.1\r\nHo")));  // half a request
      if (cycle % 3 == 2) net::write(socket, net::buffer(std::string("GET /api/health HTTP/1.1\r\nHost: x\r\n\r\n")));
      socket.close();
    }
  }
  ASSERT_TRUE(AwaitConnectionsAtMost(0));
  // The last accepted sockets may still be on their way to their sessions: a bounded wait.
  std::size_t after = OpenDescriptors();
  for (int poll = 0; poll < 500 && after > baseline; ++poll) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    after = OpenDescriptors();
  }
  std::printf("descriptors: %zu before 1000 connect/drop cycles, %zu after\n", baseline, after);
  EXPECT_LE(after, baseline);
  EXPECT_EQ(HttpTestClient(server_->port()).Send(http::verb::get, "/api/health").result(), http::status::ok);
}

// Slowloris: headers trickled in a byte at a time are cut off by the header timeout, long
// before the (longer) whole-request timeout.
TEST_F(ConnectionCapsTest, HeadersTrickledInAreCutOffByTheHeaderTimeout) {
  HttpServerOptions options;
  options.header_timeout = std::chrono::seconds(1);
  options.read_timeout = std::chrono::seconds(30);
  StartServer(options);
  net::io_context context;
  tcp::socket socket(context);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_->port()));
  const std::string request = "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaa";
  for (int poll = 0; poll < 2000 && server_->connections() == 0; ++poll)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(server_->connections(), 1u);
  std::size_t sent = 0;
  beast::error_code ec;
  for (; sent < request.size() && !ec; ++sent) {
    net::write(socket, net::buffer(&request[sent], 1), ec);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (server_->connections() == 0) break;  // the server closed it
  }
  std::printf("slowloris: cut off after %zu of %zu header bytes (one per 200 ms)\n", sent, request.size());
  EXPECT_LT(sent, request.size());
  EXPECT_TRUE(AwaitConnectionsAtMost(0));
}

}  // namespace
}  // namespace wmrlab

#pragma once
// Blocking Beast clients for the loopback server tests, with deadlines so a failure never hangs,
// and the two helpers of the tests that start a server process (a free port, waiting for health).

#include <chrono>
#include <exception>
#include <string>
#include <thread>

#include "server/common/beast.h"
#include "server/common/http_types.h"

namespace wmrlab::testing {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

class HttpTestClient {
 public:
  explicit HttpTestClient(unsigned short port) : stream_(context_), port_(port) {
    stream_.expires_after(std::chrono::seconds(10));
    stream_.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  }
  // `token`: sent as Authorization: Bearer when not empty.
  http::response<http::string_body> Send(http::verb method, const std::string& target, std::string body = {},
                                         const std::string& token = {}) {
    Request request{method, target, 11};
    request.set(http::field::host, "127.0.0.1:" + std::to_string(port_));  // a name the server answers to
    if (!token.empty()) request.set(http::field::authorization, "Bearer " + token);
    if (!body.empty() || method == http::verb::post || method == http::verb::patch) {
      request.set(http::field::content_type, "application/json");
      request.body() = std::move(body);
      request.prepare_payload();
    }
    stream_.expires_after(std::chrono::seconds(10));
    http::write(stream_, request);
    return Read();
  }
  // The next response on the connection.
  http::response<http::string_body> Read() {
    http::response_parser<http::string_body> parser;
    parser.body_limit(64u << 20);
    stream_.expires_after(std::chrono::seconds(10));
    http::read(stream_, buffer_, parser);
    return parser.release();
  }
  void WriteRaw(const std::string& bytes) {
    stream_.expires_after(std::chrono::seconds(10));
    net::write(stream_, net::buffer(bytes));
  }
  // Reads until the server closes; returns the error that ended the read.
  beast::error_code ReadUntilClosed(std::chrono::seconds limit) {
    stream_.expires_after(limit);
    char byte;
    beast::error_code ec;
    while (!ec) stream_.read_some(net::buffer(&byte, 1), ec);
    return ec;
  }

 private:
  net::io_context context_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  unsigned short port_;
};

// A free loopback port (bound and released: a server started right after will get it).
inline unsigned short FreePort() {
  net::io_context context;
  tcp::acceptor acceptor(context, tcp::endpoint(net::ip::make_address("127.0.0.1"), 0));
  return acceptor.local_endpoint().port();
}

inline http::response<http::string_body> SendOnce(unsigned short port, http::verb method, const std::string& target,
                                                  std::string body = {}) {
  return HttpTestClient(port).Send(method, target, std::move(body));
}

// Polls GET /api/health (a server process starting up) for at most 20 s.
inline bool WaitHealthy(unsigned short port) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    try {
      if (SendOnce(port, http::verb::get, "/api/health").result_int() == 200) return true;
    } catch (const std::exception&) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

class WebSocketTestClient {
 public:
  // receive_buffer > 0 shrinks the socket's receive buffer (a viewer that reads slowly fills it sooner).
  WebSocketTestClient(unsigned short port, const std::string& target, int receive_buffer = 0) : ws_(context_) {
    auto& socket = beast::get_lowest_layer(ws_).socket();
    if (receive_buffer > 0) {
      socket.open(tcp::v4());
      socket.set_option(net::socket_base::receive_buffer_size(receive_buffer));
    }
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout{std::chrono::seconds(10), std::chrono::seconds(20), false});
    ws_.read_message_max(64u << 20);
    ws_.handshake("127.0.0.1:" + std::to_string(port), target);
  }
  // Empty on close or error (ec says which).
  std::string Read(beast::error_code& ec) {
    buffer_.consume(buffer_.size());
    ws_.read(buffer_, ec);
    return ec ? std::string() : beast::buffers_to_string(buffer_.data());
  }
  void Write(const std::string& text) { ws_.write(net::buffer(text)); }

 private:
  net::io_context context_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
};

}  // namespace wmrlab::testing

#pragma once
// The HTTP + WebSocket server on one port (Boost.Beast). The listener accepts on its own strand
// and gives every connection a strand of its own; an HttpSession reads requests with a body
// limit and a read timeout, answers through the Router, and hands an upgrade request on the
// same connection to a WebSocketSession. Light handlers run on the I/O threads (`threads` of
// them); routes marked `offload` run on a bounded RequestPool (server/transport/request_pool.h), and a
// body they stream (server/transport/streamed_body.h) goes out in chunks, one piece produced per piece
// written.
//
// Limits, so that no client can take the server's file descriptors or threads:
// - connections: at most `max_connections` live (clamped below RLIMIT_NOFILE minus
//   kReservedDescriptors for the store, static files and refusals), at most
//   `max_connections_per_client` from one address; beyond, the new connection gets a short
//   503 `too_many_connections` without its request being read, and is closed;
// - a request's headers must arrive within `header_timeout` (which is also how long an idle
//   keep-alive connection is kept), its body within `read_timeout`;
// - accept failures (EMFILE, ENFILE...) back off from 10 ms to 1 s and log one line a second
//   at most, with the count of the lines suppressed.
//
// Exposure: binds 127.0.0.1 by default. A non-loopback address is refused unless a token is
// set; with a token, every route but /api/health and the static page requires it, and Host
// and Origin must name this server (see Router, which learns the bound port from Start()).
//
// Stop (also on SIGINT/SIGTERM when `handle_signals`): the acceptor closes, every HTTP session
// closes after the response it is writing, every WebSocket gets a "going away" close; after
// `stop_grace` whatever is left is cut off. Wait() returns when the I/O threads have ended.

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "server/transport/router.h"

namespace wmrlab {

struct HttpServerOptions {
  std::string address = "127.0.0.1";
  unsigned short port = 8080;  // 0: any free port (see HttpServer::port())
  int threads = 2;
  std::string token;           // empty: none; required for a non-loopback address
  std::size_t body_limit = std::size_t{1} << 20;  // 1 MiB per request body
  std::size_t header_limit = std::size_t{16} << 10;
  std::chrono::seconds read_timeout{30};    // a whole request
  std::chrono::seconds header_timeout{10};  // idle keep-alive + a request's headers (at most read_timeout)
  std::chrono::seconds write_timeout{30};
  std::size_t max_connections = 256;             // live HTTP + WebSocket connections
  std::size_t max_connections_per_client = 32;   // of them, from one client address
  int request_threads = 2;                       // the request pool for heavy routes
  std::size_t request_queue = 64;                // heavy requests waiting; beyond: 503 busy
  std::size_t websocket_queue_frames = 256;
  std::size_t websocket_read_limit = std::size_t{64} << 10;
  // SO_SNDBUF of WebSocket connections, 0 = the system's (autotuned up to tcp_wmem's maximum,
  // 4 MiB here). A small buffer makes a slow viewer's frames wait in its bounded queue, where
  // the oldest are dropped, instead of in the kernel, where they only grow stale.
  std::size_t websocket_send_buffer = 0;
  std::chrono::milliseconds stop_grace{3000};
  bool handle_signals = false;  // stop on SIGINT/SIGTERM
};

// Why Start() refused: bad address, non-loopback without token, port in use...
class ServerStartError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class HttpServer {
 public:
  HttpServer(HttpServerOptions options, std::shared_ptr<const Router> router);
  // Stops and waits.
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds, listens and starts the I/O threads. Throws ServerStartError.
  void Start();
  // The bound port (the chosen one when options.port was 0).
  unsigned short port() const { return port_; }
  const HttpServerOptions& options() const { return options_; }
  // Thread-safe, idempotent: begins the graceful stop.
  void Stop();
  // Blocks until the I/O threads have ended (after Stop, or a signal).
  void Wait();
  // Live connections (HTTP and WebSocket).
  std::size_t connections() const;
  // The connection cap in force: max_connections, or less when RLIMIT_NOFILE is lower (Start
  // raises the soft limit towards the hard one first, and says on stderr when it clamps).
  std::size_t effective_max_connections() const { return effective_max_connections_; }

 private:
  struct Impl;
  HttpServerOptions options_;
  std::unique_ptr<Impl> impl_;
  unsigned short port_ = 0;
  std::size_t effective_max_connections_ = 0;
  std::vector<std::thread> threads_;
};

// File descriptors kept out of the connection cap: SQLite's files and WAL, static files being
// read, the listening socket, the I/O threads' own, and the refusals being written.
inline constexpr std::size_t kReservedDescriptors = 64;

// True for 127.0.0.0/8 and ::1. Throws ServerStartError for a malformed address.
bool IsLoopbackAddress(const std::string& address);

}  // namespace wmrlab

#pragma once
// One server's connections, below HttpServer (server/transport/http_server.h): what its sessions
// share, the session that serves an admitted connection (requests, the request pool, WebSocket
// upgrades, lingering close), and the short 503 for a connection over a cap.

#include <atomic>
#include <memory>
#include <string>

#include "server/common/beast.h"
#include "server/transport/http_server.h"
#include "server/transport/request_pool.h"
#include "server/transport/router.h"
#include "server/transport/session_registry.h"

namespace wmrlab {

// What every session of one server shares.
struct ServerShared {
  HttpServerOptions options;
  std::shared_ptr<const Router> router;
  std::shared_ptr<SessionRegistry> registry = std::make_shared<SessionRegistry>();
  std::shared_ptr<ConnectionLimiter> limiter;  // set by Start
  std::shared_ptr<RequestPool> pool;           // set by Start
  std::atomic<int> refusals_in_flight{0};
};

// Serves an admitted connection until it closes; `slot` is its place under the connection caps,
// released with the session.
void StartHttpSession(boost::asio::ip::tcp::socket socket, std::shared_ptr<ServerShared> shared,
                      std::shared_ptr<const void> slot);

// Answers a connection over a cap with a short 503 too_many_connections and closes it, without
// reading its request (server/transport/connection_refusal.cc).
void RefuseConnection(boost::asio::ip::tcp::socket socket, std::shared_ptr<ServerShared> shared,
                      const std::string& reason);

}  // namespace wmrlab

// The answer to a connection over a cap (server/transport/http_session.h: RefuseConnection).

#include <array>
#include <sstream>

#include "server/common/json_response.h"
#include "server/transport/http_session.h"

namespace wmrlab {
namespace {

// Refusals being written and drained at once (each holds a descriptor for up to kRefusalTime);
// beyond, a refused connection gets its answer in one non-blocking write and is closed.
constexpr int kMaxRefusalsInFlight = 16;
constexpr std::chrono::seconds kRefusalTime{1};

// Answers a connection over a cap with a short 503 and closes it, without reading its request:
// the answer is written at once, then whatever the client sends is discarded until it closes
// (so that our close does not reset the answer away), for at most kRefusalTime.
class ConnectionRefusal : public std::enable_shared_from_this<ConnectionRefusal> {
 public:
  ConnectionRefusal(tcp::socket&& socket, std::shared_ptr<ServerShared> shared, const std::string& reason)
      : stream_(std::move(socket)), shared_(std::move(shared)), text_(Text(reason)) {
    ++shared_->refusals_in_flight;
  }

  // The whole answer as bytes: a short 503 that closes the connection.
  static std::string Text(const std::string& reason) {
    Response response = ErrorResponse(http::status::service_unavailable, "too_many_connections", reason, std::nullopt,
                                      "close idle connections (viewers, keep-alive) and try again");
    response.set(http::field::retry_after, "1");
    response.keep_alive(false);
    std::ostringstream text;
    text << response;
    return text.str();
  }

  // Past kMaxRefusalsInFlight: one non-blocking write of the answer (a few hundred bytes fit in
  // any socket buffer), then the close, holding nothing. A client whose request is still in
  // flight may see a reset instead; a flood of idle connections gets its answers.
  static void AnswerAndClose(tcp::socket socket, const std::string& reason) {
    beast::error_code ignored;
    socket.non_blocking(true, ignored);
    const std::string text = Text(reason);
    socket.write_some(net::buffer(text), ignored);
    socket.shutdown(tcp::socket::shutdown_send, ignored);
    socket.close(ignored);
  }
  ~ConnectionRefusal() { --shared_->refusals_in_flight; }

  void Run() {
    stream_.expires_after(kRefusalTime);
    net::async_write(stream_, net::buffer(text_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      if (!ec) self->Drain();
    });
  }

 private:
  void Drain() {
    stream_.async_read_some(net::buffer(drain_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (!ec) self->Drain();  // until the client closes or kRefusalTime is over
    });
  }

  beast::tcp_stream stream_;
  std::shared_ptr<ServerShared> shared_;
  std::string text_;
  std::array<char, 4096> drain_{};
};

}  // namespace

void RefuseConnection(tcp::socket socket, std::shared_ptr<ServerShared> shared, const std::string& reason) {
  if (shared->refusals_in_flight.load() < kMaxRefusalsInFlight) {
    std::make_shared<ConnectionRefusal>(std::move(socket), std::move(shared), reason)->Run();
  } else {
    // A flood of refusals must not take the descriptors kept in reserve: answer at once.
    ConnectionRefusal::AnswerAndClose(std::move(socket), reason);
  }
}

}  // namespace wmrlab

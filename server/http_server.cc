#include "server/http_server.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <optional>

#include "server/beast.h"

#include "server/http_error_fields.h"
#include "server/json_response.h"
#include "server/session_registry.h"
#include "server/websocket_session.h"

namespace wmrlab {
namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

// What every session of one server shares.
struct ServerShared {
  HttpServerOptions options;
  std::shared_ptr<const Router> router;
  std::shared_ptr<SessionRegistry> registry = std::make_shared<SessionRegistry>();
};

bool IsHttpParseError(const beast::error_code& ec) {
  return ec.category() == beast::http::make_error_code(http::error::bad_method).category();
}

class HttpSession : public std::enable_shared_from_this<HttpSession>, public StoppableSession {
 public:
  HttpSession(tcp::socket&& socket, std::shared_ptr<ServerShared> shared)
      : stream_(std::move(socket)), shared_(std::move(shared)) {}

  ~HttpSession() override {
    if (registry_id_ != 0) shared_->registry->Remove(registry_id_);
  }

  void Run() {
    registry_id_ = shared_->registry->Add(weak_from_this());
    if (registry_id_ == 0) return;  // stopping: the socket closes with this session
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::DoRead, shared_from_this()));
  }

  void Shutdown() override {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      self->closing_ = true;
      if (!self->writing_) self->Close();  // else OnWrite closes after the response
    });
  }

 private:
  void DoRead() {
    if (closing_) return Close();
    parser_.emplace();
    parser_->body_limit(shared_->options.body_limit);
    parser_->header_limit(static_cast<std::uint32_t>(shared_->options.header_limit));
    stream_.expires_after(shared_->options.read_timeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::operation_aborted)
      return Close();
    // A refused request may still be arriving: drain it after the answer (see LingeringClose).
    if (ec == http::error::body_limit) {
      linger_ = true;
      return Send(ErrorResponse(http::status::payload_too_large, "body_too_large",
                                "the request body exceeds " + std::to_string(shared_->options.body_limit) + " bytes", ""),
                  /*close=*/true);
    }
    if (ec == http::error::header_limit) {
      linger_ = true;
      return Send(ErrorResponse(http::status::request_header_fields_too_large, "headers_too_large",
                                "the request headers are too large", "headers"),
                  true);
    }
    if (ec && ec != http::error::partial_message && IsHttpParseError(ec)) {
      linger_ = true;
      return Send(ErrorResponse(http::status::bad_request, "bad_request", "malformed HTTP request: " + ec.message(),
                                MalformedRequestField(ec)),
                  true);
    }
    if (ec) return Close();

    Request request = parser_->release();
    if (websocket::is_upgrade(request)) return Upgrade(std::move(request));
    Response response = shared_->router->Handle(request);
    response.version(request.version());
    response.keep_alive(request.keep_alive());
    Send(std::move(response), !request.keep_alive());
  }

  void Upgrade(Request request) {
    Router::UpgradeDecision decision = shared_->router->Upgrade(request);
    if (decision.refusal) {
      decision.refusal->version(request.version());
      return Send(std::move(*decision.refusal), true);
    }
    if (shared_->options.websocket_send_buffer > 0) {
      beast::error_code ignored;  // best effort: the default buffer works too, only later
      stream_.socket().set_option(
          net::socket_base::send_buffer_size(static_cast<int>(shared_->options.websocket_send_buffer)), ignored);
    }
    auto session = std::make_shared<WebSocketSession>(std::move(stream_), shared_->router, *decision.route,
                                                      std::move(decision.path_params), shared_->registry,
                                                      shared_->options.websocket_queue_frames,
                                                      shared_->options.websocket_read_limit);
    session->Start(std::move(request));
    // This HTTP session ends here; the stream now belongs to the WebSocket session.
  }

  void Send(Response response, bool close) {
    response_ = std::move(response);
    response_.keep_alive(!close && !closing_);
    close_after_write_ = close || closing_;
    writing_ = true;
    stream_.expires_after(shared_->options.write_timeout);
    http::async_write(stream_, response_, beast::bind_front_handler(&HttpSession::OnWrite, shared_from_this()));
  }

  void OnWrite(beast::error_code ec, std::size_t /*bytes*/) {
    writing_ = false;
    if (!ec && linger_ && !closing_) return LingeringClose();
    if (ec || close_after_write_ || closing_) return Close();
    DoRead();
  }

  // Closing a socket whose receive buffer still holds unread bytes makes the kernel send a reset,
  // and a client still writing its (refused, too large) body then gets EPIPE or ECONNRESET
  // instead of our 413. So: stop sending, read and discard what the client still sends until it
  // closes, up to a byte and time bound, then close (what HTTP servers call a lingering close).
  void LingeringClose() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.expires_after(kLingerTime);
    DrainSome();
  }
  void DrainSome() {
    stream_.async_read_some(net::buffer(drain_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t bytes) {
                              self->drained_ += bytes;
                              if (ec || self->closing_ || self->drained_ > kLingerBytes) return self->Close();
                              self->DrainSome();
                            });
  }

  void Close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.close();
  }

  beast::tcp_stream stream_;
  std::shared_ptr<ServerShared> shared_;
  std::uint64_t registry_id_ = 0;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Response response_;
  bool writing_ = false;
  bool closing_ = false;
  bool close_after_write_ = false;
  bool linger_ = false;
  static constexpr std::chrono::seconds kLingerTime{2};
  static constexpr std::size_t kLingerBytes = 64u << 20;
  std::array<char, 16384> drain_{};
  std::size_t drained_ = 0;
};

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  beast::error_code ec;
  const net::ip::address parsed = net::ip::make_address(address, ec);
  if (ec) throw ServerStartError("not an IP address: \"" + address + "\"");
  return parsed.is_loopback();
}

struct HttpServer::Impl {
  net::io_context context;
  net::strand<net::io_context::executor_type> strand{context.get_executor()};
  tcp::acceptor acceptor{strand};
  net::steady_timer grace_timer{strand};
  net::steady_timer accept_retry{strand};
  std::optional<net::signal_set> signals;
  std::shared_ptr<ServerShared> shared = std::make_shared<ServerShared>();
  std::atomic<bool> stopping{false};

  void Accept() {
    acceptor.async_accept(net::make_strand(context), [this](beast::error_code ec, tcp::socket socket) {
      if (!acceptor.is_open() || ec == net::error::operation_aborted) return;
      if (ec) {
        // E.g. out of file descriptors: wait a little rather than spin.
        std::fprintf(stderr, "wmrlab server: accept failed: %s\n", ec.message().c_str());
        accept_retry.expires_after(std::chrono::milliseconds(100));
        accept_retry.async_wait([this](beast::error_code wait_ec) {
          if (!wait_ec && acceptor.is_open()) Accept();
        });
        return;
      }
      std::make_shared<HttpSession>(std::move(socket), shared)->Run();
      Accept();
    });
  }

  // On the strand.
  void BeginStop() {
    beast::error_code ignored;
    acceptor.close(ignored);
    accept_retry.cancel();
    if (signals) signals->cancel(ignored);
    grace_timer.expires_after(shared->options.stop_grace);
    grace_timer.async_wait([this](beast::error_code ec) {
      if (!ec) context.stop();  // grace over: cut off what is left
    });
    shared->registry->StopAll([this] {
      // Last connection closed (called on any thread). Nothing left is worth waiting for: a
      // closed session a route still holds may keep an idle timer armed for minutes, so end the
      // I/O loop now instead of waiting for the work to run out.
      net::post(strand, [this] {
        grace_timer.cancel();
        context.stop();
      });
    });
  }
};

HttpServer::HttpServer(HttpServerOptions options, std::shared_ptr<const Router> router)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  impl_->shared->options = options_;
  impl_->shared->router = std::move(router);
}

HttpServer::~HttpServer() {
  Stop();
  Wait();
}

void HttpServer::Start() {
  if (!impl_->shared->router) throw ServerStartError("no router");
  if (!IsLoopbackAddress(options_.address) && options_.token.empty())
    throw ServerStartError("refusing to listen on " + options_.address +
                           ", which is not a loopback address, without a token: set one (WMRLAB_TOKEN) so that "
                           "only holders of it can start, change or delete runs");
  if (options_.threads < 1) throw ServerStartError("threads must be at least 1");

  beast::error_code ec;
  const tcp::endpoint endpoint(net::ip::make_address(options_.address), options_.port);
  auto fail = [&](const char* what) {
    throw ServerStartError(std::string(what) + " " + options_.address + ":" + std::to_string(options_.port) + ": " +
                           ec.message());
  };
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (ec) fail("cannot open a socket for");
  impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (ec) fail("cannot set SO_REUSEADDR for");
  impl_->acceptor.bind(endpoint, ec);
  if (ec) fail("cannot bind");
  impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) fail("cannot listen on");
  port_ = impl_->acceptor.local_endpoint().port();
  impl_->shared->router->Bind(options_.address, port_);  // Host and Origin are checked against it

  if (options_.handle_signals) {
    impl_->signals.emplace(impl_->strand, SIGINT, SIGTERM);
    impl_->signals->async_wait([this](beast::error_code signal_ec, int) {
      if (!signal_ec) Stop();
    });
  }
  net::dispatch(impl_->strand, [this] { impl_->Accept(); });
  for (int i = 0; i < options_.threads; ++i) threads_.emplace_back([this] { impl_->context.run(); });
}

void HttpServer::Stop() {
  if (impl_->stopping.exchange(true)) return;
  net::post(impl_->strand, [this] { impl_->BeginStop(); });
}

void HttpServer::Wait() {
  for (auto& thread : threads_)
    if (thread.joinable()) thread.join();
  threads_.clear();
}

std::size_t HttpServer::connections() const { return impl_->shared->registry->size(); }

}  // namespace wmrlab

#include "server/transport/http_server.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <optional>
#include <sstream>

#include <sys/resource.h>

#include "server/transport/beast.h"

#include "server/transport/http_error_fields.h"
#include "server/api/json_response.h"
#include "server/transport/request_pool.h"
#include "server/transport/session_registry.h"
#include "server/transport/streamed_body.h"
#include "server/transport/websocket_session.h"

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
  std::shared_ptr<ConnectionLimiter> limiter;  // set by Start
  std::shared_ptr<RequestPool> pool;           // set by Start
  std::atomic<int> refusals_in_flight{0};
};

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

bool IsHttpParseError(const beast::error_code& ec) {
  return ec.category() == beast::http::make_error_code(http::error::bad_method).category();
}

class HttpSession : public std::enable_shared_from_this<HttpSession>, public StoppableSession {
 public:
  HttpSession(tcp::socket&& socket, std::shared_ptr<ServerShared> shared, std::shared_ptr<const void> slot)
      : stream_(std::move(socket)), shared_(std::move(shared)), slot_(std::move(slot)) {}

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
  // The headers first, within the header timeout (a slowloris client that trickles them in
  // is cut off then, and so is an idle keep-alive connection); then the body, if any.
  void DoRead() {
    if (closing_) return Close();
    parser_.emplace();
    parser_->body_limit(shared_->options.body_limit);
    parser_->header_limit(static_cast<std::uint32_t>(shared_->options.header_limit));
    stream_.expires_after(std::min(shared_->options.header_timeout, shared_->options.read_timeout));
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::OnHeader, shared_from_this()));
  }

  void OnHeader(beast::error_code ec, std::size_t bytes) {
    if (ec || parser_->is_done()) return OnRead(ec, bytes);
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
    if (shared_->router->Offloads(request)) return Offload(std::move(request));
    StreamedBodyScope scope;
    Response response = shared_->router->Handle(request);
    Reply(request, std::move(response), scope.TakeProducer());
  }

  // Runs the handler on the request pool; the answer comes back to this session's strand.
  // `writing_` stays set meanwhile, so that a graceful stop waits for the answer.
  void Offload(Request request) {
    auto job_request = std::make_shared<Request>(std::move(request));
    auto executor = stream_.get_executor();
    writing_ = true;
    const bool admitted = shared_->pool->TryPost([self = shared_from_this(), job_request, executor] {
      StreamedBodyScope scope;
      auto response = std::make_shared<Response>(self->shared_->router->Handle(*job_request));
      std::shared_ptr<BodyProducer> producer = scope.TakeProducer();
      net::post(executor, [self, job_request, response, producer] {
        self->writing_ = false;
        self->Reply(*job_request, std::move(*response), producer);
      });
    });
    if (admitted) return;
    writing_ = false;
    Response busy = ErrorResponse(http::status::service_unavailable, "busy",
                                  "the server already has " + std::to_string(shared_->pool->queue_limit()) +
                                      " heavy requests (series, exports, comparisons, new runs) waiting",
                                  std::nullopt, "retry after the Retry-After delay");
    busy.set(http::field::retry_after, "1");
    Reply(*job_request, std::move(busy), nullptr);
  }

  void Reply(const Request& request, Response response, std::shared_ptr<BodyProducer> producer) {
    response.version(request.version());
    response.keep_alive(request.keep_alive());
    if (producer) return StartStream(std::move(response), std::move(producer), request.method() == http::verb::head);
    Send(std::move(response), !request.keep_alive());
  }

  // A streamed body: the header with chunked transfer encoding (HTTP/1.0: no length, the close
  // ends the body), then one chunk per piece. The next piece is produced on the request pool
  // only once the previous one is written, so a slow client slows the producer instead of
  // piling pieces up in memory; a failed write or a graceful stop drops the producer.
  void StartStream(Response head, std::shared_ptr<BodyProducer> producer, bool head_only) {
    chunked_ = head.version() >= 11;
    head.erase(http::field::content_length);
    if (chunked_) head.chunked(true);
    else head.keep_alive(false);
    response_ = std::move(head);
    response_.keep_alive(response_.keep_alive() && !closing_);
    close_after_write_ = !response_.keep_alive();
    producer_ = head_only ? nullptr : std::move(producer);
    writing_ = true;
    serializer_.emplace(response_);
    stream_.expires_after(shared_->options.write_timeout);
    http::async_write_header(stream_, *serializer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->EndStream(ec);
      if (!self->producer_) return self->EndStream({});  // HEAD: the headers are the whole answer
      self->ProduceNext();
    });
  }

  void ProduceNext() {
    if (closing_) return EndStream(net::error::operation_aborted);  // stopping: cut the body off
    stream_.expires_never();  // producing is not the client's time
    auto executor = stream_.get_executor();
    shared_->pool->Post([self = shared_from_this(), producer = producer_, executor] {
      auto piece = std::make_shared<std::optional<std::string>>();
      bool failed = false;
      try {
        *piece = producer->Next();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "wmrlab server: a streamed body failed: %s\n", e.what());
        failed = true;
      }
      net::post(executor, [self, piece, failed] { self->OnPiece(std::move(*piece), failed); });
    });
  }

  void OnPiece(std::optional<std::string> piece, bool failed) {
    if (failed) return EndStream(net::error::operation_aborted);
    stream_.expires_after(shared_->options.write_timeout);
    auto on_written = [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->EndStream(ec);
      std::string().swap(self->piece_);  // written: not held while the next one is produced
      self->ProduceNext();
    };
    if (!piece) {
      producer_.reset();
      if (!chunked_) return EndStream({});
      return net::async_write(stream_, http::make_chunk_last(), [self = shared_from_this()](beast::error_code ec, std::size_t) {
        self->EndStream(ec);
      });
    }
    if (piece->empty()) return ProduceNext();  // an empty chunk would end the body
    piece_ = std::move(*piece);
    if (chunked_) return net::async_write(stream_, http::make_chunk(net::buffer(piece_)), std::move(on_written));
    net::async_write(stream_, net::buffer(piece_), std::move(on_written));
  }

  void EndStream(beast::error_code ec) {
    producer_.reset();
    serializer_.reset();
    piece_.clear();
    piece_.shrink_to_fit();
    if (ec || !chunked_) {
      writing_ = false;
      return Close();
    }
    OnWrite(ec, 0);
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
    session->connection_slot = std::move(slot_);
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
  std::shared_ptr<const void> slot_;  // this connection's place under the connection caps
  std::uint64_t registry_id_ = 0;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Response response_;
  // A streamed response in progress (StartStream .. EndStream).
  std::optional<http::response_serializer<http::string_body>> serializer_;
  std::shared_ptr<BodyProducer> producer_;
  std::string piece_;
  bool chunked_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool close_after_write_ = false;
  bool linger_ = false;
  static constexpr std::chrono::seconds kLingerTime{2};
  static constexpr std::size_t kLingerBytes = 64u << 20;
  std::array<char, 16384> drain_{};
  std::size_t drained_ = 0;
};

// Raises the soft RLIMIT_NOFILE towards what `wanted` connections need (up to the hard limit),
// then returns the cap that leaves kReservedDescriptors free, saying so when it is lower.
std::size_t ConnectionCapWithinDescriptorLimit(std::size_t wanted) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return wanted;
  const rlim_t needed = static_cast<rlim_t>(wanted + kReservedDescriptors);
  if (limit.rlim_cur < needed) {
    rlimit raised = limit;
    raised.rlim_cur = limit.rlim_max == RLIM_INFINITY ? needed : std::min(needed, limit.rlim_max);
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) limit = raised;
  }
  if (limit.rlim_cur >= needed) return wanted;
  const auto available = static_cast<std::size_t>(limit.rlim_cur);
  const std::size_t cap = available > 2 * kReservedDescriptors ? available - kReservedDescriptors : std::max<std::size_t>(available / 2, 1);
  std::fprintf(stderr,
               "wmrlab server: max connections lowered from %zu to %zu: the open-file limit (ulimit -n) is %zu and "
               "%zu descriptors stay reserved for the store and files\n",
               wanted, cap, available, kReservedDescriptors);
  return cap;
}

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

  std::chrono::milliseconds accept_backoff{0};
  std::chrono::steady_clock::time_point last_accept_log{};
  std::size_t accept_logs_suppressed = 0;

  // On the strand.
  void Accept() {
    acceptor.async_accept(net::make_strand(context), [this](beast::error_code ec, tcp::socket socket) {
      if (!acceptor.is_open() || ec == net::error::operation_aborted) return;
      if (ec) {
        // E.g. out of file descriptors (EMFILE, ENFILE): back off rather than spin, and say so
        // once a second at most rather than flood the log.
        accept_backoff = std::clamp(accept_backoff * 2, std::chrono::milliseconds(10), std::chrono::milliseconds(1000));
        LogAcceptFailure(ec);
        accept_retry.expires_after(accept_backoff);
        accept_retry.async_wait([this](beast::error_code wait_ec) {
          if (!wait_ec && acceptor.is_open()) Accept();
        });
        return;
      }
      accept_backoff = std::chrono::milliseconds(0);
      Admit(std::move(socket));
      Accept();
    });
  }

  void LogAcceptFailure(const beast::error_code& ec) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_accept_log < std::chrono::seconds(1)) {
      ++accept_logs_suppressed;
      return;
    }
    std::fprintf(stderr, "wmrlab server: accept failed: %s (retrying in %lld ms; %zu such lines suppressed)\n",
                 ec.message().c_str(), static_cast<long long>(accept_backoff.count()), accept_logs_suppressed);
    last_accept_log = now;
    accept_logs_suppressed = 0;
  }

  void Admit(tcp::socket socket) {
    beast::error_code ec;
    const tcp::endpoint remote = socket.remote_endpoint(ec);
    if (ec) return;  // gone already
    ConnectionLimiter::Admission admission = shared->limiter->TryAcquire(remote.address().to_string());
    if (admission.slot) {
      std::make_shared<HttpSession>(std::move(socket), shared, std::move(admission.slot))->Run();
    } else if (shared->refusals_in_flight.load() < kMaxRefusalsInFlight) {
      std::make_shared<ConnectionRefusal>(std::move(socket), shared, admission.refusal)->Run();
    } else {
      // A flood of refusals must not take the descriptors kept in reserve: answer at once.
      ConnectionRefusal::AnswerAndClose(std::move(socket), admission.refusal);
    }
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
  // Destroying the io_context destroys the handlers still queued in it, and with them sessions
  // whose last owner they were; each removes itself from the registry, and the last one would
  // run StopAll's callback, which posts to the strand being destroyed (a crash on SIGTERM with
  // viewers connected). Nothing is waiting for that callback any more.
  impl_->shared->registry->ForgetOnEmpty();
}

void HttpServer::Start() {
  if (!impl_->shared->router) throw ServerStartError("no router");
  if (!IsLoopbackAddress(options_.address) && options_.token.empty())
    throw ServerStartError("refusing to listen on " + options_.address +
                           ", which is not a loopback address, without a token: set one (WMRLAB_TOKEN) so that "
                           "only holders of it can start, change or delete runs");
  if (options_.threads < 1) throw ServerStartError("threads must be at least 1");
  if (options_.request_threads < 1) throw ServerStartError("request threads must be at least 1");
  if (options_.max_connections < 1 || options_.max_connections_per_client < 1)
    throw ServerStartError("the connection caps must be at least 1");
  effective_max_connections_ = ConnectionCapWithinDescriptorLimit(options_.max_connections);
  impl_->shared->limiter =
      std::make_shared<ConnectionLimiter>(effective_max_connections_, options_.max_connections_per_client);
  impl_->shared->pool = std::make_shared<RequestPool>(options_.request_threads, options_.request_queue);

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
  // The pool's jobs hold sessions whose sockets belong to the I/O context: end them before it.
  if (impl_->shared->pool) impl_->shared->pool->Stop();
}

std::size_t HttpServer::connections() const { return impl_->shared->registry->size(); }

}  // namespace wmrlab

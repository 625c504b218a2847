#include "server/transport/http_session.h"


#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <optional>

#include "server/common/json_response.h"
#include "server/transport/http_error_fields.h"
#include "server/transport/parked_response.h"
#include "server/transport/streamed_body.h"
#include "server/transport/websocket_session.h"

namespace wmrlab {
namespace {

bool IsHttpParseError(const beast::error_code& ec) {
  return ec.category() == beast::http::make_error_code(http::error::bad_method).category();
}

class HttpSession : public std::enable_shared_from_this<HttpSession>, public StoppableSession {
 public:
  HttpSession(tcp::socket&& socket, std::shared_ptr<ServerShared> shared, std::shared_ptr<const void> slot)
      : stream_(std::move(socket)), shared_(std::move(shared)), slot_(std::move(slot)), park_timer_(stream_.get_executor()) {}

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
      if (self->parked_) return self->Unpark();  // answered now, with the current state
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
    ParkedResponseScope parking;
    Response response = shared_->router->Handle(request);
    if (auto parked = parking.TakeParked()) return Park(std::make_shared<Request>(std::move(request)), std::move(parked));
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
      ParkedResponseScope parking;
      auto response = std::make_shared<Response>(self->shared_->router->Handle(*job_request));
      std::shared_ptr<BodyProducer> producer = scope.TakeProducer();
      std::shared_ptr<ParkedResponse> parked = parking.TakeParked();
      net::post(executor, [self, job_request, response, producer, parked] {
        self->writing_ = false;
        if (parked) return self->Park(job_request, parked);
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

  // A parked request (server/transport/parked_response.h) waits here with no thread: a timer at
  // its deadline and its wake-up, whichever comes first, or the server stopping (Shutdown), ask
  // for the answer on the request pool. `writing_` stays set, so that a graceful stop waits for
  // that answer. Meanwhile the socket is watched (WatchPeer), so that a client that goes away
  // frees its connection at once instead of at the deadline.
  void Park(std::shared_ptr<Request> request, std::shared_ptr<ParkedResponse> parked) {
    parked_ = std::move(parked);
    parked_request_ = std::move(request);
    writing_ = true;
    stream_.expires_never();  // waiting is the server's time, not the client's
    park_timer_.expires_at(parked_->deadline());
    park_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->Unpark();
    });
    auto executor = stream_.get_executor();
    parked_->Arm([weak = weak_from_this(), executor] {
      net::post(executor, [weak] {
        if (auto self = weak.lock()) self->Unpark();
      });
    });
    if (closing_) return Unpark();
    WatchPeer();
  }

  // Reads what the parked client sends: bytes of a pipelined request stay in buffer_ for the
  // next DoRead (up to kWatchBytes; beyond, the watch ends), an end of stream or an error means
  // the client is gone. Unpark cancels the read before the answer is written.
  void WatchPeer() {
    if (buffer_.size() >= kWatchBytes) return;
    watching_ = true;
    stream_.async_read_some(buffer_.prepare(kWatchBytes - buffer_.size()),
                            [self = shared_from_this()](beast::error_code ec, std::size_t bytes) {
                              self->watching_ = false;
                              self->buffer_.commit(bytes);
                              if (!self->parked_) return;  // answered meanwhile
                              if (!ec) return self->WatchPeer();
                              self->parked_->Disarm();  // gone: nobody to answer
                              self->parked_.reset();
                              self->parked_request_.reset();
                              self->park_timer_.cancel();
                              self->writing_ = false;
                              self->Close();
                            });
  }

  void Unpark() {
    if (!parked_) return;  // already answered (a wake-up and the timer both fired)
    std::shared_ptr<ParkedResponse> parked = std::move(parked_);
    parked_.reset();
    park_timer_.cancel();
    if (watching_) {
      beast::error_code ignored;
      stream_.socket().cancel(ignored);  // its handler runs before the answer comes back from the pool
    }
    parked->Disarm();
    auto executor = stream_.get_executor();
    shared_->pool->Post([self = shared_from_this(), parked, request = std::move(parked_request_), executor] {
      auto response = std::make_shared<Response>(parked->Answer());
      net::post(executor, [self, request, response] {
        self->writing_ = false;
        self->Reply(*request, std::move(*response), nullptr);
      });
    });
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
  // A parked request (Park .. Unpark).
  net::steady_timer park_timer_;
  std::shared_ptr<ParkedResponse> parked_;
  std::shared_ptr<Request> parked_request_;
  bool watching_ = false;  // WatchPeer's read is pending
  static constexpr std::size_t kWatchBytes = 64u << 10;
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

}  // namespace

void StartHttpSession(tcp::socket socket, std::shared_ptr<ServerShared> shared, std::shared_ptr<const void> slot) {
  std::make_shared<HttpSession>(std::move(socket), std::move(shared), std::move(slot))->Run();
}

}  // namespace wmrlab

#include "server/transport/websocket_session.h"

#include <array>

#include <cstdio>
#include <exception>

#include "server/common/beast.h"

namespace wmrlab {


WebSocketSession::WebSocketSession(beast::tcp_stream&& stream, std::shared_ptr<const Router> router,
                                   const WebSocketRoute& route, std::map<std::string, std::string> path_params,
                                   std::shared_ptr<SessionRegistry> registry, std::size_t queue_frames,
                                   std::size_t read_limit)
    : ws_(std::move(stream)),
      router_(std::move(router)),
      route_(route),
      path_params_(std::move(path_params)),
      registry_(std::move(registry)),
      read_limit_(read_limit),
      queue_(queue_frames),
      idle_timer_(ws_.get_executor()) {}

WebSocketSession::~WebSocketSession() { Unregister(); }

void WebSocketSession::Unregister() {
  // The registry counts open connections: a session ends its connection in Finished() even if
  // a route still holds a pointer to it.
  if (registry_id_ != 0) registry_->Remove(registry_id_);
  registry_id_ = 0;
  connection_slot.reset();
}

void WebSocketSession::Start(Request request) {
  registry_id_ = registry_->Add(weak_from_this());
  if (registry_id_ == 0) return;  // the server is stopping: drop the connection
  // The HTTP session's read deadline no longer applies; the websocket timeouts take over
  // (handshake, idle pings, close).
  beast::get_lowest_layer(ws_).expires_never();
  auto timeouts = websocket::stream_base::timeout::suggested(beast::role_type::server);
  // Pings at half the idle timeout: a browser answers them, a dead peer does not and is closed
  // at the idle timeout (without pings, a viewer that only listens would be cut off too).
  timeouts.keep_alive_pings = true;
  if (route_.idle_timeout.count() > 0) timeouts.idle_timeout = route_.idle_timeout;
  ws_.set_option(timeouts);
  // The route's subprotocol: Router::Upgrade accepted the upgrade only if the client offered it.
  ws_.set_option(websocket::stream_base::decorator([subprotocol = route_.subprotocol](websocket::response_type& response) {
    response.set(http::field::server, "wmrlab");
    if (!subprotocol.empty()) response.set(http::field::sec_websocket_protocol, subprotocol);
  }));
  ws_.read_message_max(read_limit_);
  // async_accept reads `request` only during this call.
  ws_.async_accept(request, beast::bind_front_handler(&WebSocketSession::OnAccept, shared_from_this()));
}

void WebSocketSession::OnAccept(beast::error_code ec) {
  if (ec) return Finished();
  open_ = true;
  if (closing_) return DoClose();
  last_activity_ = std::chrono::steady_clock::now();
  if (route_.idle_timeout.count() > 0) ArmIdleTimer();
  if (!queue_.empty() && !queue_.in_flight()) DoWrite();
  try {
    if (route_.on_open) route_.on_open(shared_from_this());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wmrlab websocket: on_open failed: %s\n", e.what());
    BeginClose(websocket::close_code::internal_error);
    return;
  }
  DoRead();
  if (!queue_.empty() && !queue_.in_flight()) DoWrite();
}

void WebSocketSession::DoRead() {
  ws_.async_read(read_buffer_, beast::bind_front_handler(&WebSocketSession::OnRead, shared_from_this()));
}

void WebSocketSession::OnRead(beast::error_code ec, std::size_t /*bytes*/) {
  // Closed by the peer or by us, a timeout, or a message over read_limit: the session ends.
  if (ec) return Finished();
  last_activity_ = std::chrono::steady_clock::now();
  const std::string text = beast::buffers_to_string(read_buffer_.data());
  read_buffer_.consume(read_buffer_.size());
  const bool binary = !ws_.got_text();
  const auto& handler = binary ? route_.on_binary_message : route_.on_message;
  if (handler && !closing_) {
    try {
      handler(shared_from_this(), text);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "wmrlab websocket: on_message failed: %s\n", e.what());
      BeginClose(websocket::close_code::internal_error);
    }
  }
  DoRead();
}

void WebSocketSession::Send(Frame frame) {
  net::post(ws_.get_executor(), [self = shared_from_this(), frame = std::move(frame)]() mutable {
    self->Enqueue(std::move(frame), false);
  });
}

void WebSocketSession::SendBinary(Frame frame) {
  net::post(ws_.get_executor(), [self = shared_from_this(), frame = std::move(frame)]() mutable {
    self->Enqueue(std::move(frame), true);
  });
}

void WebSocketSession::Post(std::function<void()> task) {
  net::post(ws_.get_executor(), [self = shared_from_this(), task = std::move(task)] {
    if (!self->finished_) task();
  });
}

void WebSocketSession::PostAfter(std::chrono::milliseconds delay, std::function<void()> task) {
  auto timer = std::make_shared<net::steady_timer>(ws_.get_executor(), delay);
  // The timer holds the session only weakly: a finished connection is not kept alive by it.
  timer->async_wait([weak = weak_from_this(), timer, task = std::move(task)](beast::error_code ec) {
    auto self = weak.lock();
    if (ec || !self || self->finished_) return;
    task();
  });
}

void WebSocketSession::Enqueue(Frame frame, bool binary) {
  if (closing_ || finished_) return;
  if (queue_.Push(std::move(frame), binary)) frames_dropped_.fetch_add(1, std::memory_order_relaxed);
  if (open_ && !queue_.in_flight()) DoWrite();
}

void WebSocketSession::DoWrite() {
  const bool binary = queue_.front_is_binary();
  const Frame& frame = queue_.BeginWrite();
  ws_.binary(binary);
  if (!binary && !frame->empty() && frame->back() == ':') {
    // An open frame (see server/live/broadcaster.h): completed with this viewer's loss count.
    dropped_suffix_ = std::to_string(queue_.dropped()) + "}";
    const std::array<net::const_buffer, 2> parts = {net::buffer(*frame), net::buffer(dropped_suffix_)};
    ws_.async_write(parts, beast::bind_front_handler(&WebSocketSession::OnWrite, shared_from_this()));
    return;
  }
  ws_.async_write(net::buffer(*frame), beast::bind_front_handler(&WebSocketSession::OnWrite, shared_from_this()));
}

void WebSocketSession::OnWrite(beast::error_code ec, std::size_t /*bytes*/) {
  queue_.EndWrite();
  if (ec) return;  // the read side reports the broken connection and ends the session
  frames_sent_.fetch_add(1, std::memory_order_relaxed);
  last_activity_ = std::chrono::steady_clock::now();
  if (closing_) return DoClose();
  if (!queue_.empty()) return DoWrite();
  if (close_when_sent_) BeginClose(close_when_sent_code_);
}

void WebSocketSession::ArmIdleTimer() {
  idle_timer_.expires_at(last_activity_ + route_.idle_timeout);
  idle_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closing_ || self->finished_) return;
    // Traffic since the timer was set moved the deadline: wait for the new one.
    if (std::chrono::steady_clock::now() < self->last_activity_ + self->route_.idle_timeout) return self->ArmIdleTimer();
    self->BeginClose(websocket::close_code::going_away);
  });
}

void WebSocketSession::CloseWhenSentOnStrand(websocket::close_code code) {
  if (close_when_sent_) return;  // the first reason stands
  if (queue_.empty() && !queue_.in_flight() && open_) return BeginClose(code);
  close_when_sent_ = true;
  close_when_sent_code_ = code;
}

void WebSocketSession::CloseWhenSent() {
  net::post(ws_.get_executor(),
            [self = shared_from_this()] { self->CloseWhenSentOnStrand(websocket::close_code::normal); });
}

void WebSocketSession::Close() {
  net::post(ws_.get_executor(),
            [self = shared_from_this()] { self->BeginClose(websocket::close_code::normal); });
}

void WebSocketSession::Shutdown() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->open_ && !self->closing_ && self->route_.on_server_stop) {
      try {
        self->route_.on_server_stop(self);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "wmrlab websocket: on_server_stop failed: %s\n", e.what());
      }
      // Its frames may be posted (Send) rather than queued yet: close once they are written.
      net::post(self->ws_.get_executor(),
                [self] { self->CloseWhenSentOnStrand(websocket::close_code::going_away); });
      return;
    }
    self->BeginClose(websocket::close_code::going_away);
  });
}

void WebSocketSession::BeginClose(websocket::close_code code) {
  if (closing_ || finished_) return;
  closing_ = true;
  close_code_ = code;
  queue_.Clear();
  if (!open_) {
    // Handshake still running: there is no websocket to close politely; drop the connection.
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
    return;
  }
  // One write at a time: if a frame is in flight, OnWrite sends the close after it.
  if (!queue_.in_flight()) DoClose();
}

void WebSocketSession::DoClose() {
  if (close_sent_ || finished_) return;
  close_sent_ = true;
  // The pending read then completes with websocket::error::closed and ends the session.
  ws_.async_close(close_code_, [self = shared_from_this()](beast::error_code) {});
}

void WebSocketSession::Finished() {
  if (finished_) return;
  finished_ = true;
  open_ = false;
  queue_.Clear();
  idle_timer_.cancel();
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().close(ignored);
  if (route_.on_close) {
    try {
      route_.on_close(shared_from_this());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "wmrlab websocket: on_close failed: %s\n", e.what());
    }
  }
  Unregister();
}

}  // namespace wmrlab

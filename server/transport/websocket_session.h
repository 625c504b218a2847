#pragma once
// One WebSocket connection, upgraded from an HTTP session on the same port. Everything runs on
// the connection's strand; Send and Close may be called from any thread (they post). Outgoing
// frames wait in a BoundedFrameQueue (a slow viewer loses its oldest frames, counted in
// frames_dropped()); incoming text messages go to the route's on_message. Timeouts are Beast's
// suggested server settings (handshake and close timeouts) with keep-alive pings, so a dead peer
// is found within the idle timeout; a route with an idle_timeout also closes a connection on
// which no message went either way for that long (a forgotten tab on a queued run). Incoming
// messages are capped at `read_limit` bytes. Frames go out as text unless sent with SendBinary;
// incoming binary messages go to the route's on_binary_message (ignored when it has none). A
// route with a subprotocol answers the handshake with it (Sec-WebSocket-Protocol). When the server stops, the route's on_server_stop
// may queue last frames, and the "going away" close follows them. A frame whose text ends with ':' is an open JSON object (a
// broadcaster's sample frame ending in `"dropped":`): the session appends its own count of
// dropped frames and the closing brace as it writes it.
//
// Ownership: the session keeps itself alive while its connection is open (its pending
// operations own it). Routes must hold it as std::weak_ptr (a broadcaster's viewer list, say):
// a session must not outlive the HttpServer whose io_context its stream belongs to, and
// on_close is the moment to forget it.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "server/common/beast.h"

#include "server/common/http_types.h"
#include "server/transport/frame_queue.h"
#include "server/transport/router.h"
#include "server/transport/session_registry.h"

namespace wmrlab {

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession>, public StoppableSession {
 public:
  WebSocketSession(boost::beast::tcp_stream&& stream, std::shared_ptr<const Router> router,
                   const WebSocketRoute& route, std::map<std::string, std::string> path_params,
                   std::shared_ptr<SessionRegistry> registry, std::size_t queue_frames, std::size_t read_limit);
  ~WebSocketSession() override;

  // Completes the handshake for `request` (the upgrade request already read).
  void Start(Request request);

  // Thread-safe: queues a text frame.
  void Send(Frame frame);
  void Send(std::string text) { Send(std::make_shared<const std::string>(std::move(text))); }
  // Thread-safe: queues a binary frame (same queue, same drop counting).
  void SendBinary(Frame frame);
  // Thread-safe: runs `task` on the connection's strand (where the route's callbacks run), at
  // once or after `delay`; not at all once the connection has finished.
  void Post(std::function<void()> task);
  void PostAfter(std::chrono::milliseconds delay, std::function<void()> task);
  // Thread-safe: closes with a normal-closure frame after the frame in flight.
  void Close();
  void Shutdown() override;  // on_server_stop, then closes with "going away" after its frames
  // Thread-safe: closes normally once every frame queued before the call has been written.
  void CloseWhenSent();

  const std::map<std::string, std::string>& path_params() const { return path_params_; }
  std::uint64_t frames_sent() const { return frames_sent_.load(std::memory_order_relaxed); }
  std::uint64_t frames_dropped() const { return frames_dropped_.load(std::memory_order_relaxed); }

  // Owned by the route (e.g. its subscription to a run); touched only on the strand.
  std::shared_ptr<void> route_state;
  // This connection's place under the server's connection caps (server/transport/session_registry.h),
  // handed on by the HTTP session it was upgraded from; freed with the session.
  std::shared_ptr<const void> connection_slot;

 private:
  void OnAccept(boost::beast::error_code ec);
  void DoRead();
  void OnRead(boost::beast::error_code ec, std::size_t bytes);
  void Enqueue(Frame frame, bool binary);
  void DoWrite();
  void OnWrite(boost::beast::error_code ec, std::size_t bytes);
  void BeginClose(boost::beast::websocket::close_code code);
  void DoClose();
  void Finished();
  void Unregister();
  void ArmIdleTimer();
  void CloseWhenSentOnStrand(boost::beast::websocket::close_code code);

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  std::shared_ptr<const Router> router_;  // keeps `route_` alive
  const WebSocketRoute& route_;
  std::map<std::string, std::string> path_params_;
  std::shared_ptr<SessionRegistry> registry_;
  std::uint64_t registry_id_ = 0;
  std::size_t read_limit_;

  boost::beast::flat_buffer read_buffer_;
  BoundedFrameQueue queue_;
  bool open_ = false;     // handshake done, not yet closing
  bool closing_ = false;  // a close was asked for
  bool close_sent_ = false;
  bool finished_ = false;
  bool close_when_sent_ = false;
  boost::beast::websocket::close_code close_when_sent_code_ = boost::beast::websocket::close_code::normal;
  boost::asio::steady_timer idle_timer_;
  std::chrono::steady_clock::time_point last_activity_;  // a message written or read
  std::string dropped_suffix_;  // of the open frame in flight
  boost::beast::websocket::close_code close_code_ = boost::beast::websocket::close_code::normal;
  std::atomic<std::uint64_t> frames_sent_{0};
  std::atomic<std::uint64_t> frames_dropped_{0};
};

}  // namespace wmrlab

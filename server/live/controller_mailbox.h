#pragma once
// The server's end of an external controller that connects over the WebSocket
// /ws/runs/{id}/control (server/api/controller_socket.cc): the run manager makes one mailbox per
// such run when it is submitted, the socket's callbacks (I/O threads) attach one peer, deliver
// its messages and detach it, and the run's worker talks to it through Link(), a ControllerLink
// (controllers/external/controller_link.h) that waits on the mailbox with the tick's deadline.
// One controller per run: a second Attach is refused, and so is one after the first left (the
// run has then ended controller_failed "disconnected"). Knows no socket: the peer is two
// callbacks, so live/ stays below transport.

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "controllers/external/controller_link.h"

namespace wmrlab {

class ControllerMailbox : public std::enable_shared_from_this<ControllerMailbox> {
 public:
  struct Peer {
    std::function<void(std::string)> send;  // thread-safe: queues a text frame
    std::function<void()> close;            // thread-safe: closes once the queued frames are out
  };
  enum class AttachResult { kAttached, kTaken, kClosed };

  // I/O side. `who` identifies the connection (its session), for Deliver and Detach.
  AttachResult Attach(const void* who, Peer peer);
  void Deliver(const void* who, std::string message);
  void Detach(const void* who);
  bool taken() const;  // a controller is or was attached

  // Worker side: the link the run's external controller opens (once).
  std::unique_ptr<ControllerLink> Link();
  // The run has ended: the peer (if any) is closed after its last frames, no one may attach.
  void Close();

 private:
  friend class MailboxLink;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<std::string> inbox_;
  const void* peer_id_ = nullptr;
  Peer peer_;
  bool taken_ = false;     // attached at some point
  bool detached_ = false;  // and left since
  bool closed_ = false;
};

}  // namespace wmrlab

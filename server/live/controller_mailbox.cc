#include "server/live/controller_mailbox.h"

#include <algorithm>
#include <utility>

namespace wmrlab {

// The run's side of the mailbox, as a ControllerLink.
class MailboxLink final : public ControllerLink {
 public:
  explicit MailboxLink(std::shared_ptr<ControllerMailbox> mailbox) : mailbox_(std::move(mailbox)) {}
  ~MailboxLink() override { Close(); }

  bool Send(std::string_view message, Clock::time_point /*deadline*/) override {
    std::function<void(std::string)> send;
    {
      std::lock_guard<std::mutex> lock(mailbox_->mutex_);
      if (!mailbox_->taken_ || mailbox_->detached_ || mailbox_->closed_) return false;
      send = mailbox_->peer_.send;
    }
    send(std::string(message));  // queued on the socket's strand: never blocks the run
    return true;
  }

  Received Receive(std::string& message, Clock::time_point deadline, const std::atomic<bool>& cancel) override {
    std::unique_lock<std::mutex> lock(mailbox_->mutex_);
    for (;;) {
      if (!mailbox_->inbox_.empty()) {
        message = std::move(mailbox_->inbox_.front());
        mailbox_->inbox_.pop_front();
        return Received::kMessage;
      }
      if (mailbox_->detached_ || mailbox_->closed_) return Received::kClosed;
      if (cancel.load(std::memory_order_relaxed)) return Received::kCancelled;
      const auto now = Clock::now();
      if (now >= deadline) return Received::kTimeout;
      // Short waits, so that a stop request is seen within 50 ms.
      mailbox_->arrived_.wait_until(lock, std::min(deadline, now + std::chrono::milliseconds{50}));
    }
  }

  void Close() override { mailbox_->Close(); }

  std::string closed_reason() const override {
    std::lock_guard<std::mutex> lock(mailbox_->mutex_);
    if (mailbox_->detached_) return "its WebSocket closed";
    if (mailbox_->closed_) return "closed by the server";
    return {};
  }
  std::string description() const override { return "WebSocket /ws/runs/{id}/control"; }

 private:
  std::shared_ptr<ControllerMailbox> mailbox_;
};

ControllerMailbox::AttachResult ControllerMailbox::Attach(const void* who, Peer peer) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return AttachResult::kClosed;
  if (taken_) return AttachResult::kTaken;
  taken_ = true;
  peer_id_ = who;
  peer_ = std::move(peer);
  return AttachResult::kAttached;
}

void ControllerMailbox::Deliver(const void* who, std::string message) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!taken_ || who != peer_id_ || detached_ || closed_) return;
    // Lock-step: a controller has one answer in flight; a flood is not buffered without bound.
    if (inbox_.size() >= 64) return;
    inbox_.push_back(std::move(message));
  }
  arrived_.notify_all();
}

void ControllerMailbox::Detach(const void* who) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!taken_ || who != peer_id_) return;
    detached_ = true;
    peer_ = {};
  }
  arrived_.notify_all();
}

bool ControllerMailbox::taken() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return taken_;
}

std::unique_ptr<ControllerLink> ControllerMailbox::Link() { return std::make_unique<MailboxLink>(shared_from_this()); }

void ControllerMailbox::Close() {
  std::function<void()> close;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return;
    closed_ = true;
    if (taken_ && !detached_) close = peer_.close;
  }
  arrived_.notify_all();
  if (close) close();
}

}  // namespace wmrlab

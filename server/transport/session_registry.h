#pragma once
// The server's list of live connections, so that a graceful stop can close each one (HTTP:
// after the response being written; WebSocket: with a close frame "going away") and know when
// the last has gone. And the caps on how many may live at once (ConnectionLimiter), in all and
// per client address, so that idle viewers cannot hold every file descriptor.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace wmrlab {

class StoppableSession {
 public:
  virtual ~StoppableSession() = default;
  // Thread-safe: begin closing (posts onto the session's strand).
  virtual void Shutdown() = 0;
};

class SessionRegistry {
 public:
  // Returns the session's id, or 0 when the server is stopping (the caller closes at once).
  std::uint64_t Add(std::weak_ptr<StoppableSession> session);
  // Called from the session's destructor.
  void Remove(std::uint64_t id);
  // Marks the registry stopping, asks every live session to shut down, and calls `on_empty`
  // once no session remains (at once if none is live). Later calls do nothing.
  void StopAll(std::function<void()> on_empty);
  std::size_t size() const;
  bool stopping() const;
  // Drops StopAll's on_empty callback: the server's I/O loop is gone, and sessions its
  // destruction releases must not post to it (HttpServer's destructor).
  void ForgetOnEmpty();

 private:
  mutable std::mutex mutex_;
  std::map<std::uint64_t, std::weak_ptr<StoppableSession>> sessions_;
  std::uint64_t next_id_ = 1;
  bool stopping_ = false;
  std::function<void()> on_empty_;
};

// Live connections against two caps: all of them, and those of one client address. A
// connection holds its slot from accept to close (an HTTP session hands it on to the WebSocket
// session it upgrades to); dropping the slot frees it.
class ConnectionLimiter {
 public:
  ConnectionLimiter(std::size_t max_total, std::size_t max_per_client);

  struct Admission {
    std::shared_ptr<const void> slot;  // null when refused
    std::string refusal;               // why, naming the cap ("" when admitted)
  };
  // Thread-safe.
  Admission TryAcquire(const std::string& client_address);

  std::size_t live() const;
  std::size_t live_for(const std::string& client_address) const;
  std::size_t max_total() const { return max_total_; }
  std::size_t max_per_client() const { return max_per_client_; }

  struct Counts;  // shared by the limiter and its slots (defined in session_registry.cc)

 private:
  const std::size_t max_total_;
  const std::size_t max_per_client_;
  std::shared_ptr<Counts> counts_;  // shared with the slots, which may outlive the limiter
};

}  // namespace wmrlab

#pragma once
// The server's list of live connections, so that a graceful stop can close each one (HTTP:
// after the response being written; WebSocket: with a close frame "going away") and know when
// the last has gone.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>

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

 private:
  mutable std::mutex mutex_;
  std::map<std::uint64_t, std::weak_ptr<StoppableSession>> sessions_;
  std::uint64_t next_id_ = 1;
  bool stopping_ = false;
  std::function<void()> on_empty_;
};

}  // namespace wmrlab

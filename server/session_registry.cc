#include "server/session_registry.h"

#include <vector>

namespace wmrlab {

std::uint64_t SessionRegistry::Add(std::weak_ptr<StoppableSession> session) {
  std::lock_guard lock(mutex_);
  if (stopping_) return 0;
  const std::uint64_t id = next_id_++;
  sessions_.emplace(id, std::move(session));
  return id;
}

void SessionRegistry::Remove(std::uint64_t id) {
  std::function<void()> notify;
  {
    std::lock_guard lock(mutex_);
    if (sessions_.erase(id) == 0) return;
    if (stopping_ && sessions_.empty() && on_empty_) notify = std::move(on_empty_);
  }
  if (notify) notify();
}

void SessionRegistry::StopAll(std::function<void()> on_empty) {
  std::vector<std::shared_ptr<StoppableSession>> live;
  std::function<void()> notify;
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    for (auto& [id, weak] : sessions_)
      if (auto session = weak.lock()) live.push_back(std::move(session));
    if (sessions_.empty()) notify = std::move(on_empty);
    else on_empty_ = std::move(on_empty);
  }
  for (auto& session : live) session->Shutdown();
  // `live` is released here: a session whose last owner this was is destroyed and removes itself.
  live.clear();
  if (notify) notify();
}

std::size_t SessionRegistry::size() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

bool SessionRegistry::stopping() const {
  std::lock_guard lock(mutex_);
  return stopping_;
}

}  // namespace wmrlab

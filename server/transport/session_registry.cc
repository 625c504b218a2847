#include "server/transport/session_registry.h"

#include <unordered_map>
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

void SessionRegistry::ForgetOnEmpty() {
  std::lock_guard lock(mutex_);
  on_empty_ = nullptr;
}

std::size_t SessionRegistry::size() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

bool SessionRegistry::stopping() const {
  std::lock_guard lock(mutex_);
  return stopping_;
}

struct ConnectionLimiter::Counts {
  std::mutex mutex;
  std::size_t total = 0;
  std::unordered_map<std::string, std::size_t> per_client;
};

namespace {

// Gives its connection's place back when the connection's last owner lets go of it.
class ConnectionSlot {
 public:
  ConnectionSlot(std::shared_ptr<ConnectionLimiter::Counts> counts, std::string client)
      : counts_(std::move(counts)), client_(std::move(client)) {}
  ~ConnectionSlot() {
    std::lock_guard lock(counts_->mutex);
    --counts_->total;
    auto it = counts_->per_client.find(client_);
    if (it != counts_->per_client.end() && --it->second == 0) counts_->per_client.erase(it);
  }
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;

 private:
  std::shared_ptr<ConnectionLimiter::Counts> counts_;
  std::string client_;
};

}  // namespace

ConnectionLimiter::ConnectionLimiter(std::size_t max_total, std::size_t max_per_client)
    : max_total_(max_total), max_per_client_(max_per_client), counts_(std::make_shared<Counts>()) {}

ConnectionLimiter::Admission ConnectionLimiter::TryAcquire(const std::string& client_address) {
  {
    std::lock_guard lock(counts_->mutex);
    if (counts_->total >= max_total_)
      return {nullptr, "the server holds its maximum of " + std::to_string(max_total_) + " connections"};
    std::size_t& mine = counts_->per_client[client_address];
    if (mine >= max_per_client_) {
      if (mine == 0) counts_->per_client.erase(client_address);
      return {nullptr, "client " + client_address + " holds its maximum of " + std::to_string(max_per_client_) +
                           " connections"};
    }
    ++mine;
    ++counts_->total;
  }
  return {std::make_shared<const ConnectionSlot>(counts_, client_address), ""};
}

std::size_t ConnectionLimiter::live() const {
  std::lock_guard lock(counts_->mutex);
  return counts_->total;
}

std::size_t ConnectionLimiter::live_for(const std::string& client_address) const {
  std::lock_guard lock(counts_->mutex);
  auto it = counts_->per_client.find(client_address);
  return it == counts_->per_client.end() ? 0 : it->second;
}

}  // namespace wmrlab

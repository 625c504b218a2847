#include "server/api/end_waiters.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "server/api/api_routes.h"
#include "server/api/request_parts.h"
#include "server/common/json_response.h"
#include "server/research/batch_manager.h"
#include "server/research/tuning_manager.h"
#include "server/transport/parked_response.h"

namespace wmrlab {

std::uint64_t EndWaiters::Add(EndKind kind, std::int64_t id, Wake wake) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::uint64_t ticket = next_ticket_++;
  waiters_[{kind, id}][ticket] = std::move(wake);
  tickets_[ticket] = {kind, id};
  return ticket;
}

void EndWaiters::Remove(std::uint64_t ticket) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = tickets_.find(ticket);
  if (it == tickets_.end()) return;
  auto waiters = waiters_.find(it->second);
  if (waiters != waiters_.end()) {
    waiters->second.erase(ticket);
    if (waiters->second.empty()) waiters_.erase(waiters);
  }
  tickets_.erase(it);
}

void EndWaiters::Notify(EndKind kind, std::int64_t id) {
  std::map<std::uint64_t, Wake> woken;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = waiters_.find({kind, id});
    if (it == waiters_.end()) return;
    woken.swap(it->second);
    waiters_.erase(it);
    for (const auto& [ticket, wake] : woken) tickets_.erase(ticket);
  }
  for (auto& [ticket, wake] : woken) wake();  // outside the lock: a wake-up may Remove
}

std::size_t EndWaiters::waiting() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return tickets_.size();
}

void ConnectEndWaiters(const ApiContext& context) {
  std::shared_ptr<EndWaiters> waiters = context.end_waiters;
  if (!waiters) return;
  if (context.runs)
    context.runs->AddFinishedListener([waiters](std::int64_t id, const std::string&) { waiters->Notify(EndKind::kRun, id); });
  if (context.batches)
    context.batches->AddEndedListener([waiters](std::int64_t id) { waiters->Notify(EndKind::kBatch, id); });
  if (context.tunings)
    context.tunings->AddEndedListener([waiters](std::int64_t id) { waiters->Notify(EndKind::kTuning, id); });
}

std::optional<double> WaitSeconds(const RouteRequest& request) {
  const std::optional<double> seconds = OptionalFinite(request, "wait");
  if (seconds && (*seconds < 0 || *seconds > kMaxWaitSeconds))
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "wait must be between 0 and 300 seconds, got " + Quoted(*request.Query("wait")), "wait",
                   "wait=S answers when the object has ended or after S seconds, whichever comes first");
  return seconds;
}

namespace {

// One parked GET: registered with EndWaiters from construction (before the last "has it ended?"
// check), so that an end at any moment after that wakes it.
class EndWait final : public ParkedResponse {
 public:
  EndWait(std::shared_ptr<EndWaiters> waiters, EndKind kind, std::int64_t id, double seconds,
          std::function<Response()> answer)
      : waiters_(std::move(waiters)),
        answer_(std::move(answer)),
        deadline_(std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds))) {
    ticket_ = waiters_->Add(kind, id, [state = state_] { state->Wake(); });
  }
  ~EndWait() override { Disarm(); }

  void Arm(std::function<void()> wake) override { state_->Arm(std::move(wake)); }
  void Disarm() override {
    if (ticket_ != 0) waiters_->Remove(std::exchange(ticket_, 0));
  }
  Response Answer() override {
    try {
      return answer_();
    } catch (const ApiError& e) {
      return ErrorResponse(e);
    } catch (const std::exception& e) {
      return ErrorResponse(http::status::internal_server_error, "internal", e.what());
    }
  }
  std::chrono::steady_clock::time_point deadline() const override { return deadline_; }

 private:
  // A wake-up may come before the session arms (the end raced the handler): it is kept.
  struct State {
    std::mutex mutex;
    bool woken = false;
    std::function<void()> wake;
    void Wake() {
      std::function<void()> call;
      {
        std::lock_guard<std::mutex> lock(mutex);
        woken = true;
        call = std::move(wake);
      }
      if (call) call();
    }
    void Arm(std::function<void()> armed) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (!woken) {
          wake = std::move(armed);
          return;
        }
      }
      armed();
    }
  };
  std::shared_ptr<EndWaiters> waiters_;
  std::function<Response()> answer_;
  std::chrono::steady_clock::time_point deadline_;
  std::shared_ptr<State> state_ = std::make_shared<State>();
  std::uint64_t ticket_ = 0;
};

}  // namespace

Response AnswerWhenEnded(const ApiContext& context, const RouteRequest& request, EndKind kind, std::int64_t id,
                         std::function<bool()> ended, std::function<Response()> answer) {
  const std::optional<double> seconds = WaitSeconds(request);
  if (!seconds || *seconds <= 0 || request.http.method() != http::verb::get || !context.end_waiters) return answer();
  auto wait = std::make_shared<EndWait>(context.end_waiters, kind, id, *seconds, std::move(answer));
  if (ended()) {
    wait->Disarm();
    return wait->Answer();
  }
  return ParkOrWait(std::move(wait));
}

}  // namespace wmrlab

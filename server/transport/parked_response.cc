#include "server/transport/parked_response.h"

#include <condition_variable>
#include <mutex>

namespace wmrlab {
namespace {

thread_local ParkedResponseScope* current_scope = nullptr;

}  // namespace

ParkedResponseScope::ParkedResponseScope() { current_scope = this; }

ParkedResponseScope::~ParkedResponseScope() {
  if (current_scope == this) current_scope = nullptr;
}

std::shared_ptr<ParkedResponse> ParkedResponseScope::TakeParked() { return std::move(parked_); }

Response ParkOrWait(std::shared_ptr<ParkedResponse> parked) {
  if (current_scope) {
    current_scope->parked_ = std::move(parked);
    return Response{};
  }
  struct Signal {
    std::mutex mutex;
    std::condition_variable changed;
    bool woken = false;
  };
  auto signal = std::make_shared<Signal>();  // shared: a late wake-up finds it alive
  parked->Arm([signal] {
    {
      std::lock_guard<std::mutex> lock(signal->mutex);
      signal->woken = true;
    }
    signal->changed.notify_all();
  });
  {
    std::unique_lock<std::mutex> lock(signal->mutex);
    signal->changed.wait_until(lock, parked->deadline(), [&] { return signal->woken; });
  }
  parked->Disarm();
  return parked->Answer();
}

}  // namespace wmrlab

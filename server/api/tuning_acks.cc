#include "server/api/tuning_acks.h"

#include <limits>

namespace wmrlab {

using json = nlohmann::json;

void TuningAcks::Expect(const json& request_id, const json& params) {
  std::lock_guard<std::mutex> lock(mutex_);
  waiting_.push_back({request_id, params});
  waiting_count_.store(waiting_.size(), std::memory_order_relaxed);
}

void TuningAcks::Forget(const json& request_id, const json& params) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = waiting_.end(); it != waiting_.begin();) {
    --it;
    if (it->request_id == request_id && it->params == params) {
      waiting_.erase(it);
      break;
    }
  }
  waiting_count_.store(waiting_.size(), std::memory_order_relaxed);
}

std::vector<TuningAcks::Resolved> TuningAcks::Seen(std::string_view frame) {
  std::vector<Resolved> resolved;
  if (waiting() == 0) return resolved;
  // Sample frames, by far the most, are neither: two substring tests, no parse.
  const bool change = frame.find("\"kind\":\"params_changed\"") != std::string_view::npos;
  const bool status = !change && frame.find("\"type\":\"status\"") != std::string_view::npos &&
                      frame.find("\"type\":\"sample\"") == std::string_view::npos;
  if (!change && !status) return resolved;
  const json parsed = json::parse(frame.begin(), frame.end(), nullptr, /*allow_exceptions=*/false);
  if (!parsed.is_object()) return resolved;
  std::lock_guard<std::mutex> lock(mutex_);
  if (status && parsed.value("type", "") == "status") {
    for (Pending& pending : waiting_)
      resolved.push_back({std::move(pending.request_id), std::move(pending.params), std::numeric_limits<double>::quiet_NaN()});
    waiting_.clear();
  } else if (change && parsed.value("type", "") == "event" && parsed.contains("data") && parsed["data"].is_object() &&
             parsed["data"].contains("params") && parsed.contains("t") && parsed["t"].is_number()) {
    const json& params = parsed["data"]["params"];
    for (auto it = waiting_.begin(); it != waiting_.end(); ++it) {
      if (it->params != params) continue;
      resolved.push_back({std::move(it->request_id), std::move(it->params), parsed["t"].get<double>()});
      waiting_.erase(it);
      break;
    }
  }
  waiting_count_.store(waiting_.size(), std::memory_order_relaxed);
  return resolved;
}

}  // namespace wmrlab

#pragma once
// The live tuning acks of one viewer of /ws/runs/{id} (server/api/run_viewer.cc): a set_params
// the run accepted is answered once the control tick that applies it has run, with that tick's
// simulated time ("applied at t = ... s" in the dashboard's tuning panel). The change's
// params_changed event frame, on its way to the viewer, says when: its "params" are the ones the
// viewer sent (FIFO among equal ones). The run's final status frame resolves what is still
// waiting, with no time (the run ended before the change took effect).

#include <atomic>
#include <cstddef>
#include <deque>
#include <mutex>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace wmrlab {

class TuningAcks {
 public:
  struct Resolved {
    nlohmann::json request_id;
    nlohmann::json params;
    double t = 0;  // simulated s; NaN: the run ended first
  };

  // I/O thread, before the change is requested, so that the tick applying it cannot come first.
  void Expect(const nlohmann::json& request_id, const nlohmann::json& params);
  // The change was refused (or the run not running): no ack will come for it.
  void Forget(const nlohmann::json& request_id, const nlohmann::json& params);
  // Whichever thread sends the viewer a frame, before it is sent: the changes it resolves.
  std::vector<Resolved> Seen(std::string_view frame);
  std::size_t waiting() const { return waiting_count_.load(std::memory_order_relaxed); }

 private:
  struct Pending {
    nlohmann::json request_id;
    nlohmann::json params;
  };
  std::mutex mutex_;
  std::deque<Pending> waiting_;
  std::atomic<std::size_t> waiting_count_{0};
};

}  // namespace wmrlab

#pragma once
// Sinks receive what a run records. The simulation thread calls them synchronously, so a sink
// must never block: the store writer and the WebSocket broadcaster copy the sample into their
// own bounded queue and return (the simulation thread never touches a socket or SQLite).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/run_status.h"

namespace wmrlab {

// Names of the recorded channels, in the order of Sample::values, with their SI units ("m",
// "rad", "m/s", "rad/s", "N·m", "N", "s", "1" for a dimensionless value, "" where unknown).
// A layout made without units (units empty) is read as all unknown.
struct ChannelLayout {
  std::vector<std::string> names;
  std::vector<std::string> units = {};  // one per name, or empty
  int IndexOf(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return static_cast<int>(i);
    return -1;
  }
};

struct Sample {
  std::uint64_t seq = 0;          // 0, 1, 2, ... over the recorded samples
  double t = 0;                   // s
  std::span<const double> values;  // one per ChannelLayout name; t is values[0]
  // The MPC's predicted horizon at the latest control tick (world poses), empty when none.
  std::span<const Eigen::Vector3d> predicted_poses;
};

// Something that happened during a run: a live parameter change applied, a solver failure...
struct RunEvent {
  double t = 0;
  std::string kind;     // "params_changed", "solver_failed", "status", ...
  nlohmann::json data;  // kind-specific details
};

struct RunOutcome {
  RunStatus status = RunStatus::kFinished;
  std::string message;
  double end_time = 0;       // simulated seconds reached
  std::uint64_t steps = 0;   // integration steps taken
  std::uint64_t samples = 0; // samples recorded
  double wall_seconds = 0;
  nlohmann::json metrics;    // see sim/metrics.h
};

class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void OnStart(const ChannelLayout& layout) { (void)layout; }
  virtual void OnSample(const Sample& sample) = 0;
  virtual void OnEvent(const RunEvent& event) { (void)event; }
  virtual void OnFinish(const RunOutcome& outcome) { (void)outcome; }
};

}  // namespace wmrlab

#pragma once
// The settings of one run that the simulation loop itself reads: how long and how fine it
// integrates, which noise streams it draws, how fast it paces, what it records and which error
// bands count as settled. One struct, shared: a Scenario is these settings plus its components
// (sim/scenario.h says how each is read from JSON and bounded), and the Simulation takes them as
// they are (sim/simulator.h), so a setting added here reaches the loop without another copy.

#include <cstdint>
#include <string>
#include <vector>

namespace wmrlab {

struct RecordSpec {
  double rate = 0.0;                  // Hz; 0 = one sample per control tick
  std::vector<std::string> channels;  // empty = every channel of the layout
  bool operator==(const RecordSpec&) const = default;
};

// Options of the run's metrics (sim/metrics.h): a window that starts later than t = 0 (issue 16,
// paper 003's "e_max after the start transient") and the paper's Σ/T reading of its statistics.
struct MetricOptions {
  double start_time = 0.0;     // s; > 0 adds every error channel's statistics over t >= start_time
  double sample_period = 0.0;  // s; > 0 adds Σ_k e_k / T and Σ_k e_k² / T over samples of this period
  bool operator==(const MetricOptions&) const = default;
};

struct RunSettings {
  double duration = 30.0;        // simulated seconds
  double dt = 1e-3;              // integration step, s
  std::uint64_t seed = 1;        // drives every noise stream of the run
  double realtime_factor = 0.0;  // simulated s per wall s; 0 = as fast as possible
  RecordSpec record;
  // The band |e| must stay within for the metrics' settling_time, one per error channel in the
  // order x_e [m], y_e [m], theta_e [rad], position_error [m], then the plant's tracking errors
  // (Plant::tracking_error_names); a channel past the end of the list gets 0.05.
  std::vector<double> settling_bands = {0.05, 0.05, 0.05, 0.05};
  MetricOptions metric_options;

  bool operator==(const RunSettings&) const = default;
};

}  // namespace wmrlab

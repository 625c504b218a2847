#pragma once
// The simulation loop: integrates the plant with fixed-step RK4 at dt, calls the controller at
// its own period with a zero-order hold between calls, paces to a real-time factor (0 = as fast
// as possible), hands every recorded Sample to the sinks, and ends with a RunStatus. One loop
// serves live viewing (paced) and batch runs. It reads its settings from RunSettings, the
// struct a Scenario carries (sim/run_settings.h), and lays out its channels from one table
// (name, unit, source), so the names and the values of a sample cannot drift apart.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/controller.h"
#include "sim/disturbance.h"
#include "sim/integrator.h"
#include "sim/metrics.h"
#include "sim/plant.h"
#include "sim/reference.h"
#include "sim/run_settings.h"
#include "sim/sink.h"

namespace wmrlab {

class Simulation {
 public:
  Simulation(std::unique_ptr<Plant> plant, std::unique_ptr<Reference> reference,
             std::unique_ptr<Controller> controller, std::vector<std::unique_ptr<Disturbance>> disturbances,
             SensorNoise sensor_noise, RunSettings settings);
  ~Simulation();

  // Channel names of the recorded samples: t, the plant state, the inputs u0.., the reference
  // (x_ref, y_ref, theta_ref, v_ref, omega_ref), the errors (x_e, y_e, theta_e), the plant's
  // tracking errors and reference values (Plant::tracking_error_names, tracking_reference_names),
  // the controller's diagnostics and, for solver-based controllers, solve_us, solver_iterations,
  // solver_status, solver_cost, solver_violation, solver_failed, then the plant's outputs
  // (Plant::output_names). Filtered by record.channels. Each name comes with its unit
  // (Plant::channel_units, Controller::diagnostic_channels and solver_units; "" where they
  // say none).
  const ChannelLayout& layout() const { return layout_; }
  const Plant& plant() const { return *plant_; }
  const Controller& controller() const { return *controller_; }
  // For the code that prepares a run and must hand its controller what only it knows (an
  // external controller's transport: controllers/external/external_controller.h), before Run.
  Controller& controller() { return *controller_; }
  const RunSettings& settings() const { return settings_; }

  // Runs to the end (or stop, or divergence). Call once. Controller::Start comes first; when
  // the controller declares its diagnostics only then, layout() is final once Run has begun.
  RunOutcome Run(std::span<SampleSink* const> sinks);

  // Thread-safe: ends the run within one integration step.
  void RequestStop() { stop_requested_.store(true, std::memory_order_relaxed); }

  // Thread-safe: validates now; a valid change is applied at the next control tick and recorded
  // as a "params_changed" event with the time it took effect. Returns the issues (empty = accepted).
  ValidationIssues RequestParameterChange(const nlohmann::json& changes);

  // Call before Run: changes to apply at given times, as a stored run's "params_changed" events
  // record them (event replay). Each is applied at the first control tick at or after its time
  // (within half a step, so a time recorded as step * dt lands on that very step), before the
  // controller computes, exactly as a live change is, and is recorded as the same event. The
  // changes are validated here; the issues name /changes/<i>/params. Empty = accepted.
  struct TimedChange {
    double t = 0;
    nlohmann::json params;
  };
  ValidationIssues ScheduleParameterChanges(std::vector<TimedChange> changes);

  // Simulated time reached so far (thread-safe, for progress reports).
  double progress_time() const { return progress_time_.load(std::memory_order_relaxed); }

 private:
  // One row of the channel table: channels with their units and the source of their values,
  // which `fill` writes for the current step into `out` (one value per name).
  struct ChannelGroup {
    std::vector<std::string> names;
    std::vector<std::string> units;
    std::function<void(std::span<double> out)> fill;
  };
  struct Loop;  // the state of one Run: its cadences, metrics, step and time

  void BuildChannelTable();
  void BuildLayout();
  bool CanStart(RunOutcome& outcome);
  bool StartController(RunOutcome& outcome, std::optional<RunEvent>& event);  // false: it could not start
  void RunSteps(Loop& loop, RunOutcome& outcome);  // the loop itself, to its end
  Loop StartLoop(std::span<SampleSink* const> sinks, bool controller_started);
  void ApplyParameterChanges(const Loop& loop);
  bool ControlTick(Loop& loop, RunOutcome& outcome);  // false: the controller failed
  void AccumulateMetrics(Loop& loop);
  void RecordSample(const Loop& loop, RunOutcome& outcome);
  bool Advance(Loop& loop, RunOutcome& outcome);  // false: the state diverged
  void Pace(const Loop& loop) const;
  void Integrate(double t, double dt);
  void FillChannels();

  std::unique_ptr<Plant> plant_;
  std::unique_ptr<Reference> reference_;
  std::unique_ptr<Controller> controller_;
  std::vector<std::unique_ptr<Disturbance>> disturbances_;
  SensorNoise sensor_noise_;
  RunSettings settings_;
  std::vector<ChannelSpec> diagnostics_;  // the controller's, read at construction (again after its Start when it says they changed)

  std::vector<ChannelGroup> channels_;  // the channel table, in layout order
  ChannelLayout layout_;
  std::vector<int> recorded_index_;  // layout position -> index into all_values_
  std::vector<double> all_values_;   // every channel of the table, in table order
  std::vector<double> recorded_values_;
  std::vector<double> tracking_;     // Plant::Tracking of the current step: its errors, then its reference values
  std::vector<double> step_errors_;  // the pose errors, then the plant's tracking errors, for the metrics
  std::vector<double> outputs_;         // the plant's Outputs() at the current step
  std::vector<double> metric_outputs_;  // outputs_ then the controller's diagnostics, for the metrics

  // Loop state, preallocated.
  double t_ = 0.0;  // time of the current step, s
  Eigen::VectorXd x_, u_;
  Rk4Workspace rk4_;
  PlantDisturbance disturbance_;
  ControllerOutput output_;
  Observation observation_;
  ReferencePoint reference_point_;

  std::atomic<bool> stop_requested_{false};
  std::atomic<double> progress_time_{0.0};
  std::mutex pending_mutex_;
  std::vector<nlohmann::json> pending_changes_;
  std::atomic<bool> has_pending_{false};
  std::vector<TimedChange> scheduled_changes_;  // sorted by t; consumed in order
  std::size_t next_scheduled_ = 0;
  bool ran_ = false;
};

}  // namespace wmrlab

#include "sim/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

namespace wmrlab {

namespace {
constexpr std::size_t kErrorChannels = 4;  // x_e, y_e, θ_e, ‖[x_e, y_e]‖, before the plant's tracking errors

std::vector<std::string> ErrorNames() { return {"x_e", "y_e", "theta_e", "position_error"}; }

template <typename Vector>
void CopyInto(const Vector& values, std::span<double> out) {
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = values[static_cast<decltype(values.size())>(i)];
}

std::vector<std::string> Concatenated(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// `units` padded with "" (unknown) to one per name.
std::vector<std::string> UnitsFor(const std::vector<std::string>& names, std::vector<std::string> units) {
  units.resize(names.size());
  return units;
}

std::vector<std::string> NamesOf(const std::vector<ChannelSpec>& channels) {
  std::vector<std::string> names;
  for (const ChannelSpec& channel : channels) names.push_back(channel.name);
  return names;
}

// A controller that gave up: timed out, failed, or (an external one waiting when the run was
// stopped) a stop, not a failure.
void EndedByController(bool stop_requested, bool timed_out, const std::string& message, const char* fallback,
                       RunOutcome& outcome) {
  if (stop_requested) {
    outcome.status = RunStatus::kStopped;
    outcome.message = "stop requested";
    return;
  }
  outcome.status = timed_out ? RunStatus::kControllerTimeout : RunStatus::kControllerFailed;
  outcome.message = message.empty() ? fallback : message;
}

std::vector<std::string> UnitsOf(const std::vector<ChannelSpec>& channels) {
  std::vector<std::string> units;
  for (const ChannelSpec& channel : channels) units.push_back(channel.unit);
  return units;
}
}  // namespace

Simulation::Simulation(std::unique_ptr<Plant> plant, std::unique_ptr<Reference> reference,
                       std::unique_ptr<Controller> controller, std::vector<std::unique_ptr<Disturbance>> disturbances,
                       SensorNoise sensor_noise, RunSettings settings)
    : plant_(std::move(plant)),
      reference_(std::move(reference)),
      controller_(std::move(controller)),
      disturbances_(std::move(disturbances)),
      sensor_noise_(sensor_noise),
      settings_(std::move(settings)),
      diagnostics_(controller_->diagnostic_channels()) {
  BuildChannelTable();
  BuildLayout();
}

Simulation::~Simulation() = default;

// The one list of what a sample holds. Each row reads the loop state of the current step
// (t_, x_, u_, reference_point_, step_errors_, tracking_, output_, outputs_), all filled before
// a sample is recorded.
void Simulation::BuildChannelTable() {
  const PlantChannelLists plant_units = plant_->channel_units();
  channels_.clear();
  const auto add = [this](std::vector<std::string> names, std::vector<std::string> units,
                          std::function<void(std::span<double>)> fill) {
    units = UnitsFor(names, std::move(units));
    channels_.push_back({std::move(names), std::move(units), std::move(fill)});
  };
  add({"t"}, {"s"}, [this](std::span<double> out) { out[0] = t_; });
  add(plant_->state_names(), plant_units.state, [this](std::span<double> out) { CopyInto(x_, out); });
  add(plant_->input_names(), plant_units.input, [this](std::span<double> out) { CopyInto(u_, out); });
  add({"x_ref", "y_ref", "theta_ref", "v_ref", "omega_ref"}, {"m", "m", "rad", "m/s", "rad/s"},
      [this](std::span<double> out) {
        out[0] = reference_point_.pose.x();
        out[1] = reference_point_.pose.y();
        out[2] = reference_point_.pose.z();
        out[3] = reference_point_.v;
        out[4] = reference_point_.omega;
      });
  // The pose errors of this step as the metrics saw them (position_error is a metric only).
  add({"x_e", "y_e", "theta_e"}, {"m", "m", "rad"}, [this](std::span<double> out) { CopyInto(step_errors_, out); });
  add(Concatenated(plant_->tracking_error_names(), plant_->tracking_reference_names()),
      Concatenated(UnitsFor(plant_->tracking_error_names(), plant_units.tracking_error), plant_units.tracking_reference),
      [this](std::span<double> out) { CopyInto(tracking_, out); });
  add(NamesOf(diagnostics_), UnitsOf(diagnostics_), [this](std::span<double> out) { CopyInto(output_.diagnostics, out); });
  if (controller_->reports_solver()) {
    // Cost and violation are in units of the controller's own problem, which it declares.
    const Controller::SolverUnits solver = controller_->solver_units();
    add({"solve_us", "solver_iterations", "solver_status", "solver_cost", "solver_violation", "solver_failed"},
        {"µs", "1", "1", solver.cost, solver.violation, "1"}, [this](std::span<double> out) {
          const SolverReport& s = output_.solver;
          out[0] = s.solve_time_us;
          out[1] = s.iterations;
          out[2] = s.status;
          out[3] = s.cost;
          out[4] = s.violation;
          out[5] = s.failed ? 1.0 : 0.0;
        });
  }
  add(plant_->output_names(), plant_units.output, [this](std::span<double> out) { CopyInto(outputs_, out); });
}

void Simulation::BuildLayout() {
  tracking_.assign(plant_->tracking_error_names().size() + plant_->tracking_reference_names().size(), 0.0);
  step_errors_.assign(kErrorChannels + plant_->tracking_error_names().size(), 0.0);
  outputs_.assign(plant_->output_names().size(), 0.0);
  metric_outputs_.assign(outputs_.size() + diagnostics_.size(), 0.0);

  ChannelLayout all;
  for (const ChannelGroup& group : channels_) {
    all.names.insert(all.names.end(), group.names.begin(), group.names.end());
    all.units.insert(all.units.end(), group.units.begin(), group.units.end());
  }
  all_values_.assign(all.names.size(), 0.0);

  layout_ = {};
  recorded_index_.clear();
  const auto keep = [&](std::size_t i) {
    layout_.names.push_back(all.names[i]);
    layout_.units.push_back(all.units[i]);
    recorded_index_.push_back(static_cast<int>(i));
  };
  if (settings_.record.channels.empty()) {
    for (std::size_t i = 0; i < all.names.size(); ++i) keep(i);
  } else {
    // Time always comes first so every sample can be placed on the time axis.
    keep(0);
    for (const auto& wanted : settings_.record.channels) {
      if (wanted == "t") continue;
      const int index = all.IndexOf(wanted);
      if (index >= 0) keep(static_cast<std::size_t>(index));
    }
  }
  recorded_values_.assign(layout_.names.size(), 0.0);
}

ValidationIssues Simulation::RequestParameterChange(const nlohmann::json& changes) {
  ValidationIssues issues = controller_->ValidateChanges(changes, "/params");
  if (issues.empty()) {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    pending_changes_.push_back(changes);
    has_pending_.store(true, std::memory_order_release);
  }
  return issues;
}

ValidationIssues Simulation::ScheduleParameterChanges(std::vector<TimedChange> changes) {
  ValidationIssues issues;
  for (std::size_t i = 0; i < changes.size(); ++i) {
    const std::string pointer = "/changes/" + std::to_string(i);
    if (!std::isfinite(changes[i].t) || changes[i].t < 0)
    {
      const nlohmann::json got(changes[i].t);
      issues.Add(pointer + "/t", "must be a finite time >= 0 s", &got);
    }
    issues.Append(controller_->ValidateChanges(changes[i].params, pointer + "/params"));
  }
  if (!issues.empty()) return issues;
  std::stable_sort(changes.begin(), changes.end(),
                   [](const TimedChange& a, const TimedChange& b) { return a.t < b.t; });
  scheduled_changes_ = std::move(changes);
  next_scheduled_ = 0;
  return issues;
}

void Simulation::Integrate(double t, double dt) {
  auto derivative = [this](double time, const Eigen::VectorXd& state, Eigen::VectorXd& dx) {
    disturbance_.Clear();
    for (const auto& d : disturbances_) d->AddTo(time, disturbance_);
    plant_->Derivative(time, state, u_, disturbance_, dx);
  };
  Rk4Step(derivative, t, dt, x_, rk4_);
}

void Simulation::FillChannels() {
  std::span<double> values(all_values_);
  std::size_t k = 0;
  for (const ChannelGroup& group : channels_) {
    group.fill(values.subspan(k, group.names.size()));
    k += group.names.size();
  }
  for (std::size_t i = 0; i < recorded_index_.size(); ++i) recorded_values_[i] = all_values_[recorded_index_[i]];
}

// What one Run carries from step to step.
struct Simulation::Loop {
  Loop(std::span<SampleSink* const> run_sinks, MetricsAccumulator run_metrics)
      : sinks(run_sinks), metrics(std::move(run_metrics)) {}

  std::span<SampleSink* const> sinks;
  std::chrono::steady_clock::time_point wall_start;
  double dt = 0;
  std::uint64_t total_steps = 0;
  std::uint64_t control_every = 1;  // integration steps per control tick
  std::uint64_t record_every = 1;   // integration steps per recorded sample
  MetricsAccumulator metrics;
  std::uint64_t step = 0;  // integration steps taken
  double t = 0.0;
  std::uint64_t observation_index = 0;
  bool solver_was_failing = false;

  void Emit(const RunEvent& event) const {
    for (SampleSink* sink : sinks) sink->OnEvent(event);
  }
};

bool Simulation::CanStart(RunOutcome& outcome) {
  if (ran_) {
    outcome.status = RunStatus::kControllerFailed;
    outcome.message = "a Simulation runs once; build a new one to run again";
    return false;
  }
  ran_ = true;
  if (controller_->command_size() != plant_->input_size()) {
    outcome.status = RunStatus::kControllerFailed;
    outcome.message = "controller '" + controller_->type() + "' commands " + std::to_string(controller_->command_size()) +
                      " inputs but plant '" + plant_->type() + "' takes " + std::to_string(plant_->input_size());
    return false;
  }
  return true;
}

Simulation::Loop Simulation::StartLoop(std::span<SampleSink* const> sinks, bool controller_started) {
  const auto wall_start = std::chrono::steady_clock::now();
  const double dt = settings_.dt;
  const auto total_steps = static_cast<std::uint64_t>(std::llround(settings_.duration / dt));
  const double period = controller_->period();
  // The controller runs every `control_every` integration steps; a period that is not a
  // multiple of dt is rounded to the nearest one (scenario validation keeps period >= dt).
  const std::uint64_t control_every =
      period <= 0 ? 1 : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(period / dt)));
  const std::uint64_t record_every =
      settings_.record.rate <= 0
          ? control_every
          : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(1.0 / (settings_.record.rate * dt))));

  x_ = plant_->InitialState();
  u_ = Eigen::VectorXd::Zero(plant_->input_size());
  rk4_.Resize(x_.size());
  output_.command = Eigen::VectorXd::Zero(controller_->command_size());
  output_.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(diagnostics_.size()));
  MetricsAccumulator metrics(Concatenated(ErrorNames(), plant_->tracking_error_names()), plant_->input_names(),
                             settings_.settling_bands, settings_.metric_options);
  std::vector<std::string> output_names = Concatenated(plant_->output_names(), NamesOf(diagnostics_));
  if (!output_names.empty()) metrics.DeclareOutputs(std::move(output_names));

  for (SampleSink* sink : sinks) sink->OnStart(layout_);

  reference_point_ = reference_->At(0.0);
  plant_->Observe(0.0, x_, sensor_noise_, 0, observation_);
  if (controller_started) controller_->Reset(observation_, reference_point_);
  Loop loop(sinks, std::move(metrics));
  loop.wall_start = wall_start;
  loop.dt = dt;
  loop.total_steps = total_steps;
  loop.control_every = control_every;
  loop.record_every = record_every;
  return loop;
}

// The scheduled changes due by now, then the live ones, each applied and recorded as an event.
void Simulation::ApplyParameterChanges(const Loop& loop) {
  const auto apply = [&](const nlohmann::json& change) {
    controller_->ApplyChanges(change);
    loop.Emit({loop.t, "params_changed", {{"params", change}, {"parameters", controller_->parameters()}}});
  };
  while (next_scheduled_ < scheduled_changes_.size() &&
         scheduled_changes_[next_scheduled_].t <= loop.t + 0.5 * loop.dt)
    apply(scheduled_changes_[next_scheduled_++].params);
  if (!has_pending_.load(std::memory_order_acquire)) return;
  std::vector<nlohmann::json> changes;
  {
    std::lock_guard<std::mutex> lock(pending_mutex_);
    changes.swap(pending_changes_);
    has_pending_.store(false, std::memory_order_release);
  }
  for (const auto& change : changes) apply(change);
}

bool Simulation::ControlTick(Loop& loop, RunOutcome& outcome) {
  ApplyParameterChanges(loop);
  if (loop.step > 0) plant_->Observe(loop.t, x_, sensor_noise_, ++loop.observation_index, observation_);
  const ControllerInput input{observation_, reference_point_};
  output_.failed = false;
  output_.timed_out = false;
  controller_->Compute(input, output_);
  if (output_.failed) {
    EndedByController(stop_requested_.load(std::memory_order_relaxed), output_.timed_out, output_.failure_message,
                      "controller failed", outcome);
    return false;
  }
  if (output_.solver.present) {
    loop.metrics.AddSolve(output_.solver);
    if (output_.solver.failed != loop.solver_was_failing) {
      loop.Emit({loop.t, output_.solver.failed ? "solver_failed" : "solver_recovered",
                 {{"status", output_.solver.status}, {"violation", output_.solver.violation}}});
      loop.solver_was_failing = output_.solver.failed;
    }
  }
  u_ = output_.command.head(u_.size());
  plant_->SaturateInput(u_);
  return true;
}

// The errors, tracking values and outputs of this step, into the metrics (every step) and the
// loop state the channel table reads.
void Simulation::AccumulateMetrics(Loop& loop) {
  const double weight = loop.step < loop.total_steps ? loop.dt : 0.0;
  const Eigen::Vector3d error = TrackingError(plant_->Pose(x_), reference_point_.pose);
  step_errors_[0] = error.x();
  step_errors_[1] = error.y();
  step_errors_[2] = error.z();
  step_errors_[3] = std::hypot(error.x(), error.y());
  if (!tracking_.empty()) {
    plant_->Tracking(loop.t, x_, reference_point_, tracking_);
    for (std::size_t i = kErrorChannels; i < step_errors_.size(); ++i) step_errors_[i] = tracking_[i - kErrorChannels];
  }
  loop.metrics.AddStep(loop.t, weight, step_errors_, std::span<const double>(u_.data(), u_.size()));
  if (!metric_outputs_.empty()) {
    plant_->Outputs(loop.t, x_, outputs_);
    std::copy(outputs_.begin(), outputs_.end(), metric_outputs_.begin());
    for (Eigen::Index i = 0; i < output_.diagnostics.size(); ++i)
      metric_outputs_[outputs_.size() + static_cast<std::size_t>(i)] = output_.diagnostics[i];
    loop.metrics.AddOutputs(loop.t, weight, metric_outputs_);
  }
}

void Simulation::RecordSample(const Loop& loop, RunOutcome& outcome) {
  FillChannels();
  Sample sample;
  sample.seq = outcome.samples++;
  sample.t = loop.t;
  sample.values = recorded_values_;
  sample.predicted_poses = output_.predicted_poses;
  for (SampleSink* sink : loop.sinks) sink->OnSample(sample);
}

bool Simulation::Advance(Loop& loop, RunOutcome& outcome) {
  Integrate(loop.t, loop.dt);
  if (plant_->WithinBounds(x_)) return true;
  // Keep what came before: the state that left the bounds is not recorded.
  outcome.status = RunStatus::kDiverged;
  outcome.message =
      "state left the plant's bounds or became non-finite at t = " + std::to_string(loop.t + loop.dt) + " s";
  loop.t += loop.dt;
  return false;
}

void Simulation::Pace(const Loop& loop) const {
  if (settings_.realtime_factor <= 0 || loop.step % 16 != 0) return;
  const auto due = loop.wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                         std::chrono::duration<double>(loop.t / settings_.realtime_factor));
  std::this_thread::sleep_until(due);
}

bool Simulation::StartController(RunOutcome& outcome, std::optional<RunEvent>& event) {
  ControllerStart start = controller_->Start(settings_, stop_requested_);
  event = std::move(start.event);
  if (start.channels_changed) {
    diagnostics_ = controller_->diagnostic_channels();
    BuildChannelTable();
    BuildLayout();
  }
  if (start.ok) return true;
  EndedByController(stop_requested_.load(std::memory_order_relaxed), start.timed_out, start.message,
                    "the controller could not start", outcome);
  return false;
}

void Simulation::RunSteps(Loop& loop, RunOutcome& outcome) {
  for (;; ++loop.step) {
    loop.t = static_cast<double>(loop.step) * loop.dt;  // no accumulated rounding over millions of steps
    t_ = loop.t;
    reference_point_ = reference_->At(loop.t);
    if (loop.step % loop.control_every == 0 && !ControlTick(loop, outcome)) break;
    AccumulateMetrics(loop);
    if (loop.step % loop.record_every == 0 || loop.step == loop.total_steps) RecordSample(loop, outcome);
    progress_time_.store(loop.t, std::memory_order_relaxed);
    if (loop.step >= loop.total_steps) break;
    if (stop_requested_.load(std::memory_order_relaxed)) {
      outcome.status = RunStatus::kStopped;
      outcome.message = "stop requested";
      break;
    }
    if (!Advance(loop, outcome)) break;
    Pace(loop);
  }
}

RunOutcome Simulation::Run(std::span<SampleSink* const> sinks) {
  RunOutcome outcome;
  if (!CanStart(outcome)) return outcome;
  std::optional<RunEvent> start_event;
  const bool started = StartController(outcome, start_event);
  Loop loop = StartLoop(sinks, started);
  if (start_event) loop.Emit(*start_event);
  if (started) {
    outcome.status = RunStatus::kFinished;
    RunSteps(loop, outcome);
  }
  outcome.end_time = loop.t;
  outcome.steps = loop.step;
  outcome.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - loop.wall_start).count();
  outcome.metrics = loop.metrics.Finish();
  if (std::optional<RunEvent> end_event = controller_->Finish(outcome)) loop.Emit(*end_event);
  for (SampleSink* sink : sinks) sink->OnFinish(outcome);
  return outcome;
}

}  // namespace wmrlab

#include "sim/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

namespace wmrlab {

namespace {
constexpr const char* kSolverChannels[] = {"solve_us",        "solver_iterations", "solver_status",
                                           "solver_cost",     "solver_violation",  "solver_failed"};
constexpr std::size_t kErrorChannels = 4;  // x_e, y_e, θ_e, ‖[x_e, y_e]‖

std::vector<std::string> ErrorNames() { return {"x_e", "y_e", "theta_e", "position_error"}; }
}  // namespace

Simulation::Simulation(std::unique_ptr<Plant> plant, std::unique_ptr<Reference> reference,
                       std::unique_ptr<Controller> controller, std::vector<std::unique_ptr<Disturbance>> disturbances,
                       SensorNoise sensor_noise, SimulationConfig config)
    : plant_(std::move(plant)),
      reference_(std::move(reference)),
      controller_(std::move(controller)),
      disturbances_(std::move(disturbances)),
      sensor_noise_(sensor_noise),
      config_(std::move(config)) {
  BuildLayout();
}

Simulation::~Simulation() = default;

void Simulation::BuildLayout() {
  all_names_.clear();
  all_names_.push_back("t");
  for (const auto& name : plant_->state_names()) all_names_.push_back(name);
  for (const auto& name : plant_->input_names()) all_names_.push_back(name);
  for (const char* name : {"x_ref", "y_ref", "theta_ref", "v_ref", "omega_ref"}) all_names_.push_back(name);
  for (const auto& name : ErrorNames())
    if (name != "position_error") all_names_.push_back(name);
  for (const auto& name : plant_->tracking_error_names()) all_names_.push_back(name);
  for (const auto& name : plant_->tracking_reference_names()) all_names_.push_back(name);
  tracking_.assign(plant_->tracking_error_names().size() + plant_->tracking_reference_names().size(), 0.0);
  step_errors_.assign(kErrorChannels + plant_->tracking_error_names().size(), 0.0);
  for (const auto& name : controller_->diagnostic_names()) all_names_.push_back(name);
  if (controller_->reports_solver())
    for (const char* name : kSolverChannels) all_names_.push_back(name);
  for (const auto& name : plant_->output_names()) all_names_.push_back(name);
  outputs_.assign(plant_->output_names().size(), 0.0);
  metric_outputs_.assign(outputs_.size() + controller_->diagnostic_names().size(), 0.0);
  all_values_.assign(all_names_.size(), 0.0);

  layout_.names.clear();
  recorded_index_.clear();
  if (config_.record_channels.empty()) {
    layout_.names = all_names_;
    for (std::size_t i = 0; i < all_names_.size(); ++i) recorded_index_.push_back(static_cast<int>(i));
  } else {
    // Time always comes first so every sample can be placed on the time axis.
    layout_.names.push_back("t");
    recorded_index_.push_back(0);
    for (const auto& wanted : config_.record_channels) {
      if (wanted == "t") continue;
      for (std::size_t i = 0; i < all_names_.size(); ++i) {
        if (all_names_[i] == wanted) {
          layout_.names.push_back(wanted);
          recorded_index_.push_back(static_cast<int>(i));
          break;
        }
      }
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

void Simulation::FillChannels(double t) {
  std::size_t k = 0;
  all_values_[k++] = t;
  for (Eigen::Index i = 0; i < x_.size(); ++i) all_values_[k++] = x_[i];
  for (Eigen::Index i = 0; i < u_.size(); ++i) all_values_[k++] = u_[i];
  all_values_[k++] = reference_point_.pose.x();
  all_values_[k++] = reference_point_.pose.y();
  all_values_[k++] = reference_point_.pose.z();
  all_values_[k++] = reference_point_.v;
  all_values_[k++] = reference_point_.omega;
  const Eigen::Vector3d error = TrackingError(plant_->Pose(x_), reference_point_.pose);
  all_values_[k++] = error.x();
  all_values_[k++] = error.y();
  all_values_[k++] = error.z();
  for (double value : tracking_) all_values_[k++] = value;  // computed for this step by Run
  for (Eigen::Index i = 0; i < output_.diagnostics.size(); ++i) all_values_[k++] = output_.diagnostics[i];
  if (controller_->reports_solver()) {
    const SolverReport& s = output_.solver;
    all_values_[k++] = s.solve_time_us;
    all_values_[k++] = s.iterations;
    all_values_[k++] = s.status;
    all_values_[k++] = s.cost;
    all_values_[k++] = s.violation;
    all_values_[k++] = s.failed ? 1.0 : 0.0;
  }
  for (double value : outputs_) all_values_[k++] = value;
  for (std::size_t i = 0; i < recorded_index_.size(); ++i) recorded_values_[i] = all_values_[recorded_index_[i]];
}

RunOutcome Simulation::Run(std::span<SampleSink* const> sinks) {
  RunOutcome outcome;
  if (ran_) {
    outcome.status = RunStatus::kControllerFailed;
    outcome.message = "a Simulation runs once; build a new one to run again";
    return outcome;
  }
  ran_ = true;
  if (controller_->command_size() != plant_->input_size()) {
    outcome.status = RunStatus::kControllerFailed;
    outcome.message = "controller '" + controller_->type() + "' commands " + std::to_string(controller_->command_size()) +
                      " inputs but plant '" + plant_->type() + "' takes " + std::to_string(plant_->input_size());
    return outcome;
  }
  const auto wall_start = std::chrono::steady_clock::now();

  const double dt = config_.dt;
  const auto total_steps = static_cast<std::uint64_t>(std::llround(config_.duration / dt));
  const double period = controller_->period();
  // The controller runs every `control_every` integration steps; a period that is not a
  // multiple of dt is rounded to the nearest one (scenario validation keeps period >= dt).
  const std::uint64_t control_every =
      period <= 0 ? 1 : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(period / dt)));
  const std::uint64_t record_every =
      config_.record_rate <= 0
          ? control_every
          : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(1.0 / (config_.record_rate * dt))));

  x_ = plant_->InitialState();
  u_ = Eigen::VectorXd::Zero(plant_->input_size());
  rk4_.Resize(x_.size());
  output_.command = Eigen::VectorXd::Zero(controller_->command_size());
  output_.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(controller_->diagnostic_names().size()));
  std::vector<std::string> error_names = ErrorNames();
  for (const auto& name : plant_->tracking_error_names()) error_names.push_back(name);
  MetricsAccumulator metrics(std::move(error_names), plant_->input_names(), config_.settling_bands);
  {
    std::vector<std::string> output_names = plant_->output_names();
    for (const auto& name : controller_->diagnostic_names()) output_names.push_back(name);
    if (!output_names.empty()) metrics.DeclareOutputs(std::move(output_names));
  }

  for (SampleSink* sink : sinks) sink->OnStart(layout_);
  auto emit_event = [&](RunEvent event) {
    for (SampleSink* sink : sinks) sink->OnEvent(event);
  };

  std::uint64_t observation_index = 0;
  reference_point_ = reference_->At(0.0);
  plant_->Observe(0.0, x_, sensor_noise_, observation_index, observation_);
  controller_->Reset(observation_, reference_point_);

  bool solver_was_failing = false;
  std::uint64_t step = 0;
  double t = 0.0;
  outcome.status = RunStatus::kFinished;
  for (;; ++step) {
    t = static_cast<double>(step) * dt;  // no accumulated rounding over millions of steps
    reference_point_ = reference_->At(t);

    if (step % control_every == 0) {
      while (next_scheduled_ < scheduled_changes_.size() && scheduled_changes_[next_scheduled_].t <= t + 0.5 * dt) {
        const nlohmann::json& change = scheduled_changes_[next_scheduled_++].params;
        controller_->ApplyChanges(change);
        emit_event({t, "params_changed", {{"params", change}, {"parameters", controller_->parameters()}}});
      }
      if (has_pending_.load(std::memory_order_acquire)) {
        std::vector<nlohmann::json> changes;
        {
          std::lock_guard<std::mutex> lock(pending_mutex_);
          changes.swap(pending_changes_);
          has_pending_.store(false, std::memory_order_release);
        }
        for (auto& change : changes) {
          controller_->ApplyChanges(change);
          emit_event({t, "params_changed", {{"params", change}, {"parameters", controller_->parameters()}}});
        }
      }
      if (step > 0) plant_->Observe(t, x_, sensor_noise_, ++observation_index, observation_);
      const ControllerInput input{observation_, reference_point_};
      output_.failed = false;
      controller_->Compute(input, output_);
      if (output_.failed) {
        outcome.status = RunStatus::kControllerFailed;
        outcome.message = output_.failure_message.empty() ? "controller failed" : output_.failure_message;
        break;
      }
      if (output_.solver.present) {
        metrics.AddSolve(output_.solver);
        if (output_.solver.failed != solver_was_failing) {
          emit_event({t, output_.solver.failed ? "solver_failed" : "solver_recovered",
                      {{"status", output_.solver.status}, {"violation", output_.solver.violation}}});
          solver_was_failing = output_.solver.failed;
        }
      }
      u_ = output_.command.head(u_.size());
      plant_->SaturateInput(u_);
    }

    const Eigen::Vector3d error = TrackingError(plant_->Pose(x_), reference_point_.pose);
    step_errors_[0] = error.x();
    step_errors_[1] = error.y();
    step_errors_[2] = error.z();
    step_errors_[3] = std::hypot(error.x(), error.y());
    if (!tracking_.empty()) {
      plant_->Tracking(t, x_, reference_point_, tracking_);
      for (std::size_t i = kErrorChannels; i < step_errors_.size(); ++i) step_errors_[i] = tracking_[i - kErrorChannels];
    }
    metrics.AddStep(t, step < total_steps ? dt : 0.0, step_errors_, std::span<const double>(u_.data(), u_.size()));
    if (!metric_outputs_.empty()) {
      plant_->Outputs(t, x_, outputs_);
      std::copy(outputs_.begin(), outputs_.end(), metric_outputs_.begin());
      for (Eigen::Index i = 0; i < output_.diagnostics.size(); ++i)
        metric_outputs_[outputs_.size() + static_cast<std::size_t>(i)] = output_.diagnostics[i];
      metrics.AddOutputs(step < total_steps ? dt : 0.0, metric_outputs_);
    }

    if (step % record_every == 0 || step == total_steps) {
      FillChannels(t);
      Sample sample;
      sample.seq = outcome.samples++;
      sample.t = t;
      sample.values = recorded_values_;
      sample.predicted_poses = output_.predicted_poses;
      for (SampleSink* sink : sinks) sink->OnSample(sample);
    }

    progress_time_.store(t, std::memory_order_relaxed);
    if (step >= total_steps) break;
    if (stop_requested_.load(std::memory_order_relaxed)) {
      outcome.status = RunStatus::kStopped;
      outcome.message = "stop requested";
      break;
    }

    Integrate(t, dt);
    if (!plant_->WithinBounds(x_)) {
      // Keep what came before: the state that left the bounds is not recorded.
      outcome.status = RunStatus::kDiverged;
      outcome.message = "state left the plant's bounds or became non-finite at t = " +
                        std::to_string(t + dt) + " s";
      t += dt;
      break;
    }

    if (config_.realtime_factor > 0 && step % 16 == 0) {
      const auto due = wall_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(t / config_.realtime_factor));
      std::this_thread::sleep_until(due);
    }
  }

  outcome.end_time = t;
  outcome.steps = step;
  outcome.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  outcome.metrics = metrics.Finish();
  for (SampleSink* sink : sinks) sink->OnFinish(outcome);
  return outcome;
}

}  // namespace wmrlab

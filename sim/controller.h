#pragma once
// The Controller interface: the loop's port that controllers/ implements. The loop calls
// Compute every period() seconds and holds the command in between (zero-order hold).
//
// Three failure kinds, three mechanisms: bad parameters -> ValidationError at construction or
// in ValidateChanges; a broken invariant -> assert; a numerical outcome (a solver that did not
// converge) -> a status in ControllerOutput, never an exception.

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/channel_spec.h"
#include "sim/run_settings.h"
#include "sim/sink.h"
#include "sim/types.h"
#include "sim/validation.h"

namespace wmrlab {

struct ControllerInput {
  const Observation& observation;
  const ReferencePoint& reference;
  // Set by a cascade for its inner controller: the outer law's command (e.g. [v_d, ω_d]) and its
  // time derivative; null for a controller that drives the plant directly from the reference.
  const Eigen::VectorXd* desired = nullptr;
  const Eigen::VectorXd* desired_rate = nullptr;
};

// One optimisation solve, for controllers that solve one per tick (MPC).
struct SolverReport {
  bool present = false;      // false for controllers without a solver
  double solve_time_us = 0;  // wall time of the solve
  int iterations = 0;
  int status = 0;            // solver-specific code (NLopt's nlopt_result for NLopt solvers)
  bool failed = false;       // our verdict after checking the constraints ourselves
  bool used_fallback = false;  // the command came from the fallback (terminal) controller
  double cost = 0;
  double violation = 0;      // largest constraint violation of the applied solution (>= 0)
};

struct ControllerOutput {
  Eigen::VectorXd command;      // the plant input (or, for an outer law, the desired velocity)
  Eigen::VectorXd diagnostics;  // one value per diagnostic_channels() entry, same order
  SolverReport solver;
  // Predicted horizon of an MPC in world coordinates [x, y, θ], for the canvas; empty if none.
  std::vector<Eigen::Vector3d> predicted_poses;
  // Set when the controller cannot go on (the run then ends as controller_failed, or as
  // controller_timeout when `timed_out` is set too: an external controller that did not answer).
  bool failed = false;
  bool timed_out = false;
  std::string failure_message;
};

// What Controller::Start reports.
struct ControllerStart {
  bool ok = true;
  bool timed_out = false;  // with !ok: the run ends controller_timeout, else controller_failed
  std::string message;     // with !ok: why
  // diagnostic_channels() changed (an external controller declares its own): the loop lays out
  // its channels again before the run's sinks see the layout.
  bool channels_changed = false;
  std::optional<RunEvent> event;  // recorded once the run's sinks have started
};

class Controller {
 public:
  virtual ~Controller() = default;

  virtual std::string type() const = 0;
  // Control period in seconds; 0 means "every integration step".
  virtual double period() const = 0;
  virtual int command_size() const = 0;
  // The extra values written to ControllerOutput::diagnostics, in that order: each with its
  // name (e.g. "heading_error"), its SI unit (sim/channel_spec.h's spelling; "1" for a
  // dimensionless value, a flag or a code) and, where those do not say it, a description.
  // Read when the loop lays out its channels and sizes the output; not on the hot path.
  virtual std::vector<ChannelSpec> diagnostic_channels() const { return {}; }
  // True for controllers that solve an optimisation problem each tick and fill
  // ControllerOutput::solver; the loop then records the solver channels and metrics.
  virtual bool reports_solver() const { return false; }
  // The units of SolverReport::cost and ::violation (both depend on how the controller writes
  // its problem), for a controller that reports_solver(); "" (the default) = not declared.
  struct SolverUnits {
    std::string cost;
    std::string violation;
  };
  virtual SolverUnits solver_units() const { return {}; }

  // Called once by Simulation::Run on the run's thread before anything else: a controller that
  // lives in another process (controllers/external) connects to it here and learns what it
  // declares (its diagnostics, so the layout is made after this). `stop` is the run's stop
  // request, for a controller that waits here. Built-in controllers need nothing.
  virtual ControllerStart Start(const RunSettings& settings, const std::atomic<bool>& stop) {
    (void)settings;
    (void)stop;
    return {};
  }
  // Called once when the run has ended (whatever its status), before the sinks hear of the end;
  // an event it returns is recorded (an external controller's log).
  virtual std::optional<RunEvent> Finish(const RunOutcome& outcome) {
    (void)outcome;
    return std::nullopt;
  }

  // Restores all memory (integrals, estimates, warm starts, observers) for a run that starts
  // with this observation and reference.
  virtual void Reset(const Observation& first, const ReferencePoint& reference) = 0;

  // Computes the command for this tick. `out.command` and `out.diagnostics` arrive sized by the
  // loop (command_size(), diagnostic_channels().size()); no allocation is needed on the hot path.
  virtual void Compute(const ControllerInput& in, ControllerOutput& out) = 0;

  // The resolved parameters currently in force.
  virtual nlohmann::json parameters() const = 0;

  // Live tuning in two halves so the I/O thread can answer at once while the change applies on
  // the simulation thread at the next tick. ValidateChanges must be thread-safe (it reads only
  // the immutable schema); ApplyChanges is called by the loop with changes that validated.
  virtual ValidationIssues ValidateChanges(const nlohmann::json& changes, const std::string& pointer) const = 0;
  virtual void ApplyChanges(const nlohmann::json& changes) = 0;
};

}  // namespace wmrlab

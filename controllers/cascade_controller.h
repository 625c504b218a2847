#pragma once
// `cascade` — an outer kinematic law feeding an inner dynamic law (paper 000, Fig. 1; docs/models.md
// "Controllers"):
//   every outer_period:  ν_d ← outer(observation, reference)          ([v_d, ω_d], zero-order hold)
//                        ν̇_d ← (ν_d − ν_d,previous) / (time since the previous outer tick)
//                              ("difference", the default; 0 at the first outer tick), or 0 ("zero")
//   every tick:          u ← inner(observation, reference, desired = ν_d, desired_rate = ν̇_d)
// The rate is a backward difference held over the next outer interval: it tells the inner loop
// how fast the outer law's output has been moving, one outer period late. With ν_d held as a
// step, the inner loop's K_p e absorbs the step and ν̇_d feeds forward the trend.
//
// Parameters:
//   outer  {"type", "params"}  a controller commanding 2 values [v, ω] (kanayama, rmpc, ...)
//   inner  {"type", "params"}  a controller that reads ControllerInput::desired and commands the
//                              plant (computed-torque, ...); neither may be a cascade
//   outer_period [s]  ≥ 0; 0 (default) = the outer controller's own period (every tick if that is
//                     0 too). For an MPC keep its own δ: its prediction assumes it.
//   desired_rate  "difference" | "zero"
// The outer is built against a kinematic view of the robot: its ControllerContext's plant is a
// default `unicycle` (a kinematic law must not depend on the dynamic plant, and kanayama refuses
// the diffdrive when built for it directly); the inner gets the real plant.
// Nested parameters resolve with the controller catalog, so problems point at
// /controller/params/outer/params/k1 etc.; live changes route as {"outer": {...}, "inner": {...}}.
// Period: the inner controller's (0 = every integration step); the outer runs at the first tick
// at or after each multiple of outer_period.
// Output: the inner command; the outer's SolverReport (present only on ticks where the outer ran,
// so solve metrics count each solve once) and predicted_poses (held between outer ticks).
// Diagnostics: v_d, omega_d, v_d_rate, omega_d_rate, then the outer's prefixed "outer.", then the
// inner's prefixed "inner.". When the outer is a tube MPC (rmpc) on a plant that measures its
// velocity, four more at the end tell whether the tube of paper 000 holds for the command and for
// the robot (issue 16: the command can stay in U_tube while the tracked velocity leaves it):
//   command_tube_ratio                 (|v_d|/a + |ω_d|/b) / λ_tube   (≤ 1: inside U_tube)
//   actual_velocity_tube_ratio         (|v|/a + |ω|/b) / λ_tube of the measured [v, ω]
//   command_time_outside_tube          s the ratio above was > 1 + 1e-6 so far (cumulative)
//   actual_velocity_time_outside_tube  s the same for the measured velocity
// Each tick's ratio counts for the interval since the previous tick. Their run metrics (outputs)
// are the studies' names: actual_velocity_tube_ratio.max and actual_velocity_time_outside_tube.final.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "controllers/controller_catalog.h"
#include "sim/plant.h"

namespace wmrlab {

class RmpcController;

class CascadeController final : public Controller {
 public:
  // `params` as Resolve returned them. Throws ValidationError (pointers under
  // /controller/params/outer, /inner) when a part cannot be built or does not fit.
  CascadeController(const nlohmann::json& params, const ControllerContext& context);

  static const ParameterSchema& Schema();
  static nlohmann::json Resolve(const nlohmann::json& params, const std::string& pointer, ValidationIssues& issues);

  std::string type() const override { return "cascade"; }
  double period() const override { return inner_->period(); }
  int command_size() const override { return inner_->command_size(); }
  // The cascade's own [v_d, ω_d] and its rate, then the outer's and the inner's diagnostics
  // prefixed "outer." and "inner." with their units and descriptions.
  std::vector<ChannelSpec> diagnostic_channels() const override;
  bool reports_solver() const override { return outer_->reports_solver(); }
  SolverUnits solver_units() const override { return outer_->solver_units(); }

  void Reset(const Observation& first, const ReferencePoint& reference) override;
  void Compute(const ControllerInput& in, ControllerOutput& out) override;

  nlohmann::json parameters() const override;
  ValidationIssues ValidateChanges(const nlohmann::json& changes, const std::string& pointer) const override;
  void ApplyChanges(const nlohmann::json& changes) override;

  const Controller& outer() const { return *outer_; }
  const Controller& inner() const { return *inner_; }

 private:
  std::unique_ptr<Plant> kinematic_view_;  // what the outer is built for; outlives outer_
  nlohmann::json params_;  // outer_period, desired_rate and the specs' types (params live in the parts)
  std::unique_ptr<Controller> outer_, inner_;
  double outer_period_ = 0.0;
  bool rate_from_difference_ = true;

  ControllerOutput outer_output_, inner_output_;
  Eigen::VectorXd desired_, desired_rate_;
  double first_outer_time_ = 0.0;  // outer ticks are due at first + k·outer_period
  long long outer_ticks_ = 0;      // k of the next due outer tick
  double last_outer_time_ = 0.0;
  bool outer_ran_ = false;

  // The tube metrics above: set when the outer is an rmpc and the plant measures [v, ω].
  const RmpcController* tube_outer_ = nullptr;
  double last_tick_time_ = 0.0;
  double command_outside_s_ = 0.0, actual_outside_s_ = 0.0;
};

// `cascade` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry CascadeEntry();

}  // namespace wmrlab

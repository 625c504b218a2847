#pragma once
// C2 `formation-dmpc` — distributed tube MPC for a group of robots in formation (paper 001,
// section 2.1, eqs. 3-8, Figs. 1-2). Plant: P5 `group` (sim/group_plant.h) of `unicycle` robots.
//
// Every robot solves its own problem, all in parallel, every δ seconds. Follower j of leader i
// uses only what its leader broadcasts (paper 001's step 1): the leader's pose p_i = [x_i, y_i, θ_i]
// at t_k and its velocity u_i = [v_i, ω_i], read as the command the leader applied over the last
// interval (the leaders solve at the same instant, so this tick's command is not known yet;
// before the first tick it is the reference's [v_r, ω_r]). The lead robot's "leader" is the
// reference itself (its pose, v_r, ω_r; L = 0). Parameter broadcast "reference" replaces u_i by
// the motion the leader tracks itself at t_k (the lead: [v_r, ω_r]; a follower: its slot's [speed,
// ω_i] below): a leader's command carries its own corrections, and down a chain of followers at
// slow speed each link amplifies them (bench_formation's 10- and 20-robot V: from 0.2 s plans that
// miss the terminal set and infeasible QPs, each a Kanayama fallback; presets/formation-v20.json).
// The leaders come before their followers in the robot list, so their motion of this tick is known.
//
// Error model (derived, not copied: paper 001's printed eq. 3 is garbled in its third row).
// The slot p_d = p_i + L [cos(ψ + θ_i), sin(ψ + θ_i)] with heading θ_i; the follower's point
// p_j + d [cos θ_j, sin θ_j] (d = look_ahead; d = 0: the axle). With
//   [x_e, y_e] = R(θ_j)ᵀ (p_d − p_j) − [d, 0],   θ_e = θ_i − θ_j   (θ_ij of eq. 3)
// differentiating gives
//   ẋ_e = ω_j y_e − v_j + v_i cos θ_e − L ω_i sin(ψ + θ_e)
//   ẏ_e = −ω_j x_e − d ω_j + v_i sin θ_e + L ω_i cos(ψ + θ_e)
//   θ̇_e = ω_i − ω_j
// which is eq. 3's first two rows exactly; its third row, (v_i sin θ_ij + L ω_i sin(ψ + θ_ij) +
// 2 k2 y_e)/d − ω_j, is not the derivative of any heading difference and is not used. This is
// the unicycle tracking-error model of a reference that moves with body velocity
// [v_i − L ω_i sin ψ, L ω_i cos ψ] and turn rate ω_i, so each robot's problem is the existing
// tube MPC (controllers/rmpc_controller.h, controllers/numerics/tube_mpc_problem.h) with a sideways
// reference velocity and a look-ahead point; the discretisation is the exact zero-order-hold
// flow with the broadcast u_i held over the horizon. tests/controllers/formation_dmpc_test.cc
// checks the model against finite differences of the simulated group.
//
// Desired heading (parameter slot_heading). Paper 001 makes it the leader's, θ_e = θ_i − θ_j.
// While the leader turns, a slot off its axis moves sideways in the leader's frame, so a unicycle
// on the slot must head along the slot's velocity, θ_i + β with β = atan2(L ω_i cos ψ,
// v_i − L ω_i sin ψ): with θ_i as the desired heading, zero error is unreachable and the cost
// trades position error for heading error (formation-five: see its preset). slot_heading "path"
// (default) uses θ_i + β; the slot is then a unicycle moving forward at the slot's speed and
// turning at ω_i, which is the error model above with L = 0 after a rotation by β, exact while
// u_i is held. "leader" is paper 001's reading with the sideways velocity. On a straight line
// (ω_i = 0) β = 0 and the two coincide.
//
// Problem of each robot (eqs. 4-8), horizon T = N δ, inputs held for δ:
//   min Σ_{k<N} δ (‖e_k‖²_Q + ‖u_e,k‖²_P) + ½ x_e,N² + ½ y_e,N² + (d k3 / (2 k2)) θ_e,N²
//   Q = diag(q1, q2, q2) on [x_e, y_e, θ_e];  P = diag(p1, p2) on u_e = [v − (x-part of the
//   slot's velocity in the robot frame), ω − ω_i] (the paper names u_e without defining it);
//   s.t. |v|/a + |ω|/b ≤ 1 (U, eq. 7);  k1|x_e,N| + k2|y_e,N| + k3|θ_e,N| ≤ a(1 − λ_r) (Ω, eq. 8,
//   whose strict "<" a solver cannot hold: the closed set, hard by default).
// The solver, warm start, our own acceptance check and the Kanayama fallback are rmpc's.
//
// Inputs: Observation.extra (every robot's pose, from the group plant) and the ReferencePoint.
// Output: [v_0, ω_0, v_1, ω_1, …] for the group's unicycles. SolverReport of the tick:
// solve_time_us = wall time of the whole parallel solve, iterations summed, status the lowest
// robot status, failed / used_fallback if any robot's was, cost summed, violation the largest.
// Diagnostics per robot k (r0 = the lead): solve_us_r<k>, solver_status_r<k>, solver_failed_r<k>,
// input_set_r<k> = |v|/a + |ω|/b of its command, terminal_measure_r<k> of its applied plan.
// predicted_poses: the lead robot's horizon.
//
// Parameters (defaults = paper 001's run where it gives them: a = 2, k1 = k3 = 1.2, k2 = 0.8,
// λ_r = 0.12; Q, P, N, δ, b, d are not given): horizon N = 10, delta δ = 0.1 s, q = [0.02, 0.02]
// [1/(m²·s)], p = [0.01, 0.01] [s/m²] (with q = [1, 1], p = [0.1, 0.1] the heading weight q2 θ_e²
// outweighs the lateral error over a 1 s horizon and formation-line's follower creeps: 0.19 m
// off its slot after 20 s; see presets/formation-line.json), a = 2 m/s, b = 2 rad/s, lambda_r = 0.12, k1 = 1.2, k2 = 0.8,
// k3 = 1.2 [1/s], look_ahead d = 0 m (then the terminal heading weight d k3/(2 k2) is 0),
// broadcast command (paper 001) | reference, terminal_constraint hard | soft | none, solver gauss-newton-rti (the default and the presets'
// choice; its QP by the Riccati recursion of controllers/numerics/riccati_qp.h) | nlopt (SLSQP),
// max_iterations 100, tolerance 1e-6, threads 2 (worker threads beside the simulation thread;
// 0 = solve one robot after the other; the result is identical either way). Tunable: q, p.

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/controller_catalog.h"
#include "controllers/rmpc_controller.h"
#include "controllers/schema_tuned_controller.h"
#include "controllers/numerics/worker_pool.h"
#include "sim/group_plant.h"

namespace wmrlab {

class FormationDmpcController final : public SchemaTunedController {
 public:
  FormationDmpcController(const nlohmann::json& params, const ControllerContext& context);
  ~FormationDmpcController() override;

  static const ParameterSchema& Schema();

  std::string type() const override { return "formation-dmpc"; }
  double period() const override { return delta_; }
  int command_size() const override { return 2 * robot_count(); }
  std::vector<ChannelSpec> diagnostic_channels() const override;
  bool reports_solver() const override { return true; }
  // Summed and largest over the robots' rmpc problems: rmpc's units (RmpcController::solver_units).
  SolverUnits solver_units() const override { return {"1", "1"}; }

  void Reset(const Observation& first, const ReferencePoint& reference) override;
  void Compute(const ControllerInput& in, ControllerOutput& out) override;

  int robot_count() const { return static_cast<int>(robots_.size()); }
  // The measured error and held reference motion robot k solved from at the last tick.
  const Eigen::Vector3d& last_error(int k) const { return robots_[static_cast<std::size_t>(k)].error; }
  const ReferenceMotion& last_motion(int k) const { return robots_[static_cast<std::size_t>(k)].motion; }

  // The rmpc parameters each robot's problem is built from (paper 001's reading, see above).
  static nlohmann::json RobotProblemParameters(const nlohmann::json& params);

 private:
  void ReadTunables() override;
  struct Robot {
    FormationLink link;
    std::unique_ptr<RmpcController> mpc;
    ControllerOutput output;
    Eigen::Vector3d pose = Eigen::Vector3d::Zero();
    Eigen::Vector3d error = Eigen::Vector3d::Zero();
    ReferenceMotion motion;
    Eigen::Vector2d broadcast_velocity = Eigen::Vector2d::Zero();  // last applied [v, ω]
  };
  void Solve(int k);

  double delta_ = 0.1;
  double look_ahead_ = 0.0;
  bool path_heading_ = true;
  bool broadcast_reference_ = false;
  double a_ = 2.0, b_ = 2.0;
  std::vector<Robot> robots_;
  std::unique_ptr<WorkerPool> pool_;
};

// `formation-dmpc` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry FormationDmpcEntry();

}  // namespace wmrlab

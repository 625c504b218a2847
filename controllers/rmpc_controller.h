#pragma once
// C1 `rmpc` — robust tube MPC for the unicycle's tracking error (paper 000, section 3.1,
// Algorithm 1, eqs. 5-10; simulation of section 4, Figs. 2-3).
//
// Law (Algorithm 1, the "fixed starting point" MPC). Every δ seconds (the controller's period):
//   1. measure e_0 = [x_e, y_e, θ_e] = R(θ)ᵀ[x_r − x, y_r − y], wrap(θ_r − θ)   (eq. 5)
//   2. solve over the horizon T = N δ, inputs u_i = [v_i, ω_i] held for δ each (single shooting):
//        min_u  Σ_{i<N} δ (e_iᵀ Q e_i + u_e,iᵀ R u_e,i) + ½ (x_e,N² + y_e,N²) + w_θN θ_e,N²   (eq. 9)
//        s.t.   e_{i+1} = f_δ(e_i, u_i)   exact flow of eq. 6 over δ with v_r, ω_r held
//               |v_i|/a + |ω_i|/b ≤ λ_tube                (input tube U_tube, 4 linear faces)
//               k1 |x_e,N| + k2 |y_e,N| ≤ a λ_tube        (terminal set Ω_tube, eq. 10)
//      with u_e = [−v + v_r cos θ_e, v_r sin θ_e] (eq. 8); see controllers/numerics/tube_mpc_problem.h for
//      the discretisation, the "tracking" cost reading and the soft/none terminal options;
//   3. apply u_0 for δ;  4. shift and repeat.
// The reference's v_r, ω_r are those of the current ReferencePoint, held over the horizon.
//
// Solver "nlopt": NLopt's SLSQP (or MMA, CCSAQ, COBYLA) with exact gradients (adjoint) and exact
// constraint Jacobians, to convergence or max_iterations objective evaluations (kept for
// comparison: its p99 is tens of times its median). Solver "gauss-newton-rti" (the parameter's
// default since issue 17, and every shipped MPC preset's choice): a Gauss-Newton
// real-time iteration (controllers/numerics/gauss_newton_rti.h): rti_iterations Gauss-Newton SQP
// steps per tick (1: the real-time iteration; more: the SQP towards convergence), each one QP,
// solved stage by stage by a Riccati recursion (qp "riccati", controllers/numerics/riccati_qp.h,
// cost linear in N) or condensed (qp "dense", controllers/numerics/dense_qp.h, cubic in N). Its
// worst case is bounded by rti_iterations and the QP's active-set cap; there is no wall-clock
// cap, which would make a run depend on the machine's load (bench/bench_mpc.cc measures it). Both start from the shifted last plan (warm start); the
// first guess after Reset or after a failed tick is the Kanayama terminal controller
// (controllers/models/kanayama_law.h, gains k1, k2, k3) rolled out on the error model, each input
// scaled into the tube.
// The solver's verdict is not trusted (NLopt 2.7.1's SLSQP reports success on infeasible steps,
// NLopt issue #368; the RTI's terminal set is only linearised): after every solve the input
// tube and the hard terminal set are checked here; a violation above `constraint_tolerance`, a
// non-finite result, or a solver failure or NLopt exception (roundoff_limited, forced_stop, ...,
// caught, never propagated) makes the tick fail, and the Kanayama command scaled into the input
// tube is applied instead (SolverReport.failed and .used_fallback).
//
// Inputs: the pose observation and the ReferencePoint (pose, v_r, ω_r).
// Output: command [v (m/s), ω (rad/s)] for the `unicycle` plant, or the outer law of a cascade.
// SolverReport per tick: solve_time_us (guess, solve and our checks), iterations (NLopt:
// objective evaluations; RTI: SQP steps), status (NLopt: nlopt_result; RTI: GaussNewtonStatus,
// 1 converged, 2 step budget used, < 0 QP failure), cost, violation (largest input-tube or hard
// terminal-set violation of the applied plan; for a fallback, of the Kanayama rollout).
// predicted_poses: the applied plan driven by the unicycle from the measured pose (N + 1 poses).
// Diagnostics: tube_measure = |x_e| + |y_e| (paper 000 Fig. 2's tube is < 0.0542), input_tube =
// |v|/a + |ω|/b of the command, terminal_measure = k1|x_e,N| + k2|y_e,N| of the applied plan,
// terminal_excess = (terminal_measure − a λ_tube)⁺.
//
// Parameters (defaults = paper 000's run; a, b are not given there, paper 001 uses a = 2):
//   horizon N = 10 [-], delta δ = 0.1 [s] (also the controller's period), cost_reading
//   "paper-eq9" | "tracking", q = [0.4, 0.4] (Q on x_e, y_e) [1/(m²·s)], r = [0.2, 0.2] (R)
//   [s/m²], heading_weight 0.4 [1/(rad²·s)] (tracking only), terminal_heading_weight
//   w_θN = 0.01 [1/rad²], a = 2 [m/s], b = 2 [rad/s], lambda_tube = 0.6636 [-], k1 = k2 = 1.2
//   [1/s] (terminal set and Kanayama; k2 reads 1/m² in the Kanayama law), k3 = 1.2 [1/s]
//   (Kanayama heading gain), terminal_constraint "hard" | "soft" | "none", slack_weight ρ = 1000
//   [s/m], algorithm "SLSQP" | "MMA" | "CCSAQ" | "COBYLA", max_iterations 100, tolerance 1e-6
//   (NLopt ftol_rel and xtol_rel; RTI relative step), constraint_tolerance 1e-6, solver
//   "gauss-newton-rti" (default) | "nlopt", rti_iterations 1, qp "riccati" | "dense", warm_start true; for paper 001's followers
//   (formation-dmpc) terminal_heading_gain k3 [m/(rad·s)] and terminal_bound [m/s] (terminal set
//   k1|x_e,N| + k2|y_e,N| + k3|θ_e,N| ≤ bound; defaults 0 and 0 = paper 000's a λ_tube), and
//   look_ahead d [m] (the error of the point d ahead of the axle; default 0).
//   Tunable while running: q, r, heading_weight, terminal_heading_weight, k1, k2, k3,
//   slack_weight (ApplyChanges takes effect at the next tick).
//
// Allocation: the per-tick work is preallocated (the RTI path allocates nothing per tick);
// NLopt allocates its work array inside every nlopt_optimize call, which no NLopt option avoids.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <nlopt.hpp>

#include "controllers/numerics/gauss_newton_rti.h"
#include "controllers/models/kanayama_law.h"
#include "controllers/controller_catalog.h"
#include "controllers/schema_tuned_controller.h"
#include "controllers/numerics/tube_mpc_problem.h"

namespace wmrlab {

enum class RmpcSolver { kNlopt, kGaussNewtonRti };

class RmpcController final : public SchemaTunedController {
 public:
  RmpcController(const nlohmann::json& params, const ControllerContext& context);

  // The declaration the controller catalog and live tuning read.
  static const ParameterSchema& Schema();

  std::string type() const override { return "rmpc"; }
  double period() const override { return settings_.delta; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override;
  bool reports_solver() const override { return true; }
  // The cost's weights carry the units that make each term dimensionless (q [1/(m²·s)] times δ e²,
  // r [s/m²] times δ u_e², slack_weight [s/m] times an excess in m/s; the terminal ½(x_e,N² + y_e,N²)
  // reads the errors in m as paper 000's eq. 9 does). The violation is the larger of the input
  // tube's excess (dimensionless) and the terminal set's (m/s), both held to the one
  // constraint_tolerance as SI numbers, so it is declared dimensionless as that tolerance is.
  SolverUnits solver_units() const override { return {"1", "1"}; }

  void Reset(const Observation& first, const ReferencePoint& reference) override;
  void Compute(const ControllerInput& in, ControllerOutput& out) override;
  // One tick from an error measured by the caller (e0 of the point look_ahead ahead of the axle)
  // and the reference's held motion; `pose` is the robot's pose for the predicted horizon. What
  // Compute does after measuring the tracking error; formation-dmpc drives each robot with it.
  // `out` as for Compute (command 2, diagnostics 4).
  void ComputeFromError(const Eigen::Vector3d& e0, const ReferenceMotion& reference, const Eigen::Vector3d& pose,
                        ControllerOutput& out);

  // The plan applied at the last tick (z of tube_mpc_problem.h), for tests and benchmarks.
  const std::vector<double>& last_plan() const { return plan_; }
  // The input tube U_tube = {|v|/a + |ω|/b ≤ λ_tube}: its measure of a velocity and its size, so
  // that a cascade can tell whether the robot's actual velocity stays in it (CascadeController).
  double InputTubeMeasure(double v, double omega) const { return problem_.InputTube(v, omega); }
  double input_tube_size() const { return settings_.lambda_tube; }

 private:
  static double ObjectiveCallback(unsigned n, const double* z, double* gradient, void* data);
  static void ConstraintCallback(unsigned m, double* values, unsigned n, const double* z, double* jacobian,
                                 void* data);
  void ReadTunables() override;
  // Runs the chosen solver from `candidate_` (the guess) in place; returns its status code.
  int Solve(SolverReport& report);

  TubeMpcSettings settings_;
  KanayamaGains gains_;
  RmpcSolver solver_ = RmpcSolver::kNlopt;
  bool warm_start_ = true;
  double constraint_tolerance_ = 1e-6;

  TubeMpcProblem problem_;
  nlopt::opt optimizer_;
  GaussNewtonRti rti_;
  GaussNewtonOptions rti_options_;

  std::vector<double> plan_;       // last applied plan (warm start)
  bool have_plan_ = false;
  std::vector<double> candidate_;  // the solve's iterate
};

// `rmpc` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry RmpcEntry();

// What the codes of SolverReport::status mean for rmpc's solvers (NLopt, gauss-newton-rti): the
// description of a solver_status diagnostic (formation-dmpc's per-robot ones).
const char* SolverStatusCodes();

}  // namespace wmrlab

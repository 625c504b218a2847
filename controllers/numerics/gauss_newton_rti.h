#pragma once
// Gauss-Newton SQP for the tube MPC horizon problem (controllers/numerics/tube_mpc_problem.h), run as a
// real-time iteration (Diehl, Bock, Schlöder 2005: one or a few SQP steps per control tick from
// the shifted previous solution, instead of solving to convergence).
//
// The cost is a sum of squares J(z) = ‖r(z)‖² (+ ρ s), so each step solves the QP
//   min_Δ  ½ Δᵀ (2 J_rᵀ J_r + M) Δ + (2 J_rᵀ r + ρ e_s)ᵀ Δ
//   s.t.   c(z) + ∇c(z) Δ ≤ 0   (input tube exact, it is linear; terminal set linearised)
//          s + Δ_s ≥ 0          (soft terminal set only)
// with the exact residual Jacobian J_r, and takes the full step z ← z + Δ. M is a small proximal
// (Levenberg-Marquardt) term, `regularization` on the inputs and ρ on the slack, which keeps the
// QP strictly convex where the cost is flat (paper-eq9 does not penalise ω) without moving the
// fixed points: at a fixed point Δ = 0, so z satisfies the KKT conditions of the Gauss-Newton
// model. Iterated to convergence this is a full Gauss-Newton SQP (checked against NLopt's SLSQP
// in the tests). The QP is solved stage-wise by controllers/numerics/riccati_qp.h (the default:
// O(N) per active-set step) or condensed by controllers/numerics/dense_qp.h (O(N³): forming
// 2 J_rᵀ J_r and factorising it); both return the same step.
//
// Bounded worst case: max_iterations SQP steps, each QP at most 10 (n + m) + 10 active-set
// steps (a QP that hits it is a failed solve, kQpIterationLimit); no wall-clock cap, which
// would make a run's result depend on the machine's load.
//
// Sized once in the constructor; Solve does not allocate.

#include <Eigen/Core>

#include <vector>

#include "controllers/numerics/dense_qp.h"
#include "controllers/numerics/riccati_qp.h"
#include "controllers/numerics/tube_mpc_problem.h"

namespace wmrlab {

enum class GaussNewtonQp { kRiccati, kDense };

struct GaussNewtonOptions {
  int max_iterations = 1;         // SQP steps per call (1 = real-time iteration)
  double step_tolerance = 1e-8;   // stop when ‖Δ‖∞ ≤ step_tolerance (1 + ‖z‖∞)
  double regularization = 1e-9;   // proximal weight on the inputs [cost per (m/s)², (rad/s)²]
  GaussNewtonQp qp = GaussNewtonQp::kRiccati;
};

// What Solve returns; codes go to SolverReport.status.
enum class GaussNewtonStatus : int {
  kConverged = 1,        // the last step was below step_tolerance
  kIterationBudget = 2,  // max_iterations steps taken (the normal outcome of a real-time iteration)
  kQpInfeasible = -1,    // the linearised constraints admit no step
  kQpNotConvex = -2,
  kQpIterationLimit = -3,
};

class GaussNewtonRti {
 public:
  explicit GaussNewtonRti(const TubeMpcProblem& problem);

  // Improves z (variable_count() values) in place.
  GaussNewtonStatus Solve(TubeMpcProblem& problem, double* z, const GaussNewtonOptions& options);

  int iterations() const { return iterations_; }        // SQP steps of the last Solve
  int qp_iterations() const { return qp_iterations_; }  // active-set steps, summed

 private:
  // Fills the QP's step_ (n_ values); the status of the QP.
  DenseQpStatus DenseStep(TubeMpcProblem& problem, const double* z, const GaussNewtonOptions& options);
  DenseQpStatus RiccatiStep(TubeMpcProblem& problem, const double* z, const GaussNewtonOptions& options);

  int n_ = 0, m_ = 0, p_ = 0;
  bool slack_ = false;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> residual_jacobian_, constraint_jacobian_;
  Eigen::VectorXd residuals_, constraint_values_;
  Eigen::MatrixXd hessian_, qp_rows_;
  Eigen::VectorXd gradient_, qp_bounds_, step_;
  DenseQp qp_;
  RiccatiQp riccati_;
  std::vector<TubeMpcProblem::StageModel> stage_models_;
  TubeMpcProblem::TerminalModel terminal_model_;
  int iterations_ = 0;
  int qp_iterations_ = 0;
};

}  // namespace wmrlab

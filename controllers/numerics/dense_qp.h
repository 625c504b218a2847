#pragma once
// A small dense, strictly convex quadratic program
//   min_x ½ xᵀ H x + gᵀ x   s.t.   A x ≤ b      (H symmetric positive definite, n × n; A m × n)
// solved by the dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983):
// start at the unconstrained minimum, repeatedly add the most violated constraint, dropping
// constraints whose multipliers would turn negative, keeping the factorisation
// Jᵀ N_active = [R; 0] (J = L⁻ᵀ Q, L the Cholesky factor of H) up to date with Givens rotations.
// Dual feasibility holds throughout, so the first primal-feasible point is optimal; with few
// active constraints (an MPC warm-started near its solution) it takes a handful of O(n²) steps.
//
// Sized once with Resize; Solve does not allocate.

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace wmrlab {

enum class DenseQpStatus { kSolved, kInfeasible, kNotPositiveDefinite, kIterationLimit };

const char* ToString(DenseQpStatus status);

// Goldfarb-Idnani's partial step, shared by this solver and controllers/numerics/riccati_qp.h: the
// largest t keeping every active multiplier u_j − t r_j ≥ 0 (j < active), and the position
// that limits it (t = ∞ and drop = −1 when none does).
struct MultiplierStep {
  double t;
  int drop;
};
MultiplierStep LargestMultiplierStep(const Eigen::VectorXd& u, const Eigen::VectorXd& r, int active);

class DenseQp {
 public:
  void Resize(int variables, int constraints);
  int variables() const { return static_cast<int>(x_.size()); }
  int constraints() const { return static_cast<int>(slack_.size()); }

  // Solves the QP; `A` and `b` hold `constraints()` rows. x receives the minimiser (or the last
  // iterate when not solved). `feasibility_tolerance` is the accepted A x − b (absolute).
  DenseQpStatus Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A,
                      const Eigen::VectorXd& b, Eigen::VectorXd& x, double feasibility_tolerance = 1e-10);

  int iterations() const { return iterations_; }        // add and drop steps taken
  int active_count() const { return active_count_; }    // constraints active at the solution
  // Multiplier of each constraint at the solution (0 for inactive ones), valid after kSolved.
  const Eigen::VectorXd& multipliers() const { return multipliers_; }

 private:
  bool AddConstraint();
  void DropConstraint(int position);

  Eigen::LLT<Eigen::MatrixXd> cholesky_;
  Eigen::MatrixXd J_;        // n × n
  Eigen::MatrixXd R_;        // n × n, upper triangular in its leading active_count_ block
  Eigen::VectorXd x_, d_, z_, r_, u_, slack_, multipliers_, normal_;
  Eigen::VectorXi active_;   // indices of the active constraints, first active_count_ entries
  Eigen::Matrix<bool, Eigen::Dynamic, 1> is_active_;
  int active_count_ = 0;
  int iterations_ = 0;
};

}  // namespace wmrlab

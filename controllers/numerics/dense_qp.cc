#include "controllers/numerics/dense_qp.h"

#include <cmath>
#include <limits>

namespace wmrlab {

const char* ToString(DenseQpStatus status) {
  switch (status) {
    case DenseQpStatus::kSolved: return "solved";
    case DenseQpStatus::kInfeasible: return "infeasible";
    case DenseQpStatus::kNotPositiveDefinite: return "not_positive_definite";
    case DenseQpStatus::kIterationLimit: return "iteration_limit";
  }
  return "unknown";
}

MultiplierStep LargestMultiplierStep(const Eigen::VectorXd& u, const Eigen::VectorXd& r, int active) {
  MultiplierStep step{std::numeric_limits<double>::infinity(), -1};
  for (int j = 0; j < active; ++j) {
    if (r[j] > 0.0 && u[j] / r[j] < step.t) {
      step.t = u[j] / r[j];
      step.drop = j;
    }
  }
  return step;
}

void DenseQp::Resize(int variables, int constraints) {
  // Factorising an identity sizes the factor's storage (Eigen's LLT(Index) constructor leaves
  // members uninitialised that a copy would read).
  cholesky_.compute(Eigen::MatrixXd::Identity(variables, variables));
  J_.setZero(variables, variables);
  R_.setZero(variables, variables);
  x_.setZero(variables);
  d_.setZero(variables);
  z_.setZero(variables);
  r_.setZero(variables);
  u_.setZero(variables);
  normal_.setZero(variables);
  slack_.setZero(constraints);
  multipliers_.setZero(constraints);
  active_.setZero(variables);
  is_active_.setConstant(constraints, false);
}

// Appends the constraint whose normal gave d_ = Jᵀ n: rotates d_[q..n) onto d_[q] (columns of J
// rotated alike) and stores d_[0..q] as R's new column. False if n depends on the active normals.
bool DenseQp::AddConstraint() {
  const int n = variables();
  const int q = active_count_;
  for (int j = n - 1; j > q; --j) {
    const double a = d_[j - 1], b = d_[j];
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h, s = b / h;
    d_[j - 1] = h;
    d_[j] = 0.0;
    for (int k = 0; k < n; ++k) {
      const double left = J_(k, j - 1), right = J_(k, j);
      J_(k, j - 1) = c * left + s * right;
      J_(k, j) = -s * left + c * right;
    }
  }
  if (std::fabs(d_[q]) <= std::numeric_limits<double>::epsilon() * d_.head(q + 1).cwiseAbs().maxCoeff()) return false;
  R_.col(q).head(q + 1) = d_.head(q + 1);
  ++active_count_;
  return true;
}

// Removes the active constraint at `position` and restores R's triangular form.
void DenseQp::DropConstraint(int position) {
  const int n = variables();
  const int q = active_count_;
  is_active_[active_[position]] = false;
  for (int k = position; k + 1 < q; ++k) {
    active_[k] = active_[k + 1];
    u_[k] = u_[k + 1];
    R_.col(k).head(q) = R_.col(k + 1).head(q);
  }
  // R is now upper Hessenberg from column `position`: rotate rows j, j+1 to clear R(j+1, j).
  for (int j = position; j + 1 < q; ++j) {
    const double a = R_(j, j), b = R_(j + 1, j);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h, s = b / h;
    for (int k = j; k + 1 < q; ++k) {
      const double top = R_(j, k), bottom = R_(j + 1, k);
      R_(j, k) = c * top + s * bottom;
      R_(j + 1, k) = -s * top + c * bottom;
    }
    for (int k = 0; k < n; ++k) {
      const double left = J_(k, j), right = J_(k, j + 1);
      J_(k, j) = c * left + s * right;
      J_(k, j + 1) = -s * left + c * right;
    }
  }
  R_.col(q - 1).setZero();
  --active_count_;
}

DenseQpStatus DenseQp::Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A,
                             const Eigen::VectorXd& b, Eigen::VectorXd& x, double feasibility_tolerance) {
  const int n = variables(), m = constraints();
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  iterations_ = 0;
  active_count_ = 0;
  is_active_.setConstant(false);
  multipliers_.setZero();

  cholesky_.compute(H);
  if (cholesky_.info() != Eigen::Success) return DenseQpStatus::kNotPositiveDefinite;
  x_ = -g;
  cholesky_.solveInPlace(x_);  // the unconstrained minimum
  J_.setIdentity();
  cholesky_.matrixU().solveInPlace(J_);  // J = L⁻ᵀ (Lᵀ = matrixU)
  R_.setZero();

  const int iteration_limit = 10 * (n + m) + 10;
  DenseQpStatus status = DenseQpStatus::kSolved;
  for (;;) {
    // Most violated inactive constraint; slack s_i = b_i − A_i x (feasible when ≥ 0).
    slack_.noalias() = b - A * x_;
    int p = -1;
    double worst = -feasibility_tolerance;
    for (int i = 0; i < m; ++i) {
      if (!is_active_[i] && slack_[i] < worst) {
        worst = slack_[i];
        p = i;
      }
    }
    if (p < 0) break;  // primal feasible, dual feasible: optimal

    // In Goldfarb-Idnani's form the constraint is n_pᵀ x ≥ −b_p with n_p = −A_pᵀ.
    normal_ = -A.row(p).transpose();
    double slack_p = slack_[p];
    double u_new = 0.0;  // multiplier of the constraint being added
    bool added = false;
    while (!added) {
      if (++iterations_ > iteration_limit) {
        status = DenseQpStatus::kIterationLimit;
        break;
      }
      const int q = active_count_;
      d_.noalias() = J_.transpose() * normal_;
      z_.noalias() = J_.rightCols(n - q) * d_.tail(n - q);  // primal step direction
      if (q > 0) {
        r_.head(q) = R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().solve(d_.head(q));  // dual direction
      }
      // Partial step: the largest step keeping every active multiplier ≥ 0.
      const auto [t1, drop] = LargestMultiplierStep(u_, r_, q);
      // Full step: makes constraint p active.
      const double curvature = z_.dot(normal_);
      const double t2 = z_.squaredNorm() > std::numeric_limits<double>::epsilon() * std::numeric_limits<double>::epsilon()
                            && curvature > 0.0
                            ? -slack_p / curvature
                            : kInfinity;
      const double t = std::min(t1, t2);
      if (t == kInfinity) {
        status = DenseQpStatus::kInfeasible;
        break;
      }
      if (q > 0) u_.head(q) -= t * r_.head(q);
      u_new += t;
      if (t2 == kInfinity) {  // a dual step only
        DropConstraint(drop);
        continue;
      }
      x_ += t * z_;
      if (t == t2) {
        if (!AddConstraint()) {
          status = DenseQpStatus::kInfeasible;
          break;
        }
        active_[q] = p;
        u_[q] = u_new;
        is_active_[p] = true;
        added = true;
      } else {
        DropConstraint(drop);
        slack_p = b[p] - A.row(p).dot(x_);
      }
    }
    if (status != DenseQpStatus::kSolved) break;
  }
  x = x_;
  if (status == DenseQpStatus::kSolved)
    for (int j = 0; j < active_count_; ++j) multipliers_[active_[j]] = u_[j];
  return status;
}

}  // namespace wmrlab

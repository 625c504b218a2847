#include "controllers/numerics/gauss_newton_rti.h"

#include <algorithm>
#include <cmath>

namespace wmrlab {

GaussNewtonRti::GaussNewtonRti(const TubeMpcProblem& problem)
    : n_(problem.variable_count()),
      m_(problem.constraint_count()),
      p_(problem.residual_count()),
      slack_(problem.has_slack()) {
  const int qp_rows = m_ + (slack_ ? 1 : 0);
  residual_jacobian_.setZero(p_, n_);
  constraint_jacobian_.setZero(std::max(m_, 1), n_);
  residuals_.setZero(p_);
  constraint_values_.setZero(std::max(m_, 1));
  hessian_.setZero(n_, n_);
  qp_rows_.setZero(qp_rows, n_);
  gradient_.setZero(n_);
  qp_bounds_.setZero(qp_rows);
  step_.setZero(n_);
  qp_.Resize(n_, qp_rows);
  riccati_.Resize(problem.horizon(), problem.terminal_face_count(), slack_);
  stage_models_.resize(static_cast<std::size_t>(problem.horizon()));
}

DenseQpStatus GaussNewtonRti::DenseStep(TubeMpcProblem& problem, const double* z, const GaussNewtonOptions& options) {
  const double slack_weight = problem.settings().slack_weight;
  problem.Residuals(z, residuals_.data(), residual_jacobian_.data());
  if (m_ > 0) problem.Constraints(z, constraint_values_.data(), constraint_jacobian_.data());

  // H = 2 J_rᵀ J_r + M, g = 2 J_rᵀ r (+ ρ on the slack).
  hessian_.setZero();
  hessian_.selfadjointView<Eigen::Lower>().rankUpdate(residual_jacobian_.transpose(), 2.0);
  for (int col = 1; col < n_; ++col)
    for (int row = 0; row < col; ++row) hessian_(row, col) = hessian_(col, row);
  gradient_.noalias() = 2.0 * residual_jacobian_.transpose() * residuals_;
  for (int j = 0; j < n_; ++j) hessian_(j, j) += options.regularization;
  if (slack_) {
    hessian_(n_ - 1, n_ - 1) += slack_weight;
    gradient_[n_ - 1] += slack_weight;
  }

  // ∇c Δ ≤ −c(z), and −Δ_s ≤ s.
  if (m_ > 0) {
    qp_rows_.topRows(m_) = constraint_jacobian_.topRows(m_);
    qp_bounds_.head(m_) = -constraint_values_.head(m_);
  }
  if (slack_) {
    qp_rows_.row(m_).setZero();
    qp_rows_(m_, n_ - 1) = -1.0;
    qp_bounds_[m_] = z[n_ - 1];
  }
  const DenseQpStatus status = qp_.Solve(hessian_, gradient_, qp_rows_, qp_bounds_, step_);
  qp_iterations_ += qp_.iterations();
  return status;
}

// The same QP stage by stage: Q_i = 2 J_eᵀ J_e, S_i = 2 J_uᵀ J_e, R_i = 2 J_uᵀ J_u + M, q_i = 2 J_eᵀ r,
// s_i = 2 J_uᵀ r of each stage's residuals; the input tube's faces at u_i; the terminal faces at e_N.
DenseQpStatus GaussNewtonRti::RiccatiStep(TubeMpcProblem& problem, const double* z, const GaussNewtonOptions& options) {
  const TubeMpcSettings& settings = problem.settings();
  problem.StageModels(z, stage_models_.data(), terminal_model_);
  for (int f = 0; f < RiccatiQp::kStageRows; ++f) riccati_.D.row(f) = problem.InputFaceNormal(f).transpose();
  std::vector<RiccatiQp::Stage>& stages = riccati_.stages();
  for (int i = 0; i < problem.horizon(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const TubeMpcProblem::StageModel& model = stage_models_[k];
    RiccatiQp::Stage& stage = stages[k];
    stage.A = model.A;
    stage.B = model.B;
    stage.Q.noalias() = 2.0 * model.Je.transpose() * model.Je;
    stage.S.noalias() = 2.0 * model.Ju.transpose() * model.Je;
    stage.R.noalias() = 2.0 * model.Ju.transpose() * model.Ju;
    stage.R.diagonal().array() += options.regularization;
    stage.q.noalias() = 2.0 * model.Je.transpose() * model.r;
    stage.s.noalias() = 2.0 * model.Ju.transpose() * model.r;
    const Eigen::Vector2d u(z[2 * i], z[2 * i + 1]);
    stage.d = Eigen::Vector4d::Constant(settings.lambda_tube) - riccati_.D * u;
  }
  riccati_.P_N.noalias() = 2.0 * terminal_model_.Je.transpose() * terminal_model_.Je;
  riccati_.p_N.noalias() = 2.0 * terminal_model_.Je.transpose() * terminal_model_.r;
  const double slack = slack_ ? z[n_ - 1] : 0.0;
  const double bound = settings.TerminalBound();
  for (int f = 0; f < problem.terminal_face_count(); ++f) {
    riccati_.C.row(f) = problem.TerminalFaceNormal(f).transpose();
    riccati_.terminal_bound[f] = -(riccati_.C.row(f).dot(terminal_model_.e) - bound - slack);
  }
  if (slack_) {
    riccati_.h_s = settings.slack_weight + options.regularization;
    riccati_.g_s = settings.slack_weight;
    riccati_.slack_value = slack;
  }
  const DenseQpStatus status = riccati_.Solve(step_.data());
  qp_iterations_ += riccati_.iterations();
  return status;
}

GaussNewtonStatus GaussNewtonRti::Solve(TubeMpcProblem& problem, double* z, const GaussNewtonOptions& options) {
  iterations_ = 0;
  qp_iterations_ = 0;
  GaussNewtonStatus status = GaussNewtonStatus::kIterationBudget;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const DenseQpStatus qp_status =
        options.qp == GaussNewtonQp::kRiccati ? RiccatiStep(problem, z, options) : DenseStep(problem, z, options);
    if (qp_status != DenseQpStatus::kSolved) {
      status = qp_status == DenseQpStatus::kInfeasible          ? GaussNewtonStatus::kQpInfeasible
               : qp_status == DenseQpStatus::kNotPositiveDefinite ? GaussNewtonStatus::kQpNotConvex
                                                                  : GaussNewtonStatus::kQpIterationLimit;
      break;
    }
    double largest_step = 0.0, largest_value = 0.0;
    for (int j = 0; j < n_; ++j) {
      z[j] += step_[j];
      largest_step = std::max(largest_step, std::fabs(step_[j]));
      largest_value = std::max(largest_value, std::fabs(z[j]));
    }
    ++iterations_;
    if (largest_step <= options.step_tolerance * (1.0 + largest_value)) {
      status = GaussNewtonStatus::kConverged;
      break;
    }
  }
  return status;
}

}  // namespace wmrlab

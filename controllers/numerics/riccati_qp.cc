#include "controllers/numerics/riccati_qp.h"

#include <cmath>
#include <limits>

namespace wmrlab {

void RiccatiQp::Resize(int horizon, int terminal_faces, bool slack) {
  const auto stages = static_cast<std::size_t>(horizon);
  stages_.assign(stages, Stage{});
  terminal_faces_ = terminal_faces;
  slack_ = slack;
  C.setZero(terminal_faces, 3);
  terminal_bound.setZero(terminal_faces);
  K_.assign(stages, Eigen::Matrix<double, 2, 3>::Zero());
  M_.assign(stages, Eigen::Matrix<double, 2, 3>::Zero());
  R_tilde_.assign(stages, Eigen::LLT<Eigen::Matrix2d>(Eigen::Matrix2d::Identity()));
  k_.assign(stages, Eigen::Vector2d::Zero());
  lin_s_.assign(stages, Eigen::Vector2d::Zero());
  for (Point* point : {&x_, &w_, &direction_}) point->du.setZero(2 * horizon);
  const int n = 2 * horizon + (slack ? 1 : 0);  // at most n independent active rows
  const int m = constraint_count();
  L_.setZero(n, n);
  u_.setZero(n);
  r_.setZero(n);
  coupling_.setZero(n);
  slack_rows_.setZero(m);
  active_.setZero(n);
  is_active_.setConstant(m, false);
}

bool RiccatiQp::Factorise() {
  // P_{i} = Q_i + A_iᵀ P_{i+1} A_i − M_iᵀ R̃_i⁻¹ M_i, from P_N; stage 0's P is not needed (δe_0 = 0).
  Eigen::Matrix3d P = P_N;
  for (int i = horizon() - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Stage& stage = stages_[k];
    const Eigen::Matrix<double, 2, 3> BtP = stage.B.transpose() * P;
    Eigen::Matrix2d R_tilde = stage.R + BtP * stage.B;
    R_tilde_[k].compute(R_tilde);
    if (R_tilde_[k].info() != Eigen::Success) return false;
    M_[k] = stage.S + BtP * stage.A;
    K_[k] = -R_tilde_[k].solve(M_[k]);
    if (i > 0) {
      const Eigen::Matrix3d next = stage.Q + stage.A.transpose() * P * stage.A + M_[k].transpose() * K_[k];
      P = 0.5 * (next + next.transpose());
    }
  }
  return true;
}

void RiccatiQp::Minimise(bool cost_gradient, Point& x) {
  // Backward: k_i = −R̃_i⁻¹ (s_i + B_iᵀ p_{i+1}), p_i = q_i + A_iᵀ p_{i+1} + M_iᵀ k_i.
  Eigen::Vector3d p = cost_gradient ? p_N : lin_p_;
  for (int i = horizon() - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Stage& stage = stages_[k];
    const Eigen::Vector2d s = cost_gradient ? stage.s : lin_s_[k];
    k_[k] = -R_tilde_[k].solve(s + stage.B.transpose() * p);
    if (i > 0) {
      p = stage.A.transpose() * p + M_[k].transpose() * k_[k];
      if (cost_gradient) p += stage.q;
    }
  }
  // Forward from δe_0 = 0: δu_i = K_i δe_i + k_i.
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  for (int i = 0; i < horizon(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Vector2d du = K_[k] * e + k_[k];
    x.du.segment<2>(2 * i) = du;
    e = stages_[k].A * e + stages_[k].B * du;
  }
  x.de_N = e;
  x.ds = slack_ ? -(cost_gradient ? g_s : lin_g_) / h_s : 0.0;
}

void RiccatiQp::ClearLinear() {
  for (Eigen::Vector2d& s : lin_s_) s.setZero();
  lin_p_.setZero();
  lin_g_ = 0.0;
}

void RiccatiQp::AddRowToLinear(int row, double weight) {
  const int stage_rows = kStageRows * horizon();
  if (row < stage_rows) {
    lin_s_[static_cast<std::size_t>(row / kStageRows)] += weight * D.row(row % kStageRows).transpose();
  } else if (row < stage_rows + terminal_faces_) {
    lin_p_ += weight * C.row(row - stage_rows).transpose();
    if (slack_) lin_g_ -= weight;
  } else {
    lin_g_ -= weight;  // the slack bound −δs ≤ s
  }
}

double RiccatiQp::RowDot(int row, const Point& x) const {
  const int stage_rows = kStageRows * horizon();
  if (row < stage_rows) return D.row(row % kStageRows).dot(x.du.segment<2>(2 * (row / kStageRows)));
  if (row < stage_rows + terminal_faces_) return C.row(row - stage_rows).dot(x.de_N) - (slack_ ? x.ds : 0.0);
  return -x.ds;
}

double RiccatiQp::RowBound(int row) const {
  const int stage_rows = kStageRows * horizon();
  if (row < stage_rows) return stages_[static_cast<std::size_t>(row / kStageRows)].d[row % kStageRows];
  if (row < stage_rows + terminal_faces_) return terminal_bound[row - stage_rows];
  return slack_value;
}

double RiccatiQp::multiplier(int row) const {
  for (int j = 0; j < active_count_; ++j)
    if (active_[j] == row) return u_[j];
  return 0.0;
}

// Removes the active row at `position`: its row of L goes, and Givens rotations on the columns
// clear the superdiagonal the shift leaves, so L Lᵀ stays A_W H⁻¹ A_Wᵀ of the remaining rows.
void RiccatiQp::DropActive(int position) {
  const int q = active_count_;
  is_active_[active_[position]] = false;
  for (int k = position; k + 1 < q; ++k) {
    active_[k] = active_[k + 1];
    u_[k] = u_[k + 1];
    L_.row(k).head(k + 2) = L_.row(k + 1).head(k + 2);
  }
  for (int k = position; k + 1 < q; ++k) {
    const double a = L_(k, k), b = L_(k, k + 1);
    if (b == 0.0) continue;
    const double h = std::hypot(a, b);
    const double c = a / h, s = b / h;
    for (int row = k; row + 1 < q; ++row) {
      const double left = L_(row, k), right = L_(row, k + 1);
      L_(row, k) = c * left + s * right;
      L_(row, k + 1) = -s * left + c * right;
    }
  }
  L_.row(q - 1).setZero();
  L_.col(q - 1).setZero();
  --active_count_;
}

DenseQpStatus RiccatiQp::Solve(double* step, double feasibility_tolerance) {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  constexpr double kEpsilon = std::numeric_limits<double>::epsilon();
  const int N = horizon(), m = constraint_count();
  const int n = 2 * N + (slack_ ? 1 : 0);
  iterations_ = 0;
  active_count_ = 0;
  is_active_.setConstant(false);
  if (slack_ && !(h_s > 0.0)) return DenseQpStatus::kNotPositiveDefinite;
  if (!Factorise()) return DenseQpStatus::kNotPositiveDefinite;
  Minimise(true, x_);  // the unconstrained minimum

  const int iteration_limit = 10 * (n + m) + 10;
  DenseQpStatus status = DenseQpStatus::kSolved;
  for (;;) {
    // Most violated inactive row; slack b − a x (feasible when ≥ 0), as dense_qp.cc.
    int p = -1;
    double worst = -feasibility_tolerance;
    for (int row = 0; row < m; ++row) {
      if (is_active_[row]) continue;
      const double slack = RowBound(row) - RowDot(row, x_);
      slack_rows_[row] = slack;
      if (slack < worst) {
        worst = slack;
        p = row;
      }
    }
    if (p < 0) break;

    // w = −H⁻¹ a_p, and a_pᵀ H⁻¹ a_p.
    ClearLinear();
    AddRowToLinear(p, 1.0);
    Minimise(false, w_);
    const double a_H_a = -RowDot(p, w_);
    if (!(a_H_a > 0.0)) {
      status = DenseQpStatus::kInfeasible;
      break;
    }
    double slack_p = slack_rows_[p];
    double u_new = 0.0;
    bool added = false;
    while (!added) {
      if (++iterations_ > iteration_limit) {
        status = DenseQpStatus::kIterationLimit;
        break;
      }
      const int q = active_count_;
      // coupling = A_W H⁻¹ a_p; r = S⁻¹ coupling (dual direction: the active multipliers fall by t r).
      for (int j = 0; j < q; ++j) coupling_[j] = -RowDot(active_[j], w_);
      r_.head(q) = coupling_.head(q);
      if (q > 0) {
        L_.topLeftCorner(q, q).triangularView<Eigen::Lower>().solveInPlace(r_.head(q));
        L_.topLeftCorner(q, q).triangularView<Eigen::Lower>().transpose().solveInPlace(r_.head(q));
      }
      // Primal direction −H⁻¹ (a_p − A_Wᵀ r): x moves by t times it.
      ClearLinear();
      AddRowToLinear(p, 1.0);
      for (int j = 0; j < q; ++j) AddRowToLinear(active_[j], -r_[j]);
      Minimise(false, direction_);
      const double curvature = -RowDot(p, direction_);  // a_pᵀ H⁻¹ (a_p − A_Wᵀ r) ≥ 0

      const auto [t1, drop] = LargestMultiplierStep(u_, r_, q);
      // a_p depends on the active rows (in H⁻¹'s metric) when the curvature vanishes.
      // With n rows active the null space is empty: only a dual step is left (dense_qp's z = 0).
      const double t2 = q < n && curvature > 64.0 * kEpsilon * a_H_a ? -slack_p / curvature : kInfinity;
      const double t = std::min(t1, t2);
      if (t == kInfinity) {
        status = DenseQpStatus::kInfeasible;
        break;
      }
      if (q > 0) u_.head(q) -= t * r_.head(q);
      u_new += t;
      if (t2 == kInfinity) {  // a dual step only
        DropActive(drop);
        continue;
      }
      x_.du += t * direction_.du;
      x_.ds += t * direction_.ds;
      x_.de_N += t * direction_.de_N;
      if (t == t2) {
        // Append a_p: S's new row [cᵀ, a_pᵀ H⁻¹ a_p] gives L's row [l, √(a_pᵀH⁻¹a_p − ‖l‖²)], L l = c.
        Eigen::Ref<Eigen::VectorXd> l = r_.head(q);
        l = coupling_.head(q);
        if (q > 0) L_.topLeftCorner(q, q).triangularView<Eigen::Lower>().solveInPlace(l);
        const double pivot = a_H_a - (q > 0 ? l.squaredNorm() : 0.0);
        if (!(pivot > 64.0 * kEpsilon * a_H_a)) {
          status = DenseQpStatus::kInfeasible;
          break;
        }
        L_.row(q).head(q) = l.transpose();
        L_(q, q) = std::sqrt(pivot);
        active_[q] = p;
        u_[q] = u_new;
        is_active_[p] = true;
        ++active_count_;
        added = true;
      } else {
        DropActive(drop);
        slack_p = RowBound(p) - RowDot(p, x_);
      }
    }
    if (status != DenseQpStatus::kSolved) break;
  }
  for (int j = 0; j < 2 * N; ++j) step[j] = x_.du[j];
  if (slack_) step[2 * N] = x_.ds;
  return status;
}

}  // namespace wmrlab

#pragma once
// The QP of one Gauss-Newton step of the tube MPC (controllers/numerics/gauss_newton_rti.h) solved
// in its stage-wise form, so that the cost grows linearly in the horizon N instead of the
// condensed form's N³ (forming 2 J_rᵀ J_r alone is O(N³); dense_qp.h factorises a 2N × 2N matrix):
//
//   min  Σ_{i<N} ½ [δe_i; δu_i]ᵀ [Q_i S_iᵀ; S_i R_i] [δe_i; δu_i] + q_iᵀ δe_i + s_iᵀ δu_i
//        + ½ δe_Nᵀ P_N δe_N + p_Nᵀ δe_N + ½ h_s δs² + g_s δs
//   s.t. δe_{i+1} = A_i δe_i + B_i δu_i,  δe_0 = 0            (eliminated: δu is the variable)
//        D δu_i ≤ d_i                       (input tube, 4 rows per stage)
//        C_f δe_N − c_s δs ≤ b_f            (terminal set faces; c_s = 1 with a slack)
//        −δs ≤ s                            (slack bound, with a slack)
//
// Method: the dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983), the
// one dense_qp.h runs, in its range-space form: every product with H⁻¹ (H the condensed
// Hessian, never formed) is one pass of the LQ Riccati recursion factorised once per QP
// (Rao, Wright, Rawlings 1998), O(N); the active set enters only through the Cholesky factor of
// S = A_W H⁻¹ A_Wᵀ (one row per active constraint), appended on an add and restored with Givens
// rotations on a drop. An active-set step costs two Riccati passes plus O(|W|²); with the few
// active constraints of a warm-started MPC the whole QP is linear in N. The iterates, the
// multipliers and the stopping rule are those of dense_qp.h, so both return the same solution
// (tests/controllers/numerics/riccati_qp_test.cc checks it against dense_qp on random stages).
//
// Sized once with Resize; Solve does not allocate.

#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "controllers/numerics/dense_qp.h"

namespace wmrlab {

class RiccatiQp {
 public:
  static constexpr int kStageRows = 4;

  struct Stage {
    Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
    Eigen::Matrix<double, 3, 2> B = Eigen::Matrix<double, 3, 2>::Zero();
    Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
    Eigen::Matrix<double, 2, 3> S = Eigen::Matrix<double, 2, 3>::Zero();
    Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    Eigen::Vector2d s = Eigen::Vector2d::Zero();
    Eigen::Vector4d d = Eigen::Vector4d::Zero();  // right side of D δu_i ≤ d_i
  };

  // horizon N ≥ 1, terminal faces ≥ 0, with or without a slack.
  void Resize(int horizon, int terminal_faces, bool slack);
  int horizon() const { return static_cast<int>(stages_.size()); }
  int constraint_count() const { return kStageRows * horizon() + terminal_faces_ + (slack_ ? 1 : 0); }

  // The problem's data, filled by the caller before Solve.
  std::vector<Stage>& stages() { return stages_; }
  Eigen::Matrix<double, kStageRows, 2> D = Eigen::Matrix<double, kStageRows, 2>::Zero();
  Eigen::Matrix3d P_N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d p_N = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, Eigen::Dynamic, 3> C;  // terminal faces × 3
  Eigen::VectorXd terminal_bound;               // b_f
  double h_s = 1.0, g_s = 0.0, slack_value = 0.0;  // slack's curvature, gradient and current value s

  // Writes δu (2N values) and, with a slack, δs into step[2N].
  DenseQpStatus Solve(double* step, double feasibility_tolerance = 1e-10);

  int iterations() const { return iterations_; }
  int active_count() const { return active_count_; }
  // Multiplier of constraint row j (stage rows 4i + f, then terminal faces, then the slack bound)
  // at the solution, 0 for inactive rows; valid after kSolved.
  double multiplier(int row) const;

 private:
  // A point (or direction) of the QP: δu, δs and the δe_N it produces.
  struct Point {
    Eigen::VectorXd du;
    double ds = 0.0;
    Eigen::Vector3d de_N = Eigen::Vector3d::Zero();
  };
  bool Factorise();
  // x = argmin ½ xᵀ H x + vᵀ x for v given stage-wise in lin_s_ (and lin_q_ when with_state, the
  // cost's gradient), lin_p_, lin_g_: one backward and one forward Riccati pass.
  void Minimise(bool with_state, Point& x);
  void ClearLinear();
  void AddRowToLinear(int row, double weight);  // v += weight · a_row
  double RowDot(int row, const Point& x) const;  // a_rowᵀ x
  double RowBound(int row) const;
  void DropActive(int position);

  std::vector<Stage> stages_;
  int terminal_faces_ = 0;
  bool slack_ = false;
  // Riccati factors: K_i, M_i = S_i + B_iᵀ P_{i+1} A_i and the Cholesky factor of
  // R̃_i = R_i + B_iᵀ P_{i+1} B_i.
  std::vector<Eigen::Matrix<double, 2, 3>> K_, M_;
  std::vector<Eigen::LLT<Eigen::Matrix2d>> R_tilde_;
  std::vector<Eigen::Vector2d> k_;
  // The linear terms of the next Minimise.
  std::vector<Eigen::Vector2d> lin_s_;
  Eigen::Vector3d lin_p_ = Eigen::Vector3d::Zero();
  double lin_g_ = 0.0;

  Point x_, w_, direction_;
  Eigen::MatrixXd L_;  // Cholesky factor of A_W H⁻¹ A_Wᵀ, lower, leading active_count_ block
  Eigen::VectorXd u_, r_, coupling_, slack_rows_;
  Eigen::VectorXi active_;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> is_active_;
  int active_count_ = 0;
  int iterations_ = 0;
};

}  // namespace wmrlab

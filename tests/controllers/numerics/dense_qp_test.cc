#include "controllers/numerics/dense_qp.h"

#include <random>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

// Random strictly convex QPs with a known feasible point: the solution must satisfy the KKT
// conditions H x + g + Aᵀ λ = 0, A x ≤ b, λ ≥ 0, λ_i (b − A x)_i = 0.
TEST(DenseQp, SolutionsSatisfyTheKktConditions) {
  std::mt19937 rng(17);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 2 + trial % 19, m = 1 + (trial * 7) % 45;
    Eigen::MatrixXd M(n, n), A(m, n);
    Eigen::VectorXd g(n), b(m), feasible(n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) M(i, j) = normal(rng);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = normal(rng);
    for (int j = 0; j < n; ++j) {
      g[j] = 3.0 * normal(rng);
      feasible[j] = normal(rng);
    }
    // b leaves `feasible` strictly inside, so the QP has a solution; some rows bind.
    for (int i = 0; i < m; ++i) b[i] = A.row(i).dot(feasible) + std::fabs(normal(rng));
    const Eigen::MatrixXd H = M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);

    DenseQp qp;
    qp.Resize(n, m);
    Eigen::VectorXd x(n);
    ASSERT_EQ(qp.Solve(H, g, A, b, x), DenseQpStatus::kSolved) << "trial " << trial;
    const Eigen::VectorXd& lambda = qp.multipliers();
    const Eigen::VectorXd slack = b - A * x;
    EXPECT_GE(slack.minCoeff(), -1e-9) << "trial " << trial;
    EXPECT_GE(lambda.minCoeff(), 0.0) << "trial " << trial;
    EXPECT_LT((H * x + g + A.transpose() * lambda).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + lambda.cwiseAbs().maxCoeff()))
        << "trial " << trial;
    EXPECT_LT(lambda.cwiseProduct(slack).cwiseAbs().maxCoeff(), 1e-8) << "trial " << trial;
    // Optimal, not merely feasible: no feasible random perturbation does better.
    const double best = 0.5 * x.dot(H * x) + g.dot(x);
    for (int k = 0; k < 20; ++k) {
      Eigen::VectorXd y = x;
      for (int j = 0; j < n; ++j) y[j] += 1e-3 * normal(rng);
      if ((b - A * y).minCoeff() < 0) continue;
      EXPECT_GE(0.5 * y.dot(H * y) + g.dot(y), best - 1e-9);
    }
  }
}

TEST(DenseQp, UnconstrainedMinimumWhenNothingBinds) {
  DenseQp qp;
  qp.Resize(2, 1);
  const Eigen::Matrix2d H = Eigen::Vector2d(2.0, 4.0).asDiagonal();
  const Eigen::Vector2d g(-2.0, 4.0);  // minimum at (1, −1)
  Eigen::MatrixXd A(1, 2);
  A << 1.0, 1.0;
  Eigen::VectorXd b(1), x(2);
  b << 5.0;
  ASSERT_EQ(qp.Solve(H, g, A, b, x), DenseQpStatus::kSolved);
  EXPECT_NEAR(x[0], 1.0, 1e-15);
  EXPECT_NEAR(x[1], -1.0, 1e-15);
  EXPECT_EQ(qp.active_count(), 0);
  // Now bind it: x0 + x1 ≤ −1 moves the minimum onto the line.
  b << -1.0;
  ASSERT_EQ(qp.Solve(H, g, A, b, x), DenseQpStatus::kSolved);
  EXPECT_NEAR(x[0] + x[1], -1.0, 1e-12);
  EXPECT_EQ(qp.active_count(), 1);
  // min (x0−1)² + 2(x1+1)² on x0 + x1 = −1: 2(x0−1) = 4(x1+1), so x0 = 1/3, x1 = −4/3.
  EXPECT_NEAR(x[0], 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(x[1], -4.0 / 3.0, 1e-12);
}

TEST(DenseQp, ReportsInfeasibleAndIndefiniteProblems) {
  DenseQp qp;
  qp.Resize(1, 2);
  Eigen::MatrixXd H(1, 1), A(2, 1);
  H << 1.0;
  A << 1.0, -1.0;  // x ≤ 0 and x ≥ 1
  Eigen::VectorXd g(1), b(2), x(1);
  g << 0.0;
  b << 0.0, -1.0;
  EXPECT_EQ(qp.Solve(H, g, A, b, x), DenseQpStatus::kInfeasible);
  H << -1.0;
  EXPECT_EQ(qp.Solve(H, g, A, b, x), DenseQpStatus::kNotPositiveDefinite);
}

}  // namespace
}  // namespace wmrlab

#include "controllers/numerics/riccati_qp.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "controllers/numerics/gauss_newton_rti.h"
#include "controllers/numerics/tube_mpc_problem.h"

namespace wmrlab {
namespace {

struct Case {
  TerminalConstraintMode terminal;
  TubeMpcCostReading reading;
  double k3_terminal;
};

// One Gauss-Newton step from the same point with the stage-wise (Riccati) and the condensed
// (dense) QP: the two are the same QP, so the steps, statuses and active-set step counts agree.
TEST(RiccatiQp, GaussNewtonStepEqualsTheDenseQps) {
  const Case cases[] = {{TerminalConstraintMode::kHard, TubeMpcCostReading::kPaperEq9, 0.0},
                        {TerminalConstraintMode::kSoft, TubeMpcCostReading::kPaperEq9, 0.0},
                        {TerminalConstraintMode::kNone, TubeMpcCostReading::kTracking, 0.0},
                        {TerminalConstraintMode::kHard, TubeMpcCostReading::kTracking, 1.2}};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int active_seen = 0, compared = 0;
  for (const Case& c : cases) {
    for (int horizon : {1, 3, 10, 25}) {
      TubeMpcSettings settings;
      settings.horizon = horizon;
      settings.terminal = c.terminal;
      settings.cost_reading = c.reading;
      settings.k3_terminal = c.k3_terminal;
      if (c.k3_terminal > 0) {
        settings.lambda_tube = 1.0;
        settings.terminal_bound = 1.76;
      }
      TubeMpcProblem problem(settings);
      GaussNewtonRti riccati(problem), dense(problem);
      GaussNewtonOptions riccati_options, dense_options;
      dense_options.qp = GaussNewtonQp::kDense;
      for (int trial = 0; trial < 25; ++trial) {
        // Errors from small to large (large ones make the input tube and terminal set bind).
        const double scale = 0.05 + 0.6 * trial / 25.0;
        problem.SetMeasuredError(Eigen::Vector3d(scale * unit(rng), scale * unit(rng), 2.0 * scale * unit(rng)),
                                 ReferenceMotion{0.1 + 0.1 * unit(rng), 0.0, 0.2 * unit(rng)});
        std::vector<double> start(static_cast<std::size_t>(problem.variable_count()));
        problem.TerminalControllerPlan(KanayamaGains{1.2, 1.2, 1.2}, start.data());
        for (int j = 0; j < 2 * horizon; ++j) start[static_cast<std::size_t>(j)] *= 1.0 + 0.3 * unit(rng);
        std::vector<double> a = start, b = start;
        const GaussNewtonStatus status_a = riccati.Solve(problem, a.data(), riccati_options);
        const GaussNewtonStatus status_b = dense.Solve(problem, b.data(), dense_options);
        ASSERT_EQ(status_a, status_b) << "horizon " << horizon << " trial " << trial;
        if (status_a < GaussNewtonStatus{}) continue;
        ++compared;
        double largest = 0.0, difference = 0.0;
        for (std::size_t j = 0; j < a.size(); ++j) {
          largest = std::max(largest, std::fabs(b[j] - start[j]));
          difference = std::max(difference, std::fabs(a[j] - b[j]));
        }
        EXPECT_LE(difference, 1e-7 * (1.0 + largest)) << "horizon " << horizon << " trial " << trial;
        EXPECT_EQ(riccati.qp_iterations(), dense.qp_iterations()) << "horizon " << horizon << " trial " << trial;
        if (riccati.qp_iterations() > 0) ++active_seen;
      }
    }
  }
  EXPECT_GT(compared, 300);
  EXPECT_GT(active_seen, 50);  // the comparison covered steps with binding constraints
}

// A QP whose unconstrained step leaves the tube: the active row holds with equality and its
// multiplier is positive; a dropped row is reported inactive.
TEST(RiccatiQp, ActiveInputFaceHoldsWithEquality) {
  RiccatiQp qp;
  qp.Resize(2, 0, false);
  for (RiccatiQp::Stage& stage : qp.stages()) {
    stage.R = Eigen::Matrix2d::Identity();
    stage.s = Eigen::Vector2d(-2.0, 0.0);  // unconstrained δv = 2
    stage.d = Eigen::Vector4d::Constant(1.0);
  }
  qp.D << 1, 1, 1, -1, -1, 1, -1, -1;
  double step[4];
  ASSERT_EQ(qp.Solve(step), DenseQpStatus::kSolved);
  // |δv| + |δω| ≤ 1 with the pull on δv alone: δv = 1, δω = 0 at the vertex (two faces bind).
  EXPECT_NEAR(step[0], 1.0, 1e-12);
  EXPECT_NEAR(step[1], 0.0, 1e-12);
  EXPECT_NEAR(step[2], 1.0, 1e-12);
  EXPECT_GT(qp.multiplier(0) + qp.multiplier(1), 0.0);
  EXPECT_EQ(qp.multiplier(2), 0.0);
}

// One stage: the vertex of the input set uses both variables (n = 2 rows active), and a
// terminal face then asks for more: only dual steps are left, and it ends infeasible rather
// than appending a third row to a 2 × 2 factor.
TEST(RiccatiQp, AFullActiveSetEndsInADualStepNotPastTheFactor) {
  RiccatiQp qp;
  qp.Resize(1, 1, false);
  RiccatiQp::Stage& stage = qp.stages()[0];
  stage.B << 1, 0, 0, 1, 0, 0;
  stage.R = Eigen::Matrix2d::Identity();
  stage.s = Eigen::Vector2d(-2.0, -2.0);  // unconstrained δu = (2, 2)
  stage.d = Eigen::Vector4d::Constant(1.0);
  qp.D << 1, 1, 1, -1, -1, 1, -1, -1;
  qp.C.row(0) << 1.0, 0.0, 0.0;  // δe_N,x = δv ≥ 5: out of the input set's reach
  qp.terminal_bound[0] = -5.0;
  qp.C.row(0) *= -1.0;
  double step[2];
  EXPECT_EQ(qp.Solve(step), DenseQpStatus::kInfeasible);
  EXPECT_LE(qp.active_count(), 2);
}

}  // namespace
}  // namespace wmrlab

#include "controllers/numerics/tube_mpc_problem.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "sim/integrator.h"
#include "sim/types.h"
#include "sim/unicycle_plant.h"

namespace wmrlab {
namespace {

// Paper 000's Fig. 2 scenario: v_r = 0.015, ω_r = 0.04, reference [0, 0, π/3], robot
// [0.4, −0.2, −π/2] — the starting error.
const Eigen::Vector3d kPaperError =
    TrackingError(Eigen::Vector3d(0.4, -0.2, -M_PI / 2), Eigen::Vector3d(0.0, 0.0, M_PI / 3));
constexpr double kPaperVr = 0.015, kPaperOmegaR = 0.04;

// Integrates the `unicycle` plant (sim/unicycle_plant.h) from `pose` with input u held for
// `duration`, in 2000 RK4 steps: the reference solution the error model must match.
Eigen::Vector3d IntegrateUnicycle(const Eigen::Vector3d& pose, const Eigen::Vector2d& u, double duration) {
  UnicycleParams params;
  params.initial_pose = pose;
  const UnicyclePlant plant(params, nlohmann::json::object());
  Eigen::VectorXd x = plant.InitialState();
  const Eigen::VectorXd input = u;
  const PlantDisturbance none;
  Rk4Workspace work;
  work.Resize(3);
  auto derivative = [&](double t, const Eigen::VectorXd& state, Eigen::VectorXd& dx) {
    plant.Derivative(t, state, input, none, dx);
  };
  const int steps = 2000;
  for (int k = 0; k < steps; ++k) Rk4Step(derivative, k * duration / steps, duration / steps, x, work);
  return plant.Pose(x);
}

std::vector<double> RandomPlan(std::mt19937& rng, int horizon, double v_max, double omega_max) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<double> z(static_cast<std::size_t>(2 * horizon));
  for (int i = 0; i < horizon; ++i) {
    z[static_cast<std::size_t>(2 * i)] = v_max * unit(rng);
    z[static_cast<std::size_t>(2 * i + 1)] = omega_max * unit(rng);
  }
  return z;
}

TEST(ErrorTransition, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  // Turn rates straddle the series/closed-form switch at |ωδ| = 0.05 and include ω = 0.
  const double omegas[] = {0.0, 1e-7, 0.3, 0.499, 0.501, -0.7, 1.3, -2.0};
  for (double omega : omegas) {
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::Vector3d e(0.5 * unit(rng), 0.5 * unit(rng), 3.0 * unit(rng));
      const Eigen::Vector2d u(unit(rng), omega);
      const double v_r = 0.3 * unit(rng), omega_r = unit(rng);
      Eigen::Matrix3d A;
      Eigen::Matrix<double, 3, 2> B;
      ErrorTransition(e, u, v_r, omega_r, 0.1, &A, &B);
      const double h = 1e-6;
      for (int j = 0; j < 3; ++j) {
        Eigen::Vector3d ep = e, em = e;
        ep[j] += h;
        em[j] -= h;
        const Eigen::Vector3d fd = (ErrorTransition(ep, u, v_r, omega_r, 0.1) - ErrorTransition(em, u, v_r, omega_r, 0.1)) / (2 * h);
        EXPECT_LT((fd - A.col(j)).cwiseAbs().maxCoeff(), 1e-8) << "A col " << j << " omega " << omega;
      }
      for (int j = 0; j < 2; ++j) {
        Eigen::Vector2d up = u, um = u;
        up[j] += h;
        um[j] -= h;
        const Eigen::Vector3d fd = (ErrorTransition(e, up, v_r, omega_r, 0.1) - ErrorTransition(e, um, v_r, omega_r, 0.1)) / (2 * h);
        EXPECT_LT((fd - B.col(j)).cwiseAbs().maxCoeff(), 1e-8) << "B col " << j << " omega " << omega;
      }
    }
  }
}

// The discretised error model against the plant itself: drive robot and reference as
// unicycles with fine RK4 steps, form the tracking error of sim/types.h, compare.
TEST(ErrorTransition, AgreesWithSimulatedUnicycles) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double delta = 0.1;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d robot(unit(rng), unit(rng), M_PI * unit(rng));
    const Eigen::Vector3d reference(robot.x() + 0.5 * unit(rng), robot.y() + 0.5 * unit(rng), M_PI * unit(rng));
    const Eigen::Vector2d u(unit(rng), 2.0 * unit(rng));
    const Eigen::Vector2d u_r(0.2 * unit(rng), unit(rng));
    const Eigen::Vector3d e = TrackingError(robot, reference);

    Eigen::Matrix<double, 3, 2> B;
    const Eigen::Vector3d predicted = ErrorTransition(e, u, u_r.x(), u_r.y(), delta, nullptr, &B);
    auto simulated_error = [&](const Eigen::Vector2d& input) {
      return TrackingError(IntegrateUnicycle(robot, input, delta), IntegrateUnicycle(reference, u_r, delta));
    };
    Eigen::Vector3d simulated = simulated_error(u);
    // The model does not wrap θ_e inside the horizon; compare headings modulo 2π.
    Eigen::Vector3d difference = predicted - simulated;
    difference.z() = WrapAngle(difference.z());
    EXPECT_LT(difference.cwiseAbs().maxCoeff(), 1e-10) << "trial " << trial;

    // Finite differences of the simulated error with respect to the inputs give B.
    const double h = 1e-5;
    for (int j = 0; j < 2; ++j) {
      Eigen::Vector2d up = u, um = u;
      up[j] += h;
      um[j] -= h;
      Eigen::Vector3d fd = simulated_error(up) - simulated_error(um);
      fd.z() = WrapAngle(fd.z());
      fd /= 2 * h;
      EXPECT_LT((fd - B.col(j)).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial << " input " << j;
    }
  }
}

TEST(UnicycleArcStep, MatchesFineIntegration) {
  const Eigen::Vector3d pose(0.4, -0.2, -M_PI / 2);
  for (const Eigen::Vector2d& u : {Eigen::Vector2d(0.7, 0.0), Eigen::Vector2d(-0.3, 1.1), Eigen::Vector2d(1.0, -2.5)}) {
    EXPECT_LT((UnicycleArcStep(pose, u, 0.1) - IntegrateUnicycle(pose, u, 0.1)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

struct ProblemCase {
  TubeMpcCostReading reading;
  TerminalConstraintMode terminal;
};

class TubeMpcProblemDerivatives : public ::testing::TestWithParam<ProblemCase> {};

TEST_P(TubeMpcProblemDerivatives, GradientsMatchCentralDifferences) {
  TubeMpcSettings settings;
  settings.cost_reading = GetParam().reading;
  settings.terminal = GetParam().terminal;
  settings.terminal_heading_weight = 0.05;
  TubeMpcProblem problem(settings);
  problem.SetMeasuredError(kPaperError, kPaperVr, kPaperOmegaR);
  const int n = problem.variable_count(), m = problem.constraint_count();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> z = RandomPlan(rng, settings.horizon, 1.3, 1.3);
    if (problem.has_slack()) z.push_back(0.3);
    ASSERT_EQ(static_cast<int>(z.size()), n);

    std::vector<double> gradient(static_cast<std::size_t>(n));
    std::vector<double> values(static_cast<std::size_t>(m)), jacobian(static_cast<std::size_t>(m * n));
    problem.Objective(z.data(), gradient.data());
    problem.Constraints(z.data(), values.data(), jacobian.data());

    const double h = 1e-6;
    std::vector<double> values_plus(static_cast<std::size_t>(m)), values_minus(static_cast<std::size_t>(m));
    for (int j = 0; j < n; ++j) {
      std::vector<double> zp = z, zm = z;
      zp[static_cast<std::size_t>(j)] += h;
      zm[static_cast<std::size_t>(j)] -= h;
      const double fd = (problem.Objective(zp.data(), nullptr) - problem.Objective(zm.data(), nullptr)) / (2 * h);
      EXPECT_NEAR(gradient[static_cast<std::size_t>(j)], fd, 1e-7 * (1.0 + std::fabs(fd))) << "dJ/dz_" << j;
      problem.Constraints(zp.data(), values_plus.data(), nullptr);
      problem.Constraints(zm.data(), values_minus.data(), nullptr);
      for (int i = 0; i < m; ++i) {
        const double fdc = (values_plus[static_cast<std::size_t>(i)] - values_minus[static_cast<std::size_t>(i)]) / (2 * h);
        EXPECT_NEAR(jacobian[static_cast<std::size_t>(i * n + j)], fdc, 1e-7) << "dc_" << i << "/dz_" << j;
      }
    }
  }
}

TEST_P(TubeMpcProblemDerivatives, ResidualFormEqualsCostAndHasExactJacobian) {
  TubeMpcSettings settings;
  settings.cost_reading = GetParam().reading;
  settings.terminal = GetParam().terminal;
  TubeMpcProblem problem(settings);
  problem.SetMeasuredError(kPaperError, kPaperVr, kPaperOmegaR);
  const int n = problem.variable_count(), p = problem.residual_count();
  std::mt19937 rng(5);
  std::vector<double> z = RandomPlan(rng, settings.horizon, 1.0, 1.0);
  if (problem.has_slack()) z.push_back(0.2);
  std::vector<double> r(static_cast<std::size_t>(p)), jacobian(static_cast<std::size_t>(p * n));
  problem.Residuals(z.data(), r.data(), jacobian.data());
  double sum = problem.has_slack() ? settings.slack_weight * z.back() : 0.0;
  for (double value : r) sum += value * value;
  EXPECT_NEAR(sum, problem.Objective(z.data(), nullptr), 1e-12);

  const double h = 1e-6;
  std::vector<double> rp(static_cast<std::size_t>(p)), rm(static_cast<std::size_t>(p));
  for (int j = 0; j < n; ++j) {
    std::vector<double> zp = z, zm = z;
    zp[static_cast<std::size_t>(j)] += h;
    zm[static_cast<std::size_t>(j)] -= h;
    problem.Residuals(zp.data(), rp.data(), nullptr);
    problem.Residuals(zm.data(), rm.data(), nullptr);
    for (int i = 0; i < p; ++i) {
      const double fd = (rp[static_cast<std::size_t>(i)] - rm[static_cast<std::size_t>(i)]) / (2 * h);
      EXPECT_NEAR(jacobian[static_cast<std::size_t>(i * n + j)], fd, 1e-7) << "dr_" << i << "/dz_" << j;
    }
  }

  Eigen::Vector2d position;
  std::vector<double> terminal_jacobian(static_cast<std::size_t>(2 * n));
  problem.TerminalPosition(z.data(), position, terminal_jacobian.data());
  problem.Rollout(z.data());
  EXPECT_EQ(position, problem.PredictedError(settings.horizon).head<2>());
}

INSTANTIATE_TEST_SUITE_P(
    Readings, TubeMpcProblemDerivatives,
    ::testing::Values(ProblemCase{TubeMpcCostReading::kPaperEq9, TerminalConstraintMode::kHard},
                      ProblemCase{TubeMpcCostReading::kPaperEq9, TerminalConstraintMode::kSoft},
                      ProblemCase{TubeMpcCostReading::kTracking, TerminalConstraintMode::kHard},
                      ProblemCase{TubeMpcCostReading::kTracking, TerminalConstraintMode::kNone}));

TEST(TubeMpcProblem, CostReadingsFollowTheirDefinitions) {
  // One stage, by hand: e_0 = kPaperError, u_0 = (0.3, −0.4).
  TubeMpcSettings settings;
  settings.horizon = 1;
  TubeMpcProblem paper(settings);
  paper.SetMeasuredError(kPaperError, kPaperVr, kPaperOmegaR);
  const double z[2] = {0.3, -0.4};
  const Eigen::Vector3d e = kPaperError;
  const Eigen::Vector3d eN = ErrorTransition(e, Eigen::Vector2d(z[0], z[1]), kPaperVr, kPaperOmegaR, 0.1);
  const double ue1 = -z[0] + kPaperVr * std::cos(e.z()), ue2 = kPaperVr * std::sin(e.z());
  const double terminal = 0.5 * (eN.x() * eN.x() + eN.y() * eN.y()) + 0.01 * eN.z() * eN.z();
  EXPECT_NEAR(paper.Objective(z, nullptr),
              0.1 * (0.4 * e.x() * e.x() + 0.4 * e.y() * e.y() + 0.2 * ue1 * ue1 + 0.2 * ue2 * ue2) + terminal, 1e-14);

  settings.cost_reading = TubeMpcCostReading::kTracking;
  TubeMpcProblem tracking(settings);
  tracking.SetMeasuredError(kPaperError, kPaperVr, kPaperOmegaR);
  const double w = z[1] - kPaperOmegaR;
  EXPECT_NEAR(tracking.Objective(z, nullptr),
              0.1 * (0.4 * e.x() * e.x() + 0.4 * e.y() * e.y() + 0.4 * e.z() * e.z() + 0.2 * ue1 * ue1 + 0.2 * w * w) +
                  terminal,
              1e-14);
}

TEST(TubeMpcProblem, TerminalControllerPlanStaysInTheInputTube) {
  TubeMpcSettings settings;
  settings.a = 0.5;
  settings.terminal = TerminalConstraintMode::kSoft;
  TubeMpcProblem problem(settings);
  problem.SetMeasuredError(kPaperError, kPaperVr, kPaperOmegaR);
  std::vector<double> z(static_cast<std::size_t>(problem.variable_count()));
  const KanayamaGains gains{1.2, 1.2, 1.2};
  problem.TerminalControllerPlan(gains, z.data());
  EXPECT_LE(problem.InputViolation(z.data()), 1e-12);
  // The Kanayama command at e_0 is outside the tube for a = 0.5 (|v| alone would be 0.24/0.5
  // plus a large turn rate): the plan must have been scaled, keeping the curvature.
  const Eigen::Vector2d raw = KanayamaLaw(kPaperError, kPaperVr, kPaperOmegaR, gains);
  EXPECT_GT(problem.InputTube(raw.x(), raw.y()), settings.lambda_tube);
  EXPECT_NEAR(problem.InputTube(z[0], z[1]), settings.lambda_tube, 1e-12);
  EXPECT_NEAR(z[0] / z[1], raw.x() / raw.y(), 1e-12);
  // The slack of a soft terminal set starts at the plan's terminal excess.
  EXPECT_NEAR(z.back(), problem.TerminalExcess(z.data()), 1e-15);
  EXPECT_GT(z.back(), 0.0);

  // Shifting moves every stage up by one and appends the terminal controller.
  std::vector<double> shifted(z.size());
  problem.ShiftedPlan(z.data(), gains, shifted.data());
  for (int i = 0; i + 1 < settings.horizon; ++i) {
    EXPECT_EQ(shifted[static_cast<std::size_t>(2 * i)], z[static_cast<std::size_t>(2 * i + 2)]);
    EXPECT_EQ(shifted[static_cast<std::size_t>(2 * i + 1)], z[static_cast<std::size_t>(2 * i + 3)]);
  }
  problem.Rollout(shifted.data());
  const Eigen::Vector2d appended = problem.ProjectToInputSet(
      KanayamaLaw(problem.PredictedError(settings.horizon - 1), kPaperVr, kPaperOmegaR, gains));
  EXPECT_EQ(shifted[static_cast<std::size_t>(2 * settings.horizon - 2)], appended.x());
  EXPECT_EQ(shifted[static_cast<std::size_t>(2 * settings.horizon - 1)], appended.y());
}

TEST(TubeMpcProblem, ViolationChecksCatchBadCandidates) {
  TubeMpcSettings settings;
  TubeMpcProblem problem(settings);
  problem.SetMeasuredError(kPaperError, kPaperVr, kPaperOmegaR);
  std::vector<double> z(static_cast<std::size_t>(problem.variable_count()), 0.0);
  EXPECT_EQ(problem.InputViolation(z.data()), 0.0);
  z[4] = 2.0 * 0.6636 + 0.25;  // |v_2|/a exceeds λ by 0.125
  EXPECT_NEAR(problem.InputViolation(z.data()), 0.125, 1e-12);
  z[4] = std::nan("");
  EXPECT_TRUE(std::isinf(problem.InputViolation(z.data())));
  // Standing still, the terminal error is the start error moved by the reference: its measure
  // 1.2(|x_N| + |y_N|) is below aλ = 1.327 for paper 000's start, above it for a = 0.5.
  std::fill(z.begin(), z.end(), 0.0);
  EXPECT_EQ(problem.TerminalExcess(z.data()), 0.0);
  settings.a = 0.5;
  problem.UpdateSettings(settings);
  EXPECT_GT(problem.TerminalExcess(z.data()), 0.3);
}

}  // namespace
}  // namespace wmrlab

#include "sim/velcmd_plant.h"

#include <cmath>

#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "sim/integrator.h"

namespace wmrlab {
namespace {

using nlohmann::json;

std::unique_ptr<Plant> MakeVelcmd(const json& overrides, ValidationIssues& issues) {
  const json resolved = Plants().ResolveSpec({{"type", "velcmd"}, {"params", overrides}}, "/plant", issues);
  if (!issues.empty()) return nullptr;
  return Plants().Find("velcmd")->make(resolved["params"]);
}

const VelcmdPlant& AsVelcmd(const std::unique_ptr<Plant>& plant) { return dynamic_cast<const VelcmdPlant&>(*plant); }

std::unique_ptr<Plant> MakeVelcmd(const json& overrides = json::object()) {
  ValidationIssues issues;
  auto plant = MakeVelcmd(overrides, issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return plant;
}

void Simulate(const Plant& plant, Eigen::VectorXd& x, const Eigen::VectorXd& u, double from, double duration,
              double dt, const PlantDisturbance& disturbance = {}) {
  Rk4Workspace w;
  w.Resize(x.size());
  auto f = [&](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) { plant.Derivative(t, s, u, disturbance, dx); };
  const auto steps = static_cast<int>(std::llround(duration / dt));
  for (int k = 0; k < steps; ++k) Rk4Step(f, from + k * dt, dt, x, w);
}

TEST(VelcmdPlant, ForwardCommandIsAFirstOrderLag) {
  // Straight line (v2 = 0): v1' = −p2 v1 + θ1 u, so v1(t) = (θ1 u / p2)(1 − e^{−p2 t}) and
  // x(t) = (θ1 u / p2)(t − (1 − e^{−p2 t}) / p2).
  const auto plant = MakeVelcmd();
  Eigen::VectorXd x = plant->InitialState();
  const Eigen::Vector2d u(0.3, 0.0);
  Simulate(*plant, x, u, 0.0, 0.5, 1e-3);
  const double gain = 4.0 * 0.3 / 4.0, decay = 1.0 - std::exp(-4.0 * 0.5);
  EXPECT_NEAR(x[3], gain * decay, 1e-10);
  EXPECT_NEAR(x[0], gain * (0.5 - decay / 4.0), 1e-10);
  EXPECT_DOUBLE_EQ(x[1], 0.0);
  EXPECT_DOUBLE_EQ(x[4], 0.0);
}

TEST(VelcmdPlant, TurningCouplesTheVelocities) {
  // Steady state of v1' = p1 v2² − p2 v1 + θ1 u1, v2' = −p3 v1 v2 − p4 v2 + θ2 u2 (fixed point
  // found by iteration), reached after 10 s (time constants ~0.25 s).
  const auto plant = MakeVelcmd();
  Eigen::VectorXd x = plant->InitialState();
  const Eigen::Vector2d u(0.5, 1.0);
  Simulate(*plant, x, u, 0.0, 10.0, 1e-3);
  double v1 = 0.5, v2 = 1.0;
  for (int i = 0; i < 100; ++i) {
    v1 = (-0.002 * v2 * v2 + 4.0 * 0.5) / 4.0;
    v2 = 4.0 * 1.0 / (0.01 * v1 + 4.3);
  }
  EXPECT_NEAR(x[3], v1, 1e-9);
  EXPECT_NEAR(x[4], v2, 1e-9);
  EXPECT_LT(x[3], 0.5);  // the centripetal term (p1 < 0) slows the turning robot a little
}

TEST(VelcmdPlant, PayloadStepsReplaceTheConstantsAtTheirTimes) {
  const auto plant = MakeVelcmd({{"payload_steps", {{10.0, 2.0, 2.5, 2.2, 2.4}, {20.0, 4.0, 4.0, 4.0, 4.3}}}});
  const VelcmdPlant& velcmd = AsVelcmd(plant);
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(9.999).theta1, 4.0);
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(10.0).theta1, 2.0);
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(15.0).theta2, 2.5);
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(15.0).p2, 2.2);
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(15.0).p4, 2.4);
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(15.0).p1, -0.002);  // not part of a payload row
  EXPECT_DOUBLE_EQ(velcmd.DynamicsAt(25.0).p2, 4.0);
  // Loaded, the forward speed settles at θ1 u / p2 = 2 · 0.3 / 2.2 instead of 0.3.
  Eigen::VectorXd x = plant->InitialState();
  Simulate(*plant, x, Eigen::Vector2d(0.3, 0.0), 0.0, 19.0, 1e-3);
  EXPECT_NEAR(x[3], 2.0 * 0.3 / 2.2, 1e-6);
  Simulate(*plant, x, Eigen::Vector2d(0.3, 0.0), 19.0, 11.0, 1e-3);
  EXPECT_NEAR(x[3], 0.3, 1e-6);
}

TEST(VelcmdPlant, UnstructuredTermsAndDisturbancesAreBoundedAccelerations) {
  const auto plant = MakeVelcmd({{"unstructured_amplitude", {0.2, 0.1}},
                                 {"unstructured_frequency", {1.0, 2.0}},
                                 {"coulomb_friction", {0.05, 0.02}}});
  const VelcmdPlant& velcmd = AsVelcmd(plant);
  const Eigen::Vector2d delta = velcmd.Unstructured(0.7, Eigen::Vector2d(0.4, -0.3));
  EXPECT_NEAR(delta[0], 0.2 * std::sin(0.7) - 0.05, 1e-12);  // tanh(400) = 1
  EXPECT_NEAR(delta[1], 0.1 * std::sin(1.4) + 0.02, 1e-12);
  // A scenario disturbance with target torque arrives as [δ1, δ2].
  Eigen::VectorXd x(5), dx(5), dx_disturbed(5);
  x << 0, 0, 0, 0.4, -0.3;
  PlantDisturbance disturbance;
  disturbance.torque = Eigen::Vector2d(0.5, -0.25);
  plant->Derivative(0.7, x, Eigen::Vector2d(0.1, 0.2), PlantDisturbance{}, dx);
  plant->Derivative(0.7, x, Eigen::Vector2d(0.1, 0.2), disturbance, dx_disturbed);
  EXPECT_NEAR(dx_disturbed[3] - dx[3], 0.5, 1e-15);
  EXPECT_NEAR(dx_disturbed[4] - dx[4], -0.25, 1e-15);
}

TEST(VelcmdPlant, SaturatesAndObserves) {
  const auto plant = MakeVelcmd({{"max_command", {0.5, 0.0}}, {"initial_velocity", {0.1, 0.2}}});
  Eigen::VectorXd u(2);
  u << -2.0, 3.0;
  plant->SaturateInput(u);
  EXPECT_DOUBLE_EQ(u[0], -0.5);
  EXPECT_DOUBLE_EQ(u[1], 3.0);  // 0 = no limit
  Observation seen;
  plant->Observe(0.0, plant->InitialState(), SensorNoise{}, 0, seen);
  ASSERT_EQ(seen.velocity.size(), 2);
  EXPECT_DOUBLE_EQ(seen.velocity[1], 0.2);
  const auto blind = MakeVelcmd({{"measure_velocity", false}});
  blind->Observe(0.0, blind->InitialState(), SensorNoise{}, 0, seen);
  EXPECT_EQ(seen.velocity.size(), 0);
  EXPECT_EQ(plant->state_names()[2], "theta");
}

TEST(VelcmdPlant, RejectsBadPayloadTablesWithEveryProblemAtOnce) {
  ValidationIssues issues;
  auto plant = MakeVelcmd({{"payload_steps", {{5.0, 2.0, 2.0, 2.0, 2.0}, {5.0, 0.0, 2.0, 2.0, 2.0}, {1.0, 2.0}}},
                           {"theta2", -1.0}},
                          issues);
  EXPECT_EQ(plant, nullptr);
  EXPECT_EQ(issues.Message(),
            "/plant/params/theta2: must be > 0, got -1.0\n"
            "/plant/params/payload_steps/1/0: must be greater than the previous row's time (5 s), got 5.0\n"
            "/plant/params/payload_steps/1/1: must be > 0 (an input gain theta), got 0.0\n"
            "/plant/params/payload_steps/2: must have 5 numbers [t, theta1, theta2, p2, p4], got [1.0,2.0]");
}

}  // namespace
}  // namespace wmrlab

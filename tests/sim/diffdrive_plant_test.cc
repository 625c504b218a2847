#include "sim/diffdrive_plant.h"

#include <cmath>

#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "sim/integrator.h"

namespace wmrlab {
namespace {

DiffDrivePlant MakePaperPlant(const nlohmann::json& overrides = nlohmann::json::object()) {
  const auto* entry = Plants().Find("diffdrive");
  EXPECT_NE(entry, nullptr);
  ValidationIssues issues;
  nlohmann::json params = entry->schema.Resolve(overrides, "/plant/params", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  auto plant = entry->make(params);
  return *dynamic_cast<DiffDrivePlant*>(plant.get());
}

void Simulate(const DiffDrivePlant& plant, Eigen::VectorXd& x, const Eigen::VectorXd& u, double duration, double dt,
              const PlantDisturbance& disturbance = {}) {
  Rk4Workspace w;
  w.Resize(x.size());
  auto f = [&](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) { plant.Derivative(t, s, u, disturbance, dx); };
  const auto steps = static_cast<int>(std::llround(duration / dt));
  for (int k = 0; k < steps; ++k) Rk4Step(f, k * dt, dt, x, w);
}

TEST(DiffDrivePlant, PaperPlatformInertiaMatchesModelsMd) {
  const DiffDrivePlant plant = MakePaperPlant();
  const DiffDriveModel& m = plant.model();
  // m = 22 + 2·2 = 26 kg;  I = 0.75 + 22·0.09 + 2·2·0.04 + 2·0.005 = 2.9 kg·m²
  EXPECT_DOUBLE_EQ(m.TotalMass(), 26.0);
  EXPECT_NEAR(m.TotalInertia(), 2.9, 1e-12);
  EXPECT_NEAR(m.Inertia()[0], 26.0 + 2 * 0.02 / (0.098 * 0.098), 1e-12);
  EXPECT_NEAR(m.Inertia()[1], 2.9 + 2 * 0.02 * 0.04 / (0.098 * 0.098), 1e-12);
}

TEST(DiffDrivePlant, ConservesKineticEnergyWithoutTorqueOrFriction) {
  const DiffDrivePlant plant = MakePaperPlant({{"initial_velocity", {0.8, 1.5}}});
  Eigen::VectorXd x = plant.InitialState();
  const double e0 = plant.KineticEnergy(x);
  ASSERT_GT(e0, 0.1);
  Simulate(plant, x, Eigen::Vector2d::Zero(), 20.0, 1e-3);
  // The Coriolis term exchanges energy between v and ω but never creates or destroys it.
  EXPECT_NEAR(plant.KineticEnergy(x), e0, 1e-9 * e0);
  // ...and it does exchange it: the velocities changed.
  EXPECT_GT(std::fabs(x[3] - 0.8) + std::fabs(x[4] - 1.5), 1e-3);
}

TEST(DiffDrivePlant, ViscousFrictionDecaysSpeedExponentially) {
  const DiffDrivePlant plant = MakePaperPlant({{"initial_velocity", {0.8, 0.0}}, {"viscous_friction", {2.0, 0.5}}});
  Eigen::VectorXd x = plant.InitialState();
  const double e0 = plant.KineticEnergy(x);
  Simulate(plant, x, Eigen::Vector2d::Zero(), 5.0, 1e-3);
  // Straight line, ω = 0: M̄₁₁ v̇ = −f_v v, so v(t) = v0 exp(−f_v t / M̄₁₁).
  EXPECT_NEAR(x[3], 0.8 * std::exp(-2.0 * 5.0 / plant.model().Inertia()[0]), 1e-9);
  EXPECT_LT(plant.KineticEnergy(x), e0);
}

TEST(DiffDrivePlant, EqualTorquesDriveStraightAndDisturbanceOpposesThem) {
  const DiffDrivePlant plant = MakePaperPlant();
  Eigen::VectorXd x = plant.InitialState();
  Simulate(plant, x, Eigen::Vector2d(1.0, 1.0), 1.0, 1e-3);
  // v̇ = (2/r)·1 / M̄₁₁ exactly, ω stays 0.
  const double expected_v = (2.0 / 0.098) / plant.model().Inertia()[0];
  EXPECT_NEAR(x[3], expected_v, 1e-9);
  EXPECT_NEAR(x[4], 0.0, 1e-12);
  EXPECT_NEAR(x[1], 0.0, 1e-12);
  EXPECT_NEAR(x[0], 0.5 * expected_v, 1e-9);

  PlantDisturbance cancel;
  cancel.torque = {1.0, 1.0};
  Eigen::VectorXd y = plant.InitialState();
  Simulate(plant, y, Eigen::Vector2d(1.0, 1.0), 1.0, 1e-3, cancel);
  EXPECT_NEAR(y[3], 0.0, 1e-12);
}

TEST(DiffDrivePlant, DerivativeMatchesTheModelEquations) {
  const DiffDrivePlant plant = MakePaperPlant(
      {{"viscous_friction", {1.5, 0.3}}, {"coulomb_friction", {0.4, 0.1}}, {"motors", true}});
  Eigen::VectorXd x(5), u = Eigen::Vector2d(3.0, -1.0), dx(5);
  x << 0.2, -0.4, 0.7, 0.35, -0.6;
  PlantDisturbance disturbance;
  disturbance.torque = {0.2, -0.1};
  plant.Derivative(0.0, x, u, disturbance, dx);
  const DiffDriveModel& m = plant.model();
  const Eigen::Vector2d nu(x[3], x[4]);
  const Eigen::Vector2d expected = m.Acceleration(nu, m.MotorTorque(u, nu) - disturbance.torque);
  EXPECT_NEAR(dx[3], expected[0], 1e-12);
  EXPECT_NEAR(dx[4], expected[1], 1e-12);
  EXPECT_NEAR(dx[0], 0.35 * std::cos(0.7), 1e-15);
  EXPECT_NEAR(dx[2], -0.6, 1e-15);
}

TEST(DiffDrivePlant, MotorVoltageInvertsToTorque) {
  const DiffDrivePlant plant = MakePaperPlant({{"motors", true}});
  const DiffDriveModel& m = plant.model();
  const Eigen::Vector2d nu(0.4, -0.3), torque(1.5, -0.7);
  EXPECT_LT((m.MotorTorque(m.VoltageFor(torque, nu), nu) - torque).norm(), 1e-12);
  // k1 = n K_τ / R_a, k2 = n K_b k1.
  EXPECT_DOUBLE_EQ(m.MotorGain(), 20.0 * 0.05 / 1.0);
  EXPECT_DOUBLE_EQ(m.BackEmfGain(), 20.0 * 0.05 * 1.0);
}

TEST(DiffDrivePlant, SaturatesTorqueAndVoltage) {
  const DiffDrivePlant plant = MakePaperPlant({{"torque_limit", 2.0}});
  Eigen::VectorXd u = Eigen::Vector2d(5.0, -7.0);
  plant.SaturateInput(u);
  EXPECT_EQ(u, Eigen::Vector2d(2.0, -2.0));
  const DiffDrivePlant motor_plant = MakePaperPlant({{"motors", true}, {"voltage_limit", 12.0}});
  u = Eigen::Vector2d(30.0, 3.0);
  motor_plant.SaturateInput(u);
  EXPECT_EQ(u, Eigen::Vector2d(12.0, 3.0));
}

TEST(DiffDrivePlant, ObservationHidesVelocityWhenNotMeasured) {
  const DiffDrivePlant plant = MakePaperPlant({{"measure_velocity", false}, {"initial_velocity", {1.0, 0.0}}});
  Observation obs;
  plant.Observe(0.0, plant.InitialState(), SensorNoise{}, 0, obs);
  EXPECT_EQ(obs.velocity.size(), 0);
  const DiffDrivePlant measured = MakePaperPlant({{"initial_velocity", {1.0, 0.0}}});
  measured.Observe(0.0, measured.InitialState(), SensorNoise{}, 0, obs);
  ASSERT_EQ(obs.velocity.size(), 2);
  EXPECT_EQ(obs.velocity[0], 1.0);
}

TEST(DiffDrivePlant, SensorNoiseIsSeededAndHasTheRequestedSpread) {
  const DiffDrivePlant plant = MakePaperPlant();
  SensorNoise noise;
  noise.position_std = 0.01;
  noise.stream = NoiseStream(7, 1);
  const Eigen::VectorXd x = plant.InitialState();
  double sum = 0, sum_sq = 0;
  const int n = 20000;
  Observation a, b;
  for (int i = 0; i < n; ++i) {
    plant.Observe(0.0, x, noise, static_cast<std::uint64_t>(i), a);
    plant.Observe(0.0, x, noise, static_cast<std::uint64_t>(i), b);
    ASSERT_EQ(a.pose, b.pose);  // a pure function of (seed, index)
    sum += a.pose[0];
    sum_sq += a.pose[0] * a.pose[0];
  }
  const double mean = sum / n, std = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4 * 0.01 / std::sqrt(n));
  EXPECT_NEAR(std, 0.01, 0.0005);
}

TEST(DiffDrivePlant, NonFiniteStateIsOutOfBounds) {
  const DiffDrivePlant plant = MakePaperPlant();
  Eigen::VectorXd x = plant.InitialState();
  EXPECT_TRUE(plant.WithinBounds(x));
  x[3] = std::nan("");
  EXPECT_FALSE(plant.WithinBounds(x));
  x[3] = 2e3;
  EXPECT_FALSE(plant.WithinBounds(x));
}

}  // namespace
}  // namespace wmrlab

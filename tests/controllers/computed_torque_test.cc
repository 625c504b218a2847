#include "controllers/computed_torque_controller.h"

#include <cmath>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "sim/diffdrive_plant.h"
#include "tests/controllers/closed_loop_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::RunClosedLoop;

// Used alone, computed torque tracks the reference's own velocity: a unicycle reference with
// constant v_r = 0.5 m/s, ω_r = 0.8 rad/s is a velocity step from rest at t = 0.
const json kVelocityStep = {{"type", "unicycle"}, {"params", {{"initial_pose", {0.0, 0.0, 0.0}}, {"v", 0.5}, {"omega", 0.8}}}};
const json kDiffDrive = {{"type", "diffdrive"}, {"params", json::object()}};  // paper 000 platform
const json kComputedTorque = {{"type", "computed-torque"}, {"params", json::object()}};

TEST(ComputedTorque, VelocityStepFollowsTheDesignedSecondOrderResponse) {
  // kp = 10, ki = 25: e'' + 10 e' + 25 e = 0 with e(0) = e0 and e'(0) = −10 e0, so
  // e(t) = e0 (1 − 5t) e^{−5t} (it crosses zero at 0.2 s and undershoots by e0 e^{−2}).
  const auto run = RunClosedLoop(kDiffDrive, kVelocityStep, kComputedTorque, json::array(), 3.0, 1e-3, 100.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  double worst = 0;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    const double t = run.Value(i, "t");
    const double shape = (1 - 5 * t) * std::exp(-5 * t);
    worst = std::max(worst, std::fabs(0.5 - run.Value(i, "v") - 0.5 * shape));
    worst = std::max(worst, std::fabs(0.8 - run.Value(i, "omega") - 0.8 * shape));
  }
  // Differences come only from the zero-order hold of τ over dt = 1 ms and the rectangle-rule integral.
  EXPECT_LT(worst, 5e-3);
  EXPECT_LT(std::fabs(run.Last("v") - 0.5), 1e-4);
  EXPECT_LT(std::fabs(run.Last("omega") - 0.8), 1e-4);
  std::printf("computed torque step: largest deviation from e0(1-5t)e^-5t %.3g, final |e_v| %.3g\n", worst,
              std::fabs(run.Last("v") - 0.5));
}

TEST(ComputedTorque, IntegralRejectsPaper000TorqueAndAModelError) {
  // The controller's M̄, C̄ at 70 % of the plant's and τ_d = [sin(t/20), 2 sin(t/20)]: only the
  // integral action keeps the velocity on target.
  const json controller = {{"type", "computed-torque"}, {"params", {{"model_scale", 0.7}}}};
  const json disturbance = json::array({{{"type", "paper000-torque"}, {"params", json::object()}}});
  const auto run = RunClosedLoop(kDiffDrive, kVelocityStep, controller, disturbance, 60.0, 1e-3, 10.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  // Expected size: τ_d accelerates v by about 3 N·m / r / M̄_v ≈ 1 m/s² at 0.05 rad/s, which the PI
  // loop leaves as |s / (s² + 10 s + 25)| ≈ 0.002 of it, divided by the 0.7 model scale: ≈ 3e-3.
  // Measured: 2.9e-3 m/s and 1.9e-3 rad/s.
  const double v_error = run.MaxAbs("v_error", 5.0), omega_error = run.MaxAbs("omega_error", 5.0);
  EXPECT_LT(v_error, 4e-3);
  EXPECT_LT(omega_error, 3e-3);
  std::printf("computed torque with tau_d and model_scale 0.7: max |e_v| %.3g m/s, |e_w| %.3g rad/s after 5 s\n",
              v_error, omega_error);
  // Without the integral the same disturbance leaves a visible error.
  const json proportional = {{"type", "computed-torque"}, {"params", {{"model_scale", 0.7}, {"ki", {0.0, 0.0}}}}};
  const auto p_run = RunClosedLoop(kDiffDrive, kVelocityStep, proportional, disturbance, 60.0, 1e-3, 10.0);
  EXPECT_GT(p_run.MaxAbs("omega_error", 5.0), 10 * omega_error);
}

TEST(ComputedTorque, DrivesDcMotorsWithVoltages) {
  const json motors = {{"type", "diffdrive"}, {"params", {{"motors", true}}}};
  const auto run = RunClosedLoop(motors, kVelocityStep, kComputedTorque, json::array(), 3.0, 1e-3, 100.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  EXPECT_LT(std::fabs(run.Last("v") - 0.5), 1e-4);
  EXPECT_LT(std::fabs(run.Last("omega") - 0.8), 1e-4);
  // In steady state the voltage holds the speed against the back-EMF and supplies the torque
  // that balances C̄(ν)ν: u = (B̄⁻¹ C̄(ν)ν + k2 X ν) / k1.
  const auto plant = testing::MakePlant(motors);
  const DiffDriveModel& model = dynamic_cast<const DiffDrivePlant&>(*plant).model();
  const Eigen::Vector2d nu(0.5, 0.8);
  const Eigen::Vector2d torque = model.InputMatrix().inverse() * model.CoriolisTimesVelocity(nu);
  const Eigen::Vector2d voltage = model.VoltageFor(torque, nu);
  EXPECT_NEAR(run.Last("u0"), voltage[0], 1e-3);
  EXPECT_NEAR(run.Last("u1"), voltage[1], 1e-3);
  EXPECT_GT(voltage[0], 6.0);  // mostly back-EMF: the check is not trivially near 0
}

TEST(ComputedTorque, ComputesTheLawFromTheNominalModel) {
  const auto plant = testing::MakePlant({{"type", "diffdrive"}, {"params", {{"viscous_friction", {0.5, 0.1}}}}});
  auto controller = testing::MakeController({{"type", "computed-torque"}, {"params", {{"kp", {2.0, 3.0}}, {"ki", {0.0, 0.0}}}}}, *plant);
  const DiffDriveModel& model = dynamic_cast<const DiffDrivePlant&>(*plant).model();
  Observation observation;
  observation.velocity = Eigen::Vector2d(0.3, -0.4);
  ReferencePoint reference;
  Eigen::VectorXd desired(2), desired_rate(2);
  desired << 0.5, 0.1;
  desired_rate << 0.2, -0.3;
  ControllerOutput out;
  out.command = Eigen::VectorXd::Zero(2);
  out.diagnostics = Eigen::VectorXd::Zero(4);
  controller->Reset(observation, reference);
  controller->Compute({observation, reference, &desired, &desired_rate}, out);
  const Eigen::Vector2d nu(0.3, -0.4);
  const Eigen::Vector2d accel = Eigen::Vector2d(0.2, -0.3) + Eigen::Vector2d(2.0 * 0.2, 3.0 * 0.5);
  const Eigen::Vector2d force = model.Inertia().cwiseProduct(accel) + model.CoriolisTimesVelocity(nu) + model.Friction(nu);
  // The plant's own dynamics confirm it: these torques give exactly the commanded ν̇.
  EXPECT_NEAR((model.Acceleration(nu, out.command) - accel).norm(), 0.0, 1e-12);
  EXPECT_NEAR((model.InputMatrix() * out.command - force).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(out.diagnostics[0], 0.2);
  EXPECT_DOUBLE_EQ(out.diagnostics[1], 0.5);
}

TEST(ComputedTorque, RefusesPlantsItCannotInvert) {
  EXPECT_EQ(testing::Refusal(kComputedTorque, {{"type", "unicycle"}, {"params", json::object()}}),
            "/controller/type: must fit the scenario's plant (computed-torque drives plants diffdrive; the plant "
            "is \"unicycle\"), got \"computed-torque\"");
  EXPECT_EQ(testing::Refusal(kComputedTorque, {{"type", "diffdrive"}, {"params", {{"measure_velocity", false}}}}),
            "/controller/type: must fit the scenario's plant (computed-torque reads velocity; the plant "
            "\"diffdrive\" measures pose), got \"computed-torque\"");
}

TEST(ComputedTorque, ResetClearsTheIntegral) {
  const auto plant = testing::MakePlant(kDiffDrive);
  auto controller = testing::MakeController(kComputedTorque, *plant);
  Observation observation;
  observation.velocity = Eigen::Vector2d::Zero();
  ReferencePoint reference;
  reference.v = 1.0;
  ControllerOutput out;
  out.command = Eigen::VectorXd::Zero(2);
  out.diagnostics = Eigen::VectorXd::Zero(4);
  controller->Reset(observation, reference);
  controller->Compute({observation, reference}, out);
  const Eigen::VectorXd first = out.command;
  for (int i = 0; i < 10; ++i) controller->Compute({observation, reference}, out);
  EXPECT_NEAR(out.diagnostics[2], 11 * 1e-3, 1e-15);  // z grew by e·dt per tick
  controller->Reset(observation, reference);
  controller->Compute({observation, reference}, out);
  EXPECT_EQ(out.command, first);
}

}  // namespace
}  // namespace wmrlab

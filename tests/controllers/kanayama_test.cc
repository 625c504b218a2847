#include "controllers/kanayama_controller.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/controllers/closed_loop_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::RunClosedLoop;

// A 1 m circle at 0.5 rad/s (v_r = 0.5 m/s) starting at (1, 0) heading north; the robot starts
// 0.3 m outside it (a pure cross-track offset).
const json kCircle = {{"type", "circle"}, {"params", {{"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5}}}};
const json kOffsetUnicycle = {{"type", "unicycle"}, {"params", {{"initial_pose", {1.3, 0.0, M_PI_2}}}}};

TEST(Kanayama, TracksACircleFromAnOffsetOnTheUnicycle) {
  const auto run = RunClosedLoop(kOffsetUnicycle, kCircle, {{"type", "kanayama"}, {"params", json::object()}},
                                 json::array(), 20.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  EXPECT_NEAR(run.MaxPositionError(0.0), 0.3, 1e-9);  // starts at the offset, never worse
  // Measured: 2.0e-4 m after 10 s, 1.2e-7 m at 20 s (linear lateral mode at −1 rad/s, double).
  EXPECT_LT(run.MaxPositionError(10.0), 1e-3);
  EXPECT_LT(std::hypot(run.Last("x_e"), run.Last("y_e")), 1e-5);
  EXPECT_LT(std::fabs(run.Last("theta_e")), 1e-3);
  // At convergence the command is the feedforward [v_r, ω_r].
  EXPECT_NEAR(run.Last("u0"), 0.5, 1e-3);
  EXPECT_NEAR(run.Last("u1"), 0.5, 1e-3);
  const double final_error = std::hypot(run.Last("x_e"), run.Last("y_e"));
  std::printf("kanayama circle: final position error %.3g m, max after 10 s %.3g m\n", final_error,
              run.MaxPositionError(10.0));
}

TEST(Kanayama, PresetKanayamaCircleShowsWhatItsDescriptionSays) {
  const auto run = testing::RunPreset("kanayama-circle");
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  EXPECT_NEAR(run.MaxPositionError(0.0), 0.3, 1e-9);
  EXPECT_LT(run.MaxPositionError(10.0), 1e-3);                    // "below 1 mm within 10 s"
  EXPECT_LT(std::hypot(run.Last("x_e"), run.Last("y_e")), 1e-6);  // "about 1e-7 m at 20 s"
}

TEST(Kanayama, SaturationHoldsTheCommandInsideItsLimits) {
  const json controller = {{"type", "kanayama"}, {"params", {{"max_speed", 0.6}, {"max_turn_rate", 0.7}}}};
  const json far_start = {{"type", "unicycle"}, {"params", {{"initial_pose", {2.0, -1.0, 0.0}}}}};
  const auto run = RunClosedLoop(far_start, kCircle, controller, json::array(), 40.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished);
  EXPECT_LE(run.MaxAbs("u0"), 0.6);
  EXPECT_LE(run.MaxAbs("u1"), 0.7);
  EXPECT_NEAR(run.MaxAbs("u0"), 0.6, 1e-12);  // the limit was reached: the test saturated something
  EXPECT_LT(std::hypot(run.Last("x_e"), run.Last("y_e")), 1e-2);
}

TEST(Kanayama, IsTheSharedLawOnTheObservedError) {
  const auto plant = testing::MakePlant(kOffsetUnicycle);
  auto controller = testing::MakeController({{"type", "kanayama"}, {"params", {{"k1", 2.0}, {"k2", 3.0}, {"k3", 4.0}}}}, *plant);
  EXPECT_EQ(controller->period(), 0.01);
  Observation observation;
  observation.pose = {0.1, -0.2, 0.3};
  ReferencePoint reference;
  reference.pose = {0.5, 0.4, -0.2};
  reference.v = 0.7;
  reference.omega = -0.1;
  ControllerOutput out;
  out.command = Eigen::VectorXd::Zero(2);
  out.diagnostics = Eigen::VectorXd::Zero(3);
  controller->Compute({observation, reference}, out);
  const Eigen::Vector3d e = TrackingError(observation.pose, reference.pose);
  EXPECT_DOUBLE_EQ(out.command[0], 0.7 * std::cos(e.z()) + 2.0 * e.x());
  EXPECT_DOUBLE_EQ(out.command[1], -0.1 + 3.0 * 0.7 * e.y() + 4.0 * std::sin(e.z()));
  EXPECT_EQ(out.diagnostics[1], e.y());
}

TEST(Kanayama, LiveChangesAreValidatedThenApplied) {
  const auto plant = testing::MakePlant(kOffsetUnicycle);
  auto controller = testing::MakeController({{"type", "kanayama"}, {"params", json::object()}}, *plant);
  EXPECT_EQ(controller->ValidateChanges({{"k1", -1.0}, {"period", 0.1}}, "/params").Message(),
            "/params/k1: must be > 0, got -1.0\n"
            "/params/period: cannot be changed while the run goes (not tunable), got 0.1");
  ASSERT_TRUE(controller->ValidateChanges({{"k2", 9.0}}, "/params").empty());
  controller->ApplyChanges({{"k2", 9.0}});
  EXPECT_EQ(controller->parameters()["k2"], 9.0);
  EXPECT_EQ(controller->parameters()["k1"], 1.0);
}

TEST(Kanayama, RefusesToDriveWheelTorquesDirectly) {
  const auto plant = testing::MakePlant({{"type", "diffdrive"}, {"params", json::object()}});
  try {
    testing::MakeController({{"type", "kanayama"}, {"params", json::object()}}, *plant);
    FAIL() << "kanayama accepted the diffdrive";
  } catch (const ValidationError& error) {
    EXPECT_STREQ(error.what(),
                 "/controller/type: must fit the scenario's plant (kanayama drives plants unicycle, velcmd; the plant "
                 "is \"diffdrive\"), got \"kanayama\"");
  }
}

TEST(Kanayama, BadParametersAreNamed) {
  ValidationIssues issues;
  Controllers().ResolveSpec({{"type", "kanayama"}, {"params", {{"k3", 0}, {"gain", 1}}}}, "/controller", issues);
  EXPECT_EQ(issues.Message(),
            "/controller/params/gain: is not a known parameter (known: k1, k2, k3, period, max_speed, max_turn_rate)\n"
            "/controller/params/k3: must be > 0, got 0");
}

}  // namespace
}  // namespace wmrlab

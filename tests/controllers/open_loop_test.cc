#include "controllers/open_loop_controller.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/controllers/closed_loop_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::RunClosedLoop;

const json kUnicycle = {{"type", "unicycle"}, {"params", json::object()}};
const json kStill = {{"type", "line"}, {"params", {{"speed", 0.0}}}};

TEST(OpenLoop, ZeroOrderHoldIsExactAtEveryStep) {
  // Zeros before 0.3 s, then three rows; the last one holds after 2.5 s.
  const json table = {{0.3, 0.5, 0.0}, {1.0, 0.5, 0.25}, {2.5, -0.2, 0.0}};
  const auto run = RunClosedLoop(kUnicycle, kStill, {{"type", "open-loop"}, {"params", {{"commands", table}}}},
                                 json::array(), 4.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  ASSERT_EQ(run.rows.size(), 4001u);  // period 0: a sample every step
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    const auto step = static_cast<int>(i);  // t = i · 1 ms
    double v = 0, w = 0, row = -1;
    if (step >= 2500) v = -0.2, w = 0.0, row = 2;
    else if (step >= 1000) v = 0.5, w = 0.25, row = 1;
    else if (step >= 300) v = 0.5, w = 0.0, row = 0;
    ASSERT_EQ(run.Value(i, "u0"), v) << "t = " << run.Value(i, "t");
    ASSERT_EQ(run.Value(i, "u1"), w) << "t = " << run.Value(i, "t");
    ASSERT_EQ(run.Value(i, "row"), row);
  }
  // The state integrates the held inputs: 0.7 s straight at 0.5 m/s, then an arc of radius 2 m.
  EXPECT_NEAR(run.Value(1000, "x"), 0.35, 1e-12);
  EXPECT_NEAR(run.Value(1000, "y"), 0.0, 1e-12);
  const double turned = 0.25 * 1.5;
  EXPECT_NEAR(run.Value(2500, "theta"), turned, 1e-12);
  EXPECT_NEAR(run.Value(2500, "x"), 0.35 + 2.0 * std::sin(turned), 1e-9);
  EXPECT_NEAR(run.Value(2500, "y"), 2.0 * (1 - std::cos(turned)), 1e-9);
}

TEST(OpenLoop, DrivesTorquesOnTheDiffDrive) {
  // Equal torques on both wheels accelerate straight ahead: v̇ = 2 τ / (r M̄_v).
  const json plant = {{"type", "diffdrive"}, {"params", json::object()}};
  const auto run = RunClosedLoop(plant, kStill, {{"type", "open-loop"}, {"params", {{"commands", {{0.0, 0.1, 0.1}}}}}},
                                 json::array(), 1.0, 1e-3, 10.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished);
  const double mass = 22.0 + 4.0 + 2 * 0.02 / (0.098 * 0.098);
  EXPECT_NEAR(run.Last("v"), 2 * 0.1 / 0.098 / mass, 1e-12);
  EXPECT_EQ(run.Last("omega"), 0.0);
}

TEST(OpenLoop, TableShapeProblemsAreAllNamed) {
  ValidationIssues issues;
  Controllers().ResolveSpec({{"type", "open-loop"}, {"params", {{"commands", {{0.0, 1.0, 2.0}, {0.0, 1.0}, {-1.0, 0.0, 0.0}}}}}},
                            "/controller", issues);
  EXPECT_EQ(issues.Message(),
            "/controller/params/commands/1: must have 3 numbers like row 0, got [0.0,1.0]\n"
            "/controller/params/commands/1/0: must be greater than the previous row's time 0.0, got 0.0\n"
            "/controller/params/commands/2/0: must be greater than the previous row's time 0.0, got -1.0");
  ValidationIssues empty;
  Controllers().ResolveSpec({{"type", "open-loop"}, {"params", json::object()}}, "/controller", empty);
  EXPECT_EQ(empty.Message(), "/controller/params/commands: must hold at least one row [t, u0, u1, ...], got []");
}

TEST(OpenLoop, RowWidthMustMatchThePlant) {
  const auto plant = testing::MakePlant(kUnicycle);
  try {
    testing::MakeController({{"type", "open-loop"}, {"params", {{"commands", {{0.0, 1.0, 2.0, 3.0}, {1.0, 0.0, 0.0, 0.0}}}}}},
                            *plant);
    FAIL() << "accepted 3 inputs for the unicycle";
  } catch (const ValidationError& error) {
    EXPECT_EQ(error.issues().size(), 2u);
    EXPECT_EQ(error.issues()[0].Message(),
              "/controller/params/commands/0: must have 3 numbers [t, then one per input of plant unicycle], got "
              "[0.0,1.0,2.0,3.0]");
  }
}

TEST(OpenLoop, NothingIsTunable) {
  const auto plant = testing::MakePlant(kUnicycle);
  auto controller = testing::MakeController({{"type", "open-loop"}, {"params", {{"commands", {{0.0, 1.0, 2.0}}}}}}, *plant);
  EXPECT_EQ(controller->ValidateChanges({{"commands", json::array()}}, "/params").Message(),
            "/params/commands: cannot be changed while the run goes (not tunable), got []");
}

}  // namespace
}  // namespace wmrlab

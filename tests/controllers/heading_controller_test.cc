// The worked example of docs/adding-a-controller.md: the `heading` controller, built from the
// production catalog through the production scenario parser and simulation builder.
#include "controllers/heading_controller.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;

// A unicycle 0.5 rad off the heading of a straight line along x at 0.2 m/s.
json HeadingScenario(const json& plant) {
  return {{"plant", plant},
          {"reference", {{"type", "line"}, {"params", {{"start", {0.0, 0.0}}, {"heading", 0.0}, {"speed", 0.2}}}}},
          {"controller", {{"type", "heading"}, {"params", {{"k", 2.0}}}}},
          {"duration", 5.0},
          {"dt", 0.001}};
}

const json kTurnedUnicycle = {{"type", "unicycle"}, {"params", {{"initial_pose", {0.0, 0.0, 0.5}}}}};

TEST(Heading, RunsInAScenarioAndTurnsTheRobotToTheReferenceHeading) {
  const testing::RecordedRun run = testing::RunScenario(HeadingScenario(kTurnedUnicycle));
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  // θ_e = wrap(θ_r − θ) obeys θ̇_e = −k θ_e (held for 10 ms): 0.5 e^{−10} ≈ 2.3e-5 rad after 5 s.
  EXPECT_NEAR(run.Value(0, "theta_e"), -0.5, 1e-12);
  EXPECT_LT(std::fabs(run.Last("theta_e")), 1e-4);
  EXPECT_NEAR(run.Last("heading_error"), run.Last("theta_e"), 1e-3);
  EXPECT_DOUBLE_EQ(run.Last("u0"), 0.2);  // v = v_r
}

TEST(Heading, TheCatalogRefusesAPlantItDoesNotDrive) {
  const json diffdrive = {{"type", "diffdrive"}, {"params", json::object()}};
  try {
    ParseScenario(HeadingScenario(diffdrive));
    FAIL() << "heading accepted the torque-driven diffdrive";
  } catch (const ValidationError& error) {
    EXPECT_STREQ(error.what(),
                 "/controller/type: must fit the scenario's plant (heading drives plants unicycle, velcmd; the plant "
                 "is \"diffdrive\"), got \"heading\"");
  }
}

TEST(Heading, ItsEntryDeclaresWhatItNeeds) {
  const auto* entry = Controllers().Find("heading");
  ASSERT_NE(entry, nullptr);
  EXPECT_EQ(entry->declares.ToJson(),
            json({{"plants", {"unicycle", "velcmd"}}, {"commands", {"body velocities"}}, {"measures", {"pose"}}}));
  ValidationIssues issues;
  Controllers().ResolveSpec({{"type", "heading"}, {"params", {{"k", 0.0}}}}, "/controller", issues);
  EXPECT_EQ(issues.Message(), "/controller/params/k: must be > 0, got 0.0");
}

}  // namespace
}  // namespace wmrlab

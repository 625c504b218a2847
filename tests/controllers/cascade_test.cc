#include "controllers/cascade_controller.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "tests/controllers/closed_loop_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::RunClosedLoop;

// Paper 000's platform (the diffdrive defaults), at rest 0.3 m outside a 1 m circle run at
// 0.5 rad/s (v_r = 0.5 m/s), under paper 000's torque disturbance τ_d = [sin(t/20), 2 sin(t/20)].
const json kPlatform = {{"type", "diffdrive"}, {"params", {{"initial_pose", {1.3, 0.0, M_PI_2}}}}};
const json kCircle = {{"type", "circle"}, {"params", {{"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5}}}};
const json kPaperTorque = json::array({{{"type", "paper000-torque"}, {"params", json::object()}}});

json Cascade(const json& extra = json::object()) {
  json params = {{"outer", {{"type", "kanayama"}, {"params", json::object()}}},
                 {"inner", {{"type", "computed-torque"}, {"params", json::object()}}}};
  params.update(extra);
  return {{"type", "cascade"}, {"params", params}};
}

ValidationIssues ResolveProblems(const json& spec) {
  ValidationIssues issues;
  Controllers().ResolveSpec(spec, "/controller", issues);
  return issues;
}

std::string ConstructionProblems(const json& spec, const json& plant_spec) {
  const auto plant = testing::MakePlant(plant_spec);
  try {
    testing::MakeController(spec, *plant);
  } catch (const ValidationError& error) {
    return error.what();
  }
  return "";
}

TEST(Cascade, KanayamaOverComputedTorqueTracksACircleUnderPaper000Torque) {
  const auto run = RunClosedLoop(kPlatform, kCircle, Cascade(), kPaperTorque, 30.0, 1e-3, 100.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  const double final_error = std::hypot(run.Last("x_e"), run.Last("y_e"));
  // Measured: final 3.1e-4 m, largest after 10 s 1.8e-3 m, |θ_e| after 20 s 7.6e-4 rad. The
  // residual is τ_d leaking through the inner PI loop (|e_v| ≈ 1.8e-3 m/s); without τ_d the same
  // run ends at 6e-11 m (next test).
  EXPECT_LT(final_error, 1e-3);
  EXPECT_LT(run.MaxPositionError(10.0), 4e-3);
  EXPECT_LT(run.MaxAbs("theta_e", 20.0), 2e-3);
  EXPECT_LT(run.MaxAbs("inner.v_error", 10.0), 4e-3);
  std::printf("cascade circle with tau_d: final %.3g m, max after 10 s %.3g m, max |theta_e| after 20 s %.3g rad\n",
              final_error, run.MaxPositionError(10.0), run.MaxAbs("theta_e", 20.0));
}

TEST(Cascade, WithoutDisturbanceTheCircleIsTrackedToRoundoff) {
  const auto run = RunClosedLoop(kPlatform, kCircle, Cascade(), json::array(), 30.0, 1e-3, 100.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished);
  EXPECT_LT(std::hypot(run.Last("x_e"), run.Last("y_e")), 1e-8);
  EXPECT_LT(run.MaxPositionError(10.0), 1e-3);
}

TEST(Cascade, OuterIsHeldBetweenItsTicksAndItsRateIsTheBackwardDifference) {
  const double period = 0.2;
  const auto run = RunClosedLoop(kPlatform, kCircle, Cascade({{"outer_period", period}}), kPaperTorque, 5.0, 1e-3, 1000.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished);
  ASSERT_EQ(run.rows.size(), 5001u);
  int ticks = 0;
  for (std::size_t i = 1; i < run.rows.size(); ++i) {
    const bool outer_tick = i % 200 == 0;  // t = 0.2 k
    if (!outer_tick) {
      ASSERT_EQ(run.Value(i, "v_d"), run.Value(i - 1, "v_d")) << "t = " << run.Value(i, "t");
      ASSERT_EQ(run.Value(i, "omega_d"), run.Value(i - 1, "omega_d"));
      ASSERT_EQ(run.Value(i, "v_d_rate"), run.Value(i - 1, "v_d_rate"));
      continue;
    }
    ++ticks;
    EXPECT_NEAR(run.Value(i, "v_d_rate"), (run.Value(i, "v_d") - run.Value(i - 1, "v_d")) / period, 1e-9);
    EXPECT_NEAR(run.Value(i, "omega_d_rate"), (run.Value(i, "omega_d") - run.Value(i - 1, "omega_d")) / period, 1e-9);
  }
  EXPECT_EQ(ticks, 25);
  EXPECT_EQ(run.Value(0, "v_d_rate"), 0.0);  // no previous output at the first tick
  // The outer's own diagnostics pass through, prefixed.
  EXPECT_NE(run.Value(200, "outer.kanayama_y_e"), 0.0);
}

TEST(Cascade, RateFeedforwardHelpsTheInnerLoopWhenTheOuterIsSlow) {
  const json slow = {{"outer_period", 0.2}};
  json slow_zero = slow;
  slow_zero["desired_rate"] = "zero";
  const auto difference = RunClosedLoop(kPlatform, kCircle, Cascade(slow), kPaperTorque, 30.0, 1e-3, 1000.0);
  const auto zero = RunClosedLoop(kPlatform, kCircle, Cascade(slow_zero), kPaperTorque, 30.0, 1e-3, 1000.0);
  EXPECT_EQ(zero.MaxAbs("v_d_rate") + zero.MaxAbs("omega_d_rate"), 0.0);
  // After the first second, while the robot converges, the outer's ω_d moves quickly: measured
  // 0.029 rad/s of inner ω error with the rate fed forward against 0.082 without.
  const double with_rate = difference.MaxAbs("inner.omega_error", 1.0), without = zero.MaxAbs("inner.omega_error", 1.0);
  EXPECT_LT(2 * with_rate, without);
  std::printf("outer period 0.2 s: inner max |e_w| after 1 s %.3g with difference, %.3g with zero\n", with_rate, without);
}

TEST(Cascade, DiagnosticsAndParametersNameBothParts) {
  const auto plant = testing::MakePlant(kPlatform);
  auto controller = testing::MakeController(Cascade({{"outer", {{"type", "kanayama"}, {"params", {{"k1", 2.0}}}}}}), *plant);
  std::vector<std::string> names, units;
  for (const ChannelSpec& channel : controller->diagnostic_channels()) {
    names.push_back(channel.name);
    units.push_back(channel.unit);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"v_d", "omega_d", "v_d_rate", "omega_d_rate", "outer.kanayama_x_e",
                                             "outer.kanayama_y_e", "outer.kanayama_theta_e", "inner.v_error",
                                             "inner.omega_error", "inner.v_integral", "inner.omega_integral"}));
  // The prefixes keep each part's units.
  EXPECT_EQ(units, (std::vector<std::string>{"m/s", "rad/s", "m/s²", "rad/s²", "m", "m", "rad", "m/s", "rad/s", "m",
                                             "rad"}));
  EXPECT_EQ(controller->period(), 0.0);  // the inner's: every step
  EXPECT_FALSE(controller->reports_solver());
  const json params = controller->parameters();
  EXPECT_EQ(params["outer"]["type"], "kanayama");
  EXPECT_EQ(params["outer"]["params"]["k1"], 2.0);
  EXPECT_EQ(params["outer"]["params"]["period"], 0.01);  // defaults filled in
  EXPECT_EQ(params["inner"]["params"]["kp"], json({10.0, 10.0}));
  EXPECT_EQ(params["desired_rate"], "difference");
}

TEST(Cascade, NestedProblemsPointIntoTheParts) {
  EXPECT_EQ(ResolveProblems(Cascade({{"outer", {{"type", "kanayama"}, {"params", {{"k1", -2}}}}},
                                     {"inner", {{"type", "computed-torque"}, {"params", {{"kp", {1.0}}}}}}}))
                .Message(),
            "/controller/params/outer/params/k1: must be > 0, got -2\n"
            "/controller/params/inner/params/kp: must have exactly 2 elements, got [1.0]");
  EXPECT_EQ(ResolveProblems(Cascade({{"inner", {{"type", "cascade"}, {"params", json::object()}}}})).Message(),
            "/controller/params/inner/type: must not be cascade (a cascade's outer and inner are plain controllers), "
            "got \"cascade\"");
  EXPECT_EQ(ResolveProblems({{"type", "cascade"}, {"params", {{"outer", {{"type", "no-such-law"}}}, {"speed", 1}}}}).Message(),
            "/controller/params/speed: is not a known parameter (known: outer, inner, outer_period, desired_rate)\n"
            "/controller/params/inner: is required\n"
            "/controller/params/outer/type: must be one of: " + Controllers().Names() + ", got \"no-such-law\"");
}

TEST(Cascade, ConstructionProblemsOfThePartsAreReportedTogether) {
  // An open-loop inner with rows too wide, and computed torque as the inner on a kinematic plant.
  const json bad_table = {{"type", "open-loop"}, {"params", {{"commands", {{0.0, 1.0, 2.0, 3.0}}}}}};
  EXPECT_EQ(ConstructionProblems(Cascade({{"inner", bad_table}}), kPlatform),
            "/controller/params/inner/params/commands/0: must have 3 numbers [t, then one per input of plant "
            "diffdrive], got [0.0,1.0,2.0,3.0]");
  EXPECT_EQ(ConstructionProblems(Cascade(), {{"type", "unicycle"}, {"params", json::object()}}),
            "/controller/params/inner/type: must fit the scenario's plant (computed-torque drives plants diffdrive; "
            "the plant is \"unicycle\"), got \"computed-torque\"");
}

TEST(Cascade, PartsInTheWrongRoleAreRefused) {
  // Computed torque needs the dynamic plant; the outer only sees a unicycle.
  EXPECT_EQ(ConstructionProblems(Cascade({{"outer", {{"type", "computed-torque"}, {"params", json::object()}}}}), kPlatform),
            "/controller/params/outer/type: must be a kinematic controller commanding [v, ω] (a cascade's outer sees "
            "the robot as a unicycle; it said: must fit the scenario's plant (computed-torque drives plants diffdrive; "
            "the plant is \"unicycle\")), got \"computed-torque\"");
  // Kanayama as the inner would feed [v, ω] to the wheels as torques.
  EXPECT_EQ(ConstructionProblems(Cascade({{"inner", {{"type", "kanayama"}, {"params", json::object()}}}}), kPlatform),
            "/controller/params/inner/type: must fit the scenario's plant (kanayama drives plants unicycle, velcmd; "
            "the plant is \"diffdrive\"), got \"kanayama\"");
}

TEST(Cascade, LiveChangesRouteToTheParts) {
  const auto plant = testing::MakePlant(kPlatform);
  auto controller = testing::MakeController(Cascade(), *plant);
  EXPECT_EQ(controller->ValidateChanges({{"outer", {{"k1", -1.0}}}, {"inner", {{"model_scale", 2.0}}},
                                         {"outer_period", 1.0}, {"gain", 1.0}},
                                        "/params")
                .Message(),
            "/params/gain: is not a known key (known: outer, inner)\n"
            "/params/inner/model_scale: cannot be changed while the run goes (not tunable), got 2.0\n"
            "/params/outer/k1: must be > 0, got -1.0\n"
            "/params/outer_period: cannot be changed while the run goes (not tunable), got 1.0");
  const json change = {{"outer", {{"k3", 5.0}}}, {"inner", {{"kp", {3.0, 4.0}}}}};
  ASSERT_TRUE(controller->ValidateChanges(change, "/params").empty());
  controller->ApplyChanges(change);
  EXPECT_EQ(controller->parameters()["outer"]["params"]["k3"], 5.0);
  EXPECT_EQ(controller->parameters()["inner"]["params"]["kp"], json({3.0, 4.0}));
}

TEST(Cascade, ResetRestartsTheOuterSchedule) {
  const auto plant = testing::MakePlant(kPlatform);
  auto controller = testing::MakeController(Cascade({{"outer_period", 0.1}}), *plant);
  Observation observation;
  observation.velocity = Eigen::Vector2d::Zero();
  ReferencePoint reference = References().Find("circle")->make({{"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5}, {"phase", 0.0}})->At(0.0);
  ControllerOutput out;
  out.command = Eigen::VectorXd::Zero(2);
  out.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(controller->diagnostic_channels().size()));
  auto run_once = [&] {
    observation.t = 0.0;
    observation.pose = {1.0, 0.0, M_PI_2};
    controller->Reset(observation, reference);
    std::vector<double> v_d;
    for (int k = 0; k <= 300; ++k) {
      observation.t = 1e-3 * k;
      observation.pose = {1.0 + 0.001 * k, 0.0, M_PI_2};
      controller->Compute({observation, reference}, out);
      v_d.push_back(out.diagnostics[1]);  // ω_d: the moving pose changes y_e
    }
    return v_d;
  };
  const auto first = run_once(), second = run_once();
  EXPECT_EQ(first, second);
  // Outer ticks at 0, 0.1, 0.2, 0.3 s: four distinct values of ω_d.
  std::vector<double> distinct(first.begin(), first.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  EXPECT_EQ(distinct.size(), 4u);
}

TEST(Cascade, PresetRmpcCascadeRunsTheTubeMpcOverComputedTorque) {
  if (!Controllers().Find("rmpc")) GTEST_SKIP() << "rmpc is not registered in this build";
  const auto run = testing::RunPreset("rmpc-cascade");
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  double tube_entry = -1;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    const double measure = std::fabs(run.Value(i, "x_e")) + std::fabs(run.Value(i, "y_e"));
    if (measure >= 0.0542) tube_entry = -1;
    else if (tube_entry < 0) tube_entry = run.Value(i, "t");
  }
  const auto& solver = run.outcome.metrics["solver"];
  std::printf("rmpc-cascade: enters |x_e|+|y_e| < 0.0542 for good at %.3g s, final position error %.3g m, "
              "max after 10 s %.3g m; solver %s\n",
              tube_entry, std::hypot(run.Last("x_e"), run.Last("y_e")), run.MaxPositionError(10.0), solver.dump().c_str());
  // Measured: in the tube for good from 2.0 s, 1.9e-4 m at 30 s, 1.35e-3 m at most after 10 s.
  EXPECT_GT(tube_entry, 0.0);
  EXPECT_LT(tube_entry, 3.0);
  EXPECT_LT(run.MaxPositionError(10.0), 5e-3);
  // One solve per δ = 0.1 s (t = 0, 0.1, ..., 30), each counted once although the cascade ticks every 1 ms.
  EXPECT_EQ(solver["solves"], 301);
  EXPECT_EQ(solver["failures"], 0);
  // The MPC's predicted horizon (N + 1 poses) reaches the samples through the cascade.
  EXPECT_EQ(run.predicted_pose_counts.back(), 11u);
  EXPECT_GE(run.layout.IndexOf("solve_us"), 0);
}

// Issue 16: the MPC's command stays in U_tube, the robot's actual velocity leaves it (the
// cascade's tube diagnostics and their run metrics); a tube tightened for the inner loop's error
// and a stiff inner loop keep it inside (the remedy presets/rmpc-cascade.json describes).
TEST(Cascade, RmpcCascadeKeepsItsCommandInTheInputTubeButNotTheActualVelocity) {
  if (!Controllers().Find("rmpc")) GTEST_SKIP() << "rmpc is not registered in this build";
  const auto run = testing::RunPreset("rmpc-cascade");
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  const json& outputs = run.outcome.metrics["outputs"];
  // Measured: command ratio max 1.0000 (on the boundary during the turn), actual 1.250, 1.48 s outside.
  EXPECT_LE(outputs["command_tube_ratio"]["max"].get<double>(), 1.0 + 1e-6);
  EXPECT_EQ(outputs["command_time_outside_tube"]["final"].get<double>(), 0.0);
  EXPECT_GT(outputs["actual_velocity_tube_ratio"]["max"].get<double>(), 1.1);
  EXPECT_GT(outputs["actual_velocity_time_outside_tube"]["final"].get<double>(), 0.5);
  // The time outside only grows, and the ratio is the outer's input_tube over λ_tube for the command.
  EXPECT_EQ(outputs["actual_velocity_time_outside_tube"]["max"], outputs["actual_velocity_time_outside_tube"]["final"]);
  EXPECT_NEAR(outputs["command_tube_ratio"]["max"].get<double>(),
              outputs["outer.input_tube"]["max"].get<double>() / 0.6636, 1e-9);

  const double paper_lambda = 0.6636, tightened = 0.655;
  const auto remedy = testing::RunPreset(
      "rmpc-cascade", {{"controller",
                        {{"params",
                          {{"desired_rate", "zero"},
                           {"outer", {{"params", {{"lambda_tube", tightened}}}}},
                           {"inner", {{"params", {{"kp", {100.0, 100.0}}, {"ki", {100.0, 100.0}}}}}}}}}}});
  ASSERT_EQ(remedy.outcome.status, RunStatus::kFinished) << remedy.outcome.message;
  const json& kept = remedy.outcome.metrics["outputs"];
  // Measured: 0.9963 of the paper's tube at most; no solver failure; final error 5.9e-5 m.
  EXPECT_LT(kept["actual_velocity_tube_ratio"]["max"].get<double>() * tightened / paper_lambda, 1.0);
  EXPECT_EQ(remedy.outcome.metrics["solver"]["failures"], 0);
  EXPECT_LT(std::hypot(remedy.Last("x_e"), remedy.Last("y_e")), 1e-3);
}

// The preset drives its outer MPC with the Gauss-Newton real-time iteration (12-25x faster than
// NLopt's SLSQP here, see bench_sim); both solve the same problem, so the closed loops must agree.
TEST(Cascade, PresetRmpcCascadeTracksAlikeWithTheRtiAndWithSlsqp) {
  if (!Controllers().Find("rmpc")) GTEST_SKIP() << "rmpc is not registered in this build";
  const auto rti = testing::RunPreset("rmpc-cascade");
  const auto slsqp = testing::RunPreset(
      "rmpc-cascade", {{"controller", {{"params", {{"outer", {{"params", {{"solver", "nlopt"}}}}}}}}}});
  ASSERT_EQ(rti.outcome.status, RunStatus::kFinished) << rti.outcome.message;
  ASSERT_EQ(slsqp.outcome.status, RunStatus::kFinished) << slsqp.outcome.message;
  ASSERT_EQ(rti.rows.size(), slsqp.rows.size());
  double largest_gap = 0;
  for (std::size_t i = 0; i < rti.rows.size(); ++i)
    largest_gap = std::max(largest_gap, std::hypot(rti.Value(i, "x") - slsqp.Value(i, "x"), rti.Value(i, "y") - slsqp.Value(i, "y")));
  const double rti_final = std::hypot(rti.Last("x_e"), rti.Last("y_e"));
  const double slsqp_final = std::hypot(slsqp.Last("x_e"), slsqp.Last("y_e"));
  std::printf("rmpc-cascade RTI vs SLSQP outer: largest path gap %.3g m, final error %.3g vs %.3g m\n", largest_gap,
              rti_final, slsqp_final);
  // Measured: path gap 8.5e-3 m at most (during the first turn), final errors 1.86e-4 and 1.88e-4 m.
  EXPECT_LT(largest_gap, 0.02);
  EXPECT_LT(rti_final, 1e-3);
  EXPECT_LT(slsqp_final, 1e-3);
  EXPECT_EQ(rti.outcome.metrics["solver"]["failures"], 0);
  EXPECT_EQ(slsqp.outcome.metrics["solver"]["failures"], 0);
}

}  // namespace
}  // namespace wmrlab

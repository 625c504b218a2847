#include "controllers/feedback_linearization_controller.h"

#include <cmath>
#include <complex>
#include <cstdio>

#include <gtest/gtest.h>

#include "controllers/models/look_ahead_output.h"
#include "sim/velcmd_plant.h"
#include "tests/controllers/closed_loop_run.h"
#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::MakeController;
using testing::MakePlant;
using testing::RecordedRun;
using testing::SizedOutput;
using testing::RunClosedLoop;
using testing::ChannelFigures;
using testing::Figures;
using testing::RunPreset;

std::string ResolveMessage(const json& spec) {
  ValidationIssues issues;
  Controllers().ResolveSpec(spec, "/controller", issues);
  return issues.Message();
}

TEST(FeedbackLinearization, RejectsGainsBreakingTheHurwitzRuleByName) {
  EXPECT_EQ(ResolveMessage({{"type", "arfl-pid"}, {"params", {{"kp", 1.0}, {"kv", 2.0}, {"ka", 3.0}}}}),
            "/controller/params/ka: must be < kp·kv = 2 (rule kp kv > ka: the error polynomial s³ + kv s² + kp s + ka "
            "must be Hurwitz; kp = 1, kv = 2), got 3.0");
  EXPECT_EQ(ResolveMessage({{"type", "fl"}, {"params", {{"kp", 0.5}, {"kv", 0.4}, {"ka", 0.2}}}}),
            "/controller/params/ka: must be < kp·kv = 0.2 (rule kp kv > ka: the error polynomial s³ + kv s² + kp s + ka "
            "must be Hurwitz; kp = 0.5, kv = 0.4), got 0.2");
  // adaptive-fl has no integral: the rule does not apply, ka is not even a parameter.
  EXPECT_EQ(ResolveMessage({{"type", "adaptive-fl"}, {"params", {{"ka", 0.2}}}}),
            "/controller/params/ka: is not a known parameter (known: look_ahead, kp, kv, beta1, period, nominal, "
            "adaptation_gain, sigma1, min_gain_fraction)");
}

TEST(FeedbackLinearization, RejectsFilteredErrorsThatAreNotStrictlyPositiveReal) {
  EXPECT_EQ(ResolveMessage({{"type", "adaptive-fl"}, {"params", {{"kv", 2.0}, {"beta1", 2.5}}}}),
            "/controller/params/beta1: must be < kv = 2 (SPR rule 0 < beta1 < kv: H(s) = E1(s)/disturbance(s) needs "
            "lim ω² Re H(jω) = kv − beta1 > 0), got 2.5");
  // kp = 1, kv = 2, ka = 0.2, β1 = 0.5 with β2 = 0.9: β1 kp − β2 kv − ka = −1.5 and
  // (−1.5)² = 2.25 ≥ 4 (kv − β1) β2 ka = 1.08: Re H(jω) < 0 around ω = √(1.5/3) = 0.71 rad/s.
  EXPECT_EQ(ResolveMessage({{"type", "arfl-pid"}, {"params", {{"beta2", 0.9}}}}),
            "/controller/params/beta2: breaks SPR: Re H(jω) ≤ 0 near ω = 0.707107 rad/s (rule beta1·kp − beta2·kv − ka "
            "≥ 0 or (beta1·kp − beta2·kv − ka)² < 4 (kv − beta1) beta2·ka; beta1 = 0.5, beta2 = 0.9, kp = 1, kv = 2, "
            "ka = 0.2 give beta1·kp − beta2·kv − ka = -1.5, 4 (kv − beta1) beta2·ka = 1.08), got 0.9");
  // A β2 off the paper's line that is still SPR (the discriminant branch): β2 = 0.4 gives
  // β1 kp − β2 kv − ka = −0.5 but 0.25 < 4 · 1.5 · 0.4 · 0.2 = 0.48.
  EXPECT_EQ(ResolveMessage({{"type", "arfl-pid"}, {"params", {{"beta2", 0.4}}}}), "");
  // Every problem at once.
  EXPECT_EQ(ResolveMessage({{"type", "arfl-pid"}, {"params", {{"ka", 5.0}, {"beta1", 3.0}, {"nominal", {1.0, 2.0}}}}}),
            "/controller/params/nominal: must be empty (the plant's own values) or 6 numbers [theta1, theta2, p1, p2, "
            "p3, p4], got [1.0,2.0]\n"
            "/controller/params/ka: must be < kp·kv = 2 (rule kp kv > ka: the error polynomial s³ + kv s² + kp s + ka "
            "must be Hurwitz; kp = 1, kv = 2), got 5.0\n"
            "/controller/params/beta1: must be < kv = 2 (SPR rule 0 < beta1 < kv: H(s) = E1(s)/disturbance(s) needs "
            "lim ω² Re H(jω) = kv − beta1 > 0), got 3.0");
  // The paper's gains pass, and so does a β pair off the paper's β1 = kp/kv, β2 = ka/kv line.
  EXPECT_EQ(ResolveMessage({{"type", "arfl-pid"}, {"params", {{"kp", 1.0}, {"kv", 2.0}, {"ka", 0.2}, {"beta1", 0.5}, {"beta2", 0.1}}}}), "");
  EXPECT_EQ(ResolveMessage({{"type", "arfl-pid"}, {"params", {{"beta1", 1.0}, {"beta2", 0.3}}}}), "");
}

TEST(FeedbackLinearization, ChecksTheGainsAtConstructionToo) {
  // Parameters that passed the schema alone (a caller that skipped the registry's resolve).
  const auto plant = MakePlant({{"type", "velcmd"}, {"params", json::object()}});
  ValidationIssues issues;
  const json params = FeedbackLinearizationController::Schema(FeedbackLinearizationController::Variant::kAdaptiveRobustPid)
                          .Resolve({{"ka", 3.0}}, "/controller/params", issues);
  ASSERT_TRUE(issues.empty());
  const auto* entry = Controllers().Find("arfl-pid");
  ASSERT_NE(entry, nullptr);
  const auto make = entry->make;
  try {
    make(params, ControllerContext{*plant, 1e-3, 1});
    FAIL() << "built with kp kv < ka";
  } catch (const ValidationError& error) {
    EXPECT_STREQ(error.what(),
                 "/controller/params/ka: must be < kp·kv = 2 (rule kp kv > ka: the error polynomial s³ + kv s² + kp s + "
                 "ka must be Hurwitz; kp = 1, kv = 2), got 3.0");
  }
}

TEST(FeedbackLinearization, SprRuleAgreesWithTheFrequencyResponse) {
  // The closed-form rule against a dense scan of Re H(jω) for a grid of gains.
  int accepted = 0, rejected = 0;
  for (double kp : {0.5, 1.0, 3.0})
    for (double kv : {0.5, 2.0, 4.0})
      for (double ka : {0.1, 0.5, 2.0})
        for (double beta1 : {0.2, 1.0, 3.0})
          for (double beta2 : {0.05, 0.3, 1.0}) {
            const json p = {{"kp", kp}, {"kv", kv}, {"ka", ka}, {"beta1", beta1}, {"beta2", beta2}};
            ValidationIssues issues;
            FeedbackLinearizationController::CheckGains(FeedbackLinearizationController::Variant::kAdaptiveRobustPid, p,
                                                        "", issues);
            bool spr = kp * kv > ka;  // denominator Hurwitz
            for (double w = 1e-3; w < 1e3 && spr; w *= 1.01) {
              const std::complex<double> s(0.0, w);
              const auto h = (s * s + beta1 * s + beta2) / (s * s * s + kv * s * s + kp * s + ka);
              if (h.real() <= 0) spr = false;
            }
            spr = spr && kv > beta1;  // lim ω² Re H > 0
            EXPECT_EQ(issues.empty(), spr) << p.dump() << " " << issues.Message();
            (spr ? accepted : rejected)++;
          }
  EXPECT_GT(accepted, 20);
  EXPECT_GT(rejected, 20);
}

TEST(FeedbackLinearization, LinearizesTheLookAheadPointExactly) {
  // With the plant's own parameters and no unstructured term, the command gives ÿ = η: the
  // plant's derivative confirms it, on the velocity-commanded robot and on the DC-motor robot.
  for (const json& plant_spec : {json{{"type", "velcmd"}, {"params", {{"initial_pose", {0.3, -0.2, 0.7}}}}},
                                 json{{"type", "diffdrive"}, {"params", {{"motors", true}, {"viscous_friction", {0.4, 0.1}}}}}}) {
    SCOPED_TRACE(plant_spec.dump());
    const auto plant = MakePlant(plant_spec);
    auto controller = MakeController({{"type", "fl"}, {"params", {{"look_ahead", 0.25}, {"ka", 0.0}}}}, *plant);
    Observation observation;
    observation.pose = Eigen::Vector3d(0.3, -0.2, 0.7);
    observation.velocity = Eigen::Vector2d(0.4, -0.3);
    ReferencePoint reference;
    reference.pose = Eigen::Vector3d(0.6, 0.1, 0.0);
    reference.velocity = Eigen::Vector2d(0.1, 0.2);
    reference.acceleration = Eigen::Vector2d(-0.05, 0.02);
    ControllerOutput out = SizedOutput(*controller);
    controller->Reset(observation, reference);
    controller->Compute({observation, reference}, out);

    Eigen::VectorXd x(5), dx(5);
    x << observation.pose, observation.velocity;
    plant->Derivative(0.0, x, out.command, PlantDisturbance{}, dx);
    const Eigen::Vector2d nu = observation.velocity;
    const LookAheadState state = EvaluateLookAhead(observation.pose, nu, 0.25);
    const Eigen::Vector2d output_acceleration = state.jacobian_rate + state.jacobian * Eigen::Vector2d(dx[3], dx[4]);
    const Eigen::Vector2d error = state.point - reference.pose.head<2>();
    const Eigen::Vector2d eta = reference.acceleration - 1.0 * error - 2.0 * (state.velocity - reference.velocity);
    EXPECT_NEAR((output_acceleration - eta).norm(), 0.0, 1e-12);
    // And the look-ahead point is reported for the canvas.
    EXPECT_NEAR(out.diagnostics[0], 0.3 + 0.25 * std::cos(0.7), 1e-15);
    EXPECT_NEAR(out.diagnostics[1], -0.2 + 0.25 * std::sin(0.7), 1e-15);
  }
}

TEST(FeedbackLinearization, AdaptiveLawsFollowSigmaModificationAndResetRestoresThem) {
  const auto plant = MakePlant({{"type", "velcmd"}, {"params", json::object()}});
  auto controller = MakeController(
      {{"type", "arfl-pid"},
       {"params", {{"period", 0.01}, {"nominal", {3.0, 3.0, 0.0, 3.0, 0.0, 3.0}}, {"bound_initial", {0.1, 0.0, 0.0}}}}},
      *plant);
  const auto& fl = dynamic_cast<const FeedbackLinearizationController&>(*controller);
  Observation observation;
  observation.velocity = Eigen::Vector2d(0.2, 0.1);
  ReferencePoint reference;
  reference.pose = Eigen::Vector3d(1.0, 0.5, 0.0);
  ControllerOutput out = SizedOutput(*controller);
  controller->Reset(observation, reference);
  controller->Compute({observation, reference}, out);
  EXPECT_EQ(fl.estimate(), fl.nominal());  // the first tick has no past interval to learn from
  const Eigen::Vector2d first_input(out.command[0], out.command[1]);  // velcmd: Π = I, so u = ū
  // Second tick, same measurement: ϑ̂ += h Γ1 (Wᵀ E1 − σ1 (ϑ̂ − ϑ0)) with W = T R(ū_previous, ν).
  observation.t = 0.01;
  controller->Compute({observation, reference}, out);
  const LookAheadState state = EvaluateLookAhead(observation.pose, observation.velocity, 0.2);
  const Eigen::Vector2d error = state.point - reference.pose.head<2>();
  const Eigen::Vector2d filtered = state.velocity + 0.5 * error + 0.1 * (0.01 * error);
  const Eigen::Matrix<double, 2, 6> w = state.jacobian * VelocityRegressorOf(first_input, observation.velocity);
  const VelocityParameters gain = (VelocityParameters() << 20, 20, 1, 20, 1, 20).finished();
  const VelocityParameters expected = fl.nominal() + 0.01 * gain.cwiseProduct(w.transpose() * filtered);
  EXPECT_NEAR((fl.estimate() - expected).norm(), 0.0, 1e-12);
  controller->Reset(observation, reference);
  EXPECT_EQ(fl.estimate(), fl.nominal());
}

TEST(FeedbackLinearization, RefusesPlantsItCannotLinearize) {
  EXPECT_EQ(testing::Refusal({{"type", "arfl-pid"}, {"params", json::object()}}, {{"type", "unicycle"}}),
            "/controller/type: must fit the scenario's plant (arfl-pid drives plants velcmd, diffdrive; the plant "
            "is \"unicycle\"), got \"arfl-pid\"");
  EXPECT_EQ(testing::Refusal({{"type", "fl"}, {"params", json::object()}},
                             {{"type", "velcmd"}, {"params", {{"measure_velocity", false}}}}),
            "/controller/type: must fit the scenario's plant (fl reads velocity; the plant \"velcmd\" measures "
            "pose), got \"fl\"");
}

// ---------------------------------------------------------------------------------------------
// Paper 002, Fig. 3: the circle y_r = [0.5 + cos 0.05t, 0.5 + sin 0.05t] from (0.75, 0.25, 0) at
// rest, kp = 1, kv = 2, ka = 0.2, β1 = 0.5, β2 = 0.1, payload on at 40 s and off at 85 s, bounded
// unstructured terms on, over one lap (126 s). One preset per controller.

struct ArflResult {
  ChannelFigures whole, settled;
};

ArflResult RunArflPreset(const std::string& name) {
  const RecordedRun run = RunPreset(name);
  EXPECT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  ArflResult result{Figures(run, "look_ahead_error"), Figures(run, "look_ahead_error", 20.0)};
  std::printf("%-24s look-ahead error: whole run RMS %.4f m, max %.3f m, final %.4f m; t >= 20 s RMS %.4f m, max %.4f m\n",
              name.c_str(), result.whole.rms, result.whole.max, result.whole.final, result.settled.rms,
              result.settled.max);
  return result;
}

TEST(FeedbackLinearization, ArflCircleRanksTheThreeControllers) {
  const ArflResult fl = RunArflPreset("arfl-circle-fl");
  const ArflResult adaptive = RunArflPreset("arfl-circle-adaptive-fl");
  const ArflResult arfl = RunArflPreset("arfl-circle");
  // Each closes the loop on the whole lap with the payload steps and the unstructured terms on
  // (the 0.60 m initial error dominates the whole-run RMS).
  for (const ArflResult* r : {&fl, &adaptive, &arfl}) {
    EXPECT_LT(r->whole.rms, 0.07);
    EXPECT_LT(r->settled.max, 0.05);
    EXPECT_LT(r->whole.final, 0.025);
  }
  EXPECT_LT(arfl.settled.max, 0.01);
  EXPECT_LT(arfl.whole.final, 0.003);
  // Our ranking by RMS over the whole lap: arfl-pid < adaptive-fl < fl, the paper's claim that
  // arfl-pid tracks best. The adaptive-fl/fl order is a close call set by the first seconds
  // (adaptation speeds the approach); after the transient (t >= 20 s) fl, which keeps the
  // integral that adaptive-fl lacks, beats adaptive-fl: the unstructured friction and
  // sinusoidal terms are not in the regressor, so only ∫e (and v_R) remove their effect.
  EXPECT_LT(arfl.whole.rms, adaptive.whole.rms);
  EXPECT_LT(adaptive.whole.rms, fl.whole.rms);
  EXPECT_LT(arfl.settled.rms, fl.settled.rms);
  EXPECT_LT(fl.settled.rms, adaptive.settled.rms);
}

TEST(FeedbackLinearization, DrivesTheDcMotorRobotWithVoltagesUnderPaper000Torque) {
  // Paper 002's theory section: P2 with DC motors, voltage input (saturated at 24 V), nominal
  // parameters from the plant's model, the circle of Fig. 3 and τ_d = [sin(t/20), 2 sin(t/20)].
  const json plant = {{"type", "diffdrive"}, {"params", {{"motors", true}, {"initial_pose", {0.75, 0.25, 0.0}}}}};
  const json reference = {{"type", "circle"}, {"params", {{"center", {0.5, 0.5}}, {"radius", 1.0}, {"rate", 0.05}}}};
  const json disturbance = json::array({{{"type", "paper000-torque"}, {"params", json::object()}}});
  ChannelFigures settled[3];
  int k = 0;
  for (const char* type : {"fl", "adaptive-fl", "arfl-pid"}) {
    const RecordedRun run = RunClosedLoop(plant, reference, {{"type", type}, {"params", json::object()}}, disturbance,
                                          126.0, 1e-3, 20.0);
    ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << type << ": " << run.outcome.message;
    settled[k] = Figures(run, "look_ahead_error", 20.0);
    std::printf("diffdrive+motors %-12s t >= 20 s: RMS %.4f m, max %.4f m, final %.4f m; peak |u| %.1f V\n", type,
                settled[k].rms, settled[k].max, settled[k].final,
                std::max(run.MaxAbs("u0"), run.MaxAbs("u1")));
    ++k;
  }
  // τ_d accelerates the 30 kg robot by up to ~1 m/s²; the PID alone (kp = 1) leaves a large
  // slowly varying error, the adaptive bound and v_R of arfl-pid remove most of it.
  EXPECT_LT(settled[2].rms, 0.02);
  EXPECT_LT(settled[2].final, 0.02);
  EXPECT_GT(settled[0].rms, 10 * settled[2].rms);
  EXPECT_GT(settled[1].rms, 5 * settled[2].rms);
}

}  // namespace
}  // namespace wmrlab

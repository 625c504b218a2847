#include "controllers/two_time_scale_controller.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "sim/diffdrive_plant.h"
#include "tests/controllers/closed_loop_run.h"
#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::ChannelFigures;
using testing::DifferenceFigures;
using testing::Figures;
using testing::LoadPreset;
using testing::MakeController;
using testing::MakePlant;
using testing::RecordedRun;
using testing::SizedOutput;
using testing::RunClosedLoop;
using testing::RunScenario;

TEST(TwoTimeScale, ComputesTheBacksteppedAccelerationAndInvertsTheDynamics) {
  const auto plant = MakePlant({{"type", "diffdrive"}, {"params", json::object()}});
  auto controller = MakeController({{"type", "two-time-scale"}, {"params", json::object()}}, *plant);
  const DiffDriveModel& model = dynamic_cast<const DiffDrivePlant&>(*plant).model();
  Observation observation;
  observation.pose = Eigen::Vector3d(0.1, -0.2, 0.3);
  observation.velocity = Eigen::Vector2d(0.5, 0.2);
  ReferencePoint r;
  r.pose = Eigen::Vector3d(0.3, 0.1, 0.2);
  r.v = 0.8;
  r.omega = 0.1;
  r.dv = 0.05;
  r.domega = -0.02;
  ControllerOutput out = SizedOutput(*controller);
  controller->Reset(observation, r);
  controller->Compute({observation, r}, out);
  // By hand, k1 = 2, k2 = 4, k3 = 4, Q2 = Q3 = 5; at the first tick ẑ = z so l = 0.
  const Eigen::Vector3d e = TrackingError(observation.pose, r.pose);
  const double v = 0.5, w = 0.2;
  const double v_d = r.v * std::cos(e.z()) + 2 * e.x();
  const double w_d = r.omega + 4 * r.v * e.y() + 4 * std::sin(e.z());
  const double xe_rate = w * e.y() - v + r.v * std::cos(e.z()), ye_rate = -w * e.x() + r.v * std::sin(e.z());
  const double the_rate = r.omega - w;
  const double v_d_rate = r.dv * std::cos(e.z()) - r.v * std::sin(e.z()) * the_rate + 2 * xe_rate;
  const double w_d_rate = r.domega + 4 * (r.dv * e.y() + r.v * ye_rate) + 4 * std::cos(e.z()) * the_rate;
  const Eigen::Vector2d u(v_d_rate + e.x() - 5 * (v - v_d), w_d_rate + std::sin(e.z()) - 5 * (w - w_d));
  EXPECT_NEAR(out.diagnostics[0], v_d, 1e-14);
  EXPECT_NEAR(out.diagnostics[1], w_d, 1e-14);
  EXPECT_NEAR(out.diagnostics[2], v_d_rate, 1e-14);
  EXPECT_NEAR(out.diagnostics[3], w_d_rate, 1e-14);
  // The plant itself confirms τ = B̄⁻¹(M̄ u + C̄ν) gives ν̇ = u.
  EXPECT_NEAR((model.Acceleration(observation.velocity, out.command) - u).norm(), 0.0, 1e-12);
  // ν̇_d really is the derivative of ν_d: a finite difference along the motion agrees.
  const double h = 1e-6;
  Observation moved = observation;
  moved.t = h;
  moved.pose += h * Eigen::Vector3d(v * std::cos(0.3), v * std::sin(0.3), w);
  ReferencePoint r_moved = r;
  r_moved.pose += h * Eigen::Vector3d(r.v * std::cos(0.2), r.v * std::sin(0.2), r.omega);
  r_moved.v += h * r.dv;
  r_moved.omega += h * r.domega;
  auto probe = MakeController({{"type", "two-time-scale"}, {"params", json::object()}}, *plant);
  ControllerOutput later = SizedOutput(*probe);
  probe->Reset(moved, r_moved);
  probe->Compute({moved, r_moved}, later);
  EXPECT_NEAR((later.diagnostics[0] - v_d) / h, v_d_rate, 1e-4);
  EXPECT_NEAR((later.diagnostics[1] - w_d) / h, w_d_rate, 1e-4);
}

TEST(TwoTimeScale, EstimatorConvergesToAConstantDisturbanceAtTheDesignedRate) {
  // Straight line at 0.5 m/s from the right pose at speed, a constant torque disturbance: the
  // discrete estimator gives w_{k+1} = (1 − h/ε) w_k − hΔ, so l reaches −Δ like 1 − (1 − h/ε)^k
  // (99 % after 4.6 ε), and τ̂_d = B̄⁻¹ M̄ l → τ_d.
  const json plant = {{"type", "diffdrive"}, {"params", {{"initial_velocity", {0.5, 0.0}}}}};
  const json line = {{"type", "line"}, {"params", {{"start", {0.0, 0.0}}, {"heading", 0.0}, {"speed", 0.5}}}};
  const json constant = {{"type", "constant"}, {"params", {{"weights", {1.0, 0.4}}, {"value", 1.5}}}};
  const json step = json::array({constant});
  const json controller = {{"type", "two-time-scale"}, {"params", {{"true_disturbance", constant}}}};
  const RecordedRun run = RunClosedLoop(plant, line, controller, step, 1.0, 1e-3, 1000.0);
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  const double fraction_after_5_epsilon = 1 - std::pow(1 - 1e-3 / 0.02, 100);  // t = 0.1 s, 100 ticks
  const std::size_t row = 101;  // t = 0.101: the estimate computed at that tick saw 100 updates
  ASSERT_NEAR(run.Value(row, "t"), 0.101, 1e-12);
  EXPECT_NEAR(run.Value(row, "tau_d_estimate_right") / 1.5, fraction_after_5_epsilon, 0.01);
  EXPECT_NEAR(run.Value(row, "tau_d_estimate_left") / 0.6, fraction_after_5_epsilon, 0.01);
  EXPECT_NEAR(run.Last("tau_d_estimate_right"), 1.5, 1e-6);
  EXPECT_NEAR(run.Last("tau_d_estimate_left"), 0.6, 1e-6);
  EXPECT_DOUBLE_EQ(run.Last("tau_d_true_right"), 1.5);
  EXPECT_LT(std::hypot(run.Last("x_e"), run.Last("y_e")), 1e-3);
}

TEST(TwoTimeScale, WithoutNoiseTheEstimateLagsTheTruthByEpsilonPlusTheFilter) {
  // Paper 000's τ_d = [sin(t/20), 2 sin(t/20)], noise-free: the estimate trails τ_d by about
  // ε (+ T_f with the filter), so its error is at most (ε + T_f) max|τ̇_d| = (ε + T_f) · 0.1 N·m/s
  // on the left wheel (0.05 N·m/s on the right).
  for (const char* name : {"two-time-scale-sine", "two-time-scale-sine-filter"}) {
    SCOPED_TRACE(name);
    json scenario = LoadPreset(name);
    scenario["sensor_noise"]["velocity_std"] = 0.0;
    const RecordedRun run = RunScenario(scenario);
    ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
    const json& params = scenario["controller"]["params"];
    const double lag = params["epsilon"].get<double>() + params["filter_time_constant"].get<double>();
    const ChannelFigures right = DifferenceFigures(run, "tau_d_estimate_right", "tau_d_true_right", 2.0);
    const ChannelFigures left = DifferenceFigures(run, "tau_d_estimate_left", "tau_d_true_left", 2.0);
    std::printf("%s noise-free: estimate error max right %.2e left %.2e N·m (bound %.2e, %.2e)\n", name, right.max,
                left.max, 1.1 * lag * 0.05, 1.1 * lag * 0.1);
    EXPECT_LT(right.max, 1.1 * lag * 0.05);
    EXPECT_LT(left.max, 1.1 * lag * 0.1);
    EXPECT_GT(left.max, 0.5 * lag * 0.1);  // the lag is real: the bound is not loose by orders
  }
}

// Paper 000, Figs. 4-9: P2 (paper 000's platform), x_r = t, y_r = sin(πt/180), τ_d on, 2 mm/s
// (2 mrad/s) velocity-measurement noise, one period of τ_d (126 s). One preset without the
// filter (Fig. 4), one with (Fig. 5).
struct TwoTimeScaleResult {
  RunOutcome outcome;
  ChannelFigures position, position_settled, estimate_right, estimate_left;
};

TwoTimeScaleResult RunTwoTimeScalePreset(const std::string& name) {
  const json scenario = LoadPreset(name);
  // The diagnostic truth is the scenario's own disturbance.
  EXPECT_EQ(scenario["controller"]["params"]["true_disturbance"], scenario["disturbances"][0]);
  const RecordedRun run = RunScenario(scenario);
  EXPECT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  TwoTimeScaleResult r;
  r.outcome = run.outcome;
  const json& position = run.outcome.metrics["errors"]["position_error"];
  r.position = {position["rms"].get<double>(), position["e_max"].get<double>(), position["final"].get<double>()};
  // Largest error once the initial 0.36 m offset is gone.
  r.position_settled.max = run.MaxPositionError(10.0);
  r.estimate_right = DifferenceFigures(run, "tau_d_estimate_right", "tau_d_true_right", 2.0);
  r.estimate_left = DifferenceFigures(run, "tau_d_estimate_left", "tau_d_true_left", 2.0);
  const json& inputs = run.outcome.metrics["inputs"];
  std::printf("%-27s position error RMS %.4f m, e_max %.3f m, final %.2e m, max after 10 s %.2e m; L2(u) %.4f, %.4f; "
              "estimate error RMS %.4f, %.4f N·m (max %.3f, %.3f)\n",
              name.c_str(), r.position.rms, r.position.max, r.position.final, r.position_settled.max,
              inputs["u0"]["chattering_l2"].get<double>(), inputs["u1"]["chattering_l2"].get<double>(),
              r.estimate_right.rms, r.estimate_left.rms, r.estimate_right.max, r.estimate_left.max);
  return r;
}

double Chattering(const RunOutcome& outcome) {
  const json& inputs = outcome.metrics["inputs"];
  return inputs["u0"]["chattering_l2"].get<double>() + inputs["u1"]["chattering_l2"].get<double>();
}

TEST(TwoTimeScale, SinePresetsTrackAndTheFilterLowersChattering) {
  const TwoTimeScaleResult plain = RunTwoTimeScalePreset("two-time-scale-sine");
  const TwoTimeScaleResult filtered = RunTwoTimeScalePreset("two-time-scale-sine-filter");
  for (const TwoTimeScaleResult* r : {&plain, &filtered}) {
    EXPECT_LT(r->position.rms, 0.035);  // the start is 0.36 m off the reference
    EXPECT_LT(r->position.final, 1e-3);
    EXPECT_LT(r->position_settled.max, 2e-3);
  }
  // The filter lowers L²(u) (paper 003's chattering measure, over the whole run). Most of L²(u)
  // is the signal itself (the initial transient and the compensation of τ_d), so the difference
  // is the noise power the filter removes: measured 2.84 against 2.77.
  EXPECT_LT(Chattering(filtered.outcome), Chattering(plain.outcome) - 0.03);
  // The estimate converges to the true τ_d: without the filter its error is the velocity noise
  // amplified by 1/ε, predicted std (r/2)(σ/ε) √(M̄₁₁² + (M̄₂₂/b)²) = 0.166 N·m per wheel; the
  // filter (T_f = 0.05 s at h = 1 ms passes ≈ h/(2 T_f) of white-noise power) brings it to
  // about a tenth, plus its ≤ 7e-3 N·m lag.
  const double predicted = 0.049 * (0.002 / 0.02) * std::hypot(30.1649, 3.0667 / 0.2);
  for (const ChannelFigures* e : {&plain.estimate_right, &plain.estimate_left}) {
    EXPECT_GT(e->rms, 0.8 * predicted);
    EXPECT_LT(e->rms, 1.2 * predicted);
  }
  EXPECT_LT(filtered.estimate_right.rms, 0.02);
  EXPECT_LT(filtered.estimate_left.rms, 0.02);
  EXPECT_LT(filtered.estimate_right.max, 0.06);
  EXPECT_LT(filtered.estimate_left.max, 0.06);
}

TEST(TwoTimeScale, RefusesWhatItCannotRun) {
  const json spec = {{"type", "two-time-scale"}, {"params", json::object()}};
  EXPECT_EQ(testing::Refusal(spec, {{"type", "unicycle"}}),
            "/controller/type: must fit the scenario's plant (two-time-scale drives plants diffdrive; the plant is "
            "\"unicycle\"), got \"two-time-scale\"");
  EXPECT_EQ(testing::Refusal(spec, {{"type", "diffdrive"}, {"params", {{"measure_velocity", false}}}}),
            "/controller/type: must fit the scenario's plant (two-time-scale reads velocity; the plant "
            "\"diffdrive\" measures pose), got \"two-time-scale\"");
  const auto plant = MakePlant({{"type", "diffdrive"}, {"params", json::object()}});
  try {
    MakeController({{"type", "two-time-scale"}, {"params", {{"epsilon", 0.004}, {"period", 0.01}}}}, *plant);
    FAIL();
  } catch (const ValidationError& error) {
    EXPECT_STREQ(error.what(),
                 "/controller/params/epsilon: must be > half the control step (0.005000 s): the discrete estimator "
                 "w ← (1 − h/ε) w − h Δ is unstable otherwise, got 0.004");
  }
  ValidationIssues issues;
  Controllers().ResolveSpec({{"type", "two-time-scale"}, {"params", {{"true_disturbance", {{"type", "wind"}}}}}},
                            "/controller", issues);
  EXPECT_EQ(issues.Message(),
            "/controller/params/true_disturbance/type: must be one of: constant, gaussian, paper000-torque, random-walk, sine, step, "
            "got \"wind\"");
}

}  // namespace
}  // namespace wmrlab

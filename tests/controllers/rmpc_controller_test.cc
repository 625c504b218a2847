#include "controllers/rmpc_controller.h"

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "controllers/controller_catalog.h"
#include "controllers/assembly/simulation_builder.h"
#include "controllers/numerics/tube_mpc_problem.h"
#include "sim/catalog.h"
#include "server/scenarios/presets.h"
#include "sim/simulator.h"
#include "sim/unicycle_plant.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

constexpr double kTube = 0.0542;  // paper 000's Ω_tube: |x_e| + |y_e| < 0.0542
constexpr double kLambda = 0.6636;
const Eigen::Vector3d kRobotStart(0.4, -0.2, -M_PI / 2);

// Paper 000's reference through the production catalog: a unicycle driving v_r = 0.015 m/s,
// ω_r = 0.04 rad/s from [0, 0, π/3].
std::unique_ptr<Reference> PaperReference() {
  ValidationIssues issues;
  const nlohmann::json spec = {{"type", "unicycle"},
                               {"params", {{"initial_pose", {0.0, 0.0, M_PI / 3}}, {"v", 0.015}, {"omega", 0.04}}}};
  const nlohmann::json resolved = References().ResolveSpec(spec, "/reference", issues);
  issues.ThrowIfAny();
  return References().Find("unicycle")->make(resolved["params"]);
}

nlohmann::json ResolveParams(const nlohmann::json& overrides) {
  ValidationIssues issues;
  nlohmann::json params = RmpcController::Schema().Resolve(overrides, "/controller/params", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return params;
}

std::unique_ptr<UnicyclePlant> PaperPlant() {
  UnicycleParams params;
  params.initial_pose = kRobotStart;
  return std::make_unique<UnicyclePlant>(params, nlohmann::json::object());
}

// `controller` reset at paper 000's start and ticked once against the reference's first point.
struct FirstTick {
  Observation observation;
  ReferencePoint reference;
  ControllerOutput out;
};

FirstTick ComputeFirstTick(RmpcController& controller) {
  FirstTick tick;
  tick.observation.pose = kRobotStart;
  tick.reference = PaperReference()->At(0.0);
  controller.Reset(tick.observation, tick.reference);
  tick.out.command = Eigen::VectorXd::Zero(2);
  tick.out.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(controller.diagnostic_channels().size()));
  controller.Compute({tick.observation, tick.reference}, tick.out);
  return tick;
}

struct Recorder final : SampleSink {
  ChannelLayout layout;
  std::vector<std::vector<double>> rows;
  std::vector<std::vector<Eigen::Vector3d>> horizons;
  void OnStart(const ChannelLayout& l) override { layout = l; }
  void OnSample(const Sample& s) override {
    rows.emplace_back(s.values.begin(), s.values.end());
    horizons.emplace_back(s.predicted_poses.begin(), s.predicted_poses.end());
  }
  double Value(std::size_t row, const std::string& name) const {
    const int index = layout.IndexOf(name);
    EXPECT_GE(index, 0) << name;
    return rows.at(row).at(static_cast<std::size_t>(index));
  }
};

struct ClosedLoop {
  Recorder recorder;
  RunOutcome outcome;
};

// The shipped preset presets/rmpc-kinematic.json (paper 000's Figs. 2-3 run: unicycle plant at
// dt = 0.01 s, rmpc every δ = 0.1 s), with controller parameters overridden.
ClosedLoop RunPaperScenario(const nlohmann::json& overrides, double duration) {
  nlohmann::json scenario =
      PresetLibrary(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets").Load("rmpc-kinematic");
  scenario["duration"] = duration;
  for (const auto& [key, value] : overrides.items()) scenario["controller"]["params"][key] = value;
  const std::unique_ptr<Simulation> simulation = BuildSimulation(ParseScenario(scenario));
  ClosedLoop loop;
  SampleSink* sinks[] = {&loop.recorder};
  loop.outcome = simulation->Run(sinks);
  return loop;
}

// The applied command, read from the plant-input channels, lies in the input tube.
void ExpectInputsInTube(const Recorder& r, double a, double b) {
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    const double tube = std::fabs(r.Value(k, "u0")) / a + std::fabs(r.Value(k, "u1")) / b;
    ASSERT_LE(tube, kLambda + 1e-6) << "t = " << r.Value(k, "t");
    ASSERT_NEAR(r.Value(k, "input_tube"), tube, 1e-12);
  }
}

TEST(RmpcController, RegisteredWithItsSchema) {
  const auto* entry = Controllers().Find("rmpc");
  ASSERT_NE(entry, nullptr);
  for (const char* name : {"q", "r", "k1", "k2"}) {
    const ParameterSpec* spec = entry->schema.Find(name);
    ASSERT_NE(spec, nullptr) << name;
    EXPECT_TRUE(spec->tunable) << name;
  }
  for (const char* name : {"horizon", "delta", "a", "b", "lambda_tube", "algorithm", "terminal_constraint"}) {
    const ParameterSpec* spec = entry->schema.Find(name);
    ASSERT_NE(spec, nullptr) << name;
    EXPECT_FALSE(spec->tunable) << name;
  }
  ValidationIssues issues;
  const nlohmann::json params = entry->schema.Resolve(nullptr, "/controller/params", issues);
  EXPECT_TRUE(issues.empty());
  EXPECT_EQ(params["horizon"], 10);
  EXPECT_EQ(params["delta"], 0.1);
  EXPECT_EQ(params["cost_reading"], "paper-eq9");
  EXPECT_EQ(params["lambda_tube"], 0.6636);
  EXPECT_EQ(params["algorithm"], "SLSQP");
  // Issue 17: the fast path is the default; NLopt stays selectable.
  EXPECT_EQ(params["solver"], "gauss-newton-rti");
  EXPECT_EQ(params["qp"], "riccati");

  // Every problem reported at once, each with its pointer.
  entry->schema.Resolve({{"horizon", 0}, {"a", -1}, {"algorithm", "BFGS"}}, "/controller/params", issues);
  ASSERT_EQ(issues.size(), 3u) << issues.Message();
  EXPECT_NE(issues.Message().find("/controller/params/a: must be > 0"), std::string::npos) << issues.Message();
}

TEST(RmpcController, PaperScenarioEntersTheTubeWithInputsInside) {
  const ClosedLoop loop = RunPaperScenario(nlohmann::json::object(), 30.0);
  ASSERT_EQ(loop.outcome.status, RunStatus::kFinished) << loop.outcome.message;
  const Recorder& r = loop.recorder;
  ASSERT_EQ(r.rows.size(), 301u);  // one sample per control tick, t = 0 .. 30 s
  ExpectInputsInTube(r, 2.0, 2.0);

  // Paper 000 (Fig. 2): the error enters Ω_tube (|x_e| + |y_e| < 0.0542) within the first few
  // seconds and stays. We require it from t = 3 s on (the issue's prototype saw ~2 s).
  double entry_time = -1.0;
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    const double tube = std::fabs(r.Value(k, "x_e")) + std::fabs(r.Value(k, "y_e"));
    EXPECT_NEAR(r.Value(k, "tube_measure"), tube, 1e-9);
    if (tube >= kTube) entry_time = -1.0;
    else if (entry_time < 0) entry_time = r.Value(k, "t");
    EXPECT_EQ(r.Value(k, "solver_failed"), 0.0) << "t = " << r.Value(k, "t");
    EXPECT_LE(r.Value(k, "solver_violation"), 1e-6);
    EXPECT_EQ(r.Value(k, "terminal_excess"), 0.0);
    EXPECT_EQ(r.Value(k, "solver_iterations"), 1.0);  // the preset's real-time iteration: one SQP step per tick
  }
  EXPECT_GE(entry_time, 0.0);
  EXPECT_LE(entry_time, 3.0);
  // Forward tracking at the end: errors gone, heading aligned (not θ_e = ±π).
  const std::size_t last = r.rows.size() - 1;
  EXPECT_LT(std::fabs(r.Value(last, "x_e")) + std::fabs(r.Value(last, "y_e")), 1e-3);
  EXPECT_LT(std::fabs(r.Value(last, "theta_e")), 0.01);
  EXPECT_NEAR(r.Value(last, "u0"), 0.015, 1e-3);
  EXPECT_NEAR(r.Value(last, "u1"), 0.04, 1e-3);

  // The predicted horizon: N + 1 world poses from the measured pose, chained by the plan.
  const auto& horizon = r.horizons.at(20);
  ASSERT_EQ(horizon.size(), 11u);
  EXPECT_NEAR(horizon[0].x(), r.Value(20, "x"), 1e-12);
  EXPECT_NEAR(horizon[0].y(), r.Value(20, "y"), 1e-12);
  EXPECT_NEAR(horizon[1].x(), r.Value(21, "x"), 1e-9);  // the first step is the one applied
  EXPECT_NEAR(horizon[1].y(), r.Value(21, "y"), 1e-9);
  EXPECT_NEAR(horizon[1].z(), r.Value(21, "theta"), 1e-9);
  // Near convergence the predicted end pose is where the reference will be one horizon later.
  const auto& late = r.horizons.at(200);
  const Eigen::Vector3d reference_later = PaperReference()->At(20.0 + 1.0).pose;
  EXPECT_LT((late.back().head<2>() - reference_later.head<2>()).norm(), 1e-3);
}

TEST(RmpcController, InfeasibleTerminalSetFallsBackToTheProjectedKanayamaLaw) {
  // a = 0.5: the terminal set 1.2(|x_e| + |y_e|) ≤ 0.33 cannot be reached from paper 000's start
  // within T = 1 s at |v| ≤ 0.33 m/s, so the first solves must fail and fall back.
  auto plant = PaperPlant();
  const ControllerContext context{*plant, 0.01, 1};
  RmpcController controller(ResolveParams({{"a", 0.5}}), context);
  const auto [observation, reference, out] = ComputeFirstTick(controller);
  EXPECT_TRUE(out.solver.present);
  EXPECT_TRUE(out.solver.failed);
  EXPECT_TRUE(out.solver.used_fallback);
  EXPECT_GT(out.solver.violation, 0.1);  // the fallback plan's terminal excess, reported
  EXPECT_GT(out.diagnostics[3], 0.1);
  const Eigen::Vector3d e0 = TrackingError(kRobotStart, reference.pose);
  const Eigen::Vector2d kanayama = KanayamaLaw(e0, 0.015, 0.04, {1.2, 1.2, 1.2});
  const double tube = std::fabs(kanayama.x()) / 0.5 + std::fabs(kanayama.y()) / 2.0;
  ASSERT_GT(tube, kLambda);  // so the fallback really had to be projected
  EXPECT_NEAR(out.command[0], kanayama.x() * kLambda / tube, 1e-12);
  EXPECT_NEAR(out.command[1], kanayama.y() * kLambda / tube, 1e-12);

  // Closed loop: the fallback carries the robot until the terminal set becomes reachable; the
  // input tube holds throughout, and the run ends tracking.
  const ClosedLoop loop = RunPaperScenario({{"a", 0.5}}, 30.0);
  ASSERT_EQ(loop.outcome.status, RunStatus::kFinished);
  const Recorder& r = loop.recorder;
  ExpectInputsInTube(r, 0.5, 2.0);
  EXPECT_EQ(r.Value(0, "solver_failed"), 1.0);
  int failures = 0;
  double last_failure = 0;
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    if (r.Value(k, "solver_failed") > 0) {
      ++failures;
      last_failure = r.Value(k, "t");
    }
  }
  EXPECT_GE(failures, 3);
  EXPECT_LT(last_failure, 5.0);
  EXPECT_EQ(loop.outcome.metrics["solver"]["failures"], failures);
  const std::size_t last = r.rows.size() - 1;
  EXPECT_LT(std::fabs(r.Value(last, "x_e")) + std::fabs(r.Value(last, "y_e")), kTube);
}

TEST(RmpcController, OneEvaluationPerSolveStillGivesAdmissibleInputs) {
  const ClosedLoop loop = RunPaperScenario({{"solver", "nlopt"}, {"max_iterations", 1}}, 10.0);
  ASSERT_EQ(loop.outcome.status, RunStatus::kFinished);
  const Recorder& r = loop.recorder;
  ExpectInputsInTube(r, 2.0, 2.0);
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    EXPECT_EQ(r.Value(k, "solver_iterations"), 1.0);
    EXPECT_EQ(r.Value(k, "solver_status"), static_cast<double>(nlopt::MAXEVAL_REACHED));
  }
}

TEST(RmpcController, NonFiniteMeasurementIsAStatusNotACrash) {
  auto plant = PaperPlant();
  const ControllerContext context{*plant, 0.01, 1};
  RmpcController controller(ResolveParams(nlohmann::json::object()), context);
  Observation observation;
  observation.pose = Eigen::Vector3d(std::nan(""), 0.0, 0.0);
  const ReferencePoint reference = PaperReference()->At(0.0);
  controller.Reset(observation, reference);
  ControllerOutput out;
  out.command = Eigen::VectorXd::Zero(2);
  out.diagnostics = Eigen::VectorXd::Zero(4);
  controller.Compute({observation, reference}, out);
  EXPECT_TRUE(out.solver.failed);
  EXPECT_TRUE(out.solver.used_fallback);
  EXPECT_FALSE(out.failed);
  EXPECT_TRUE(out.command.allFinite());
}

TEST(RmpcController, OtherNloptAlgorithmsKeepTheConstraints) {
  for (const char* algorithm : {"MMA", "CCSAQ", "COBYLA"}) {
    SCOPED_TRACE(algorithm);
    const ClosedLoop loop =
        RunPaperScenario({{"solver", "nlopt"}, {"algorithm", algorithm}, {"max_iterations", 300}}, 3.0);
    ASSERT_EQ(loop.outcome.status, RunStatus::kFinished);
    ExpectInputsInTube(loop.recorder, 2.0, 2.0);
    const std::size_t last = loop.recorder.rows.size() - 1;
    // Moving towards the reference: the position error has at least halved from 0.45 m.
    EXPECT_LT(std::hypot(loop.recorder.Value(last, "x_e"), loop.recorder.Value(last, "y_e")), 0.22);
  }
}

// The preset's default is the real-time iteration (the test above); SLSQP to convergence, still
// selectable, tracks alike.
TEST(RmpcController, SlsqpTracksLikeTheDefaultRealTimeIteration) {
  const ClosedLoop loop = RunPaperScenario({{"solver", "nlopt"}}, 30.0);
  ASSERT_EQ(loop.outcome.status, RunStatus::kFinished);
  const Recorder& r = loop.recorder;
  ExpectInputsInTube(r, 2.0, 2.0);
  double entry_time = -1.0;
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    const double tube = std::fabs(r.Value(k, "x_e")) + std::fabs(r.Value(k, "y_e"));
    if (tube >= kTube) entry_time = -1.0;
    else if (entry_time < 0) entry_time = r.Value(k, "t");
    EXPECT_EQ(r.Value(k, "solver_failed"), 0.0) << "t = " << r.Value(k, "t");
  }
  EXPECT_GE(entry_time, 0.0);
  EXPECT_LE(entry_time, 3.0);
  const std::size_t last = r.rows.size() - 1;
  EXPECT_LT(std::fabs(r.Value(last, "x_e")) + std::fabs(r.Value(last, "y_e")), 1e-3);
  EXPECT_LT(std::fabs(r.Value(last, "theta_e")), 0.01);
}

// Runs SLSQP (to convergence) and the Gauss-Newton iteration (200 steps) side by side from the
// paper's start, cold-started, for `ticks` MPC periods, the robot driven by SLSQP's command, and
// hands every tick's two outputs to `check(k, slsqp, gauss_newton)`.
template <typename Check>
void CompareConvergedSolvers(const nlohmann::json& common, int ticks, Check&& check) {
  auto plant = PaperPlant();
  const ControllerContext context{*plant, 0.01, 1};
  nlohmann::json nlopt_params = common, gauss_newton_params = common;
  nlopt_params["warm_start"] = gauss_newton_params["warm_start"] = false;
  nlopt_params["tolerance"] = gauss_newton_params["tolerance"] = 1e-10;
  nlopt_params["max_iterations"] = 2000;
  nlopt_params["solver"] = "nlopt";
  gauss_newton_params["solver"] = "gauss-newton-rti";
  gauss_newton_params["rti_iterations"] = 200;
  RmpcController nlopt_controller(ResolveParams(nlopt_params), context);
  RmpcController gauss_newton(ResolveParams(gauss_newton_params), context);
  const std::unique_ptr<Reference> reference = PaperReference();
  Observation observation;
  observation.pose = kRobotStart;
  nlopt_controller.Reset(observation, reference->At(0.0));
  gauss_newton.Reset(observation, reference->At(0.0));
  ControllerOutput a, b;
  a.command = b.command = Eigen::VectorXd::Zero(2);
  a.diagnostics = b.diagnostics = Eigen::VectorXd::Zero(4);
  for (int k = 0; k <= ticks; ++k) {
    const ReferencePoint point = reference->At(0.1 * k);
    nlopt_controller.Compute({observation, point}, a);
    gauss_newton.Compute({observation, point}, b);
    check(k, a, b);
    observation.pose = UnicycleArcStep(observation.pose, Eigen::Vector2d(a.command[0], a.command[1]), 0.1);
  }
}

// The Gauss-Newton SQP iterated to convergence and NLopt's SLSQP solved tightly, both from the
// Kanayama rollout, reach the same optimum of the horizon problem at states along the run.
// paper-eq9 barely penalises ω once the errors are small (curvature ~ r2 v_r² δ ≈ 5e-6), so
// there SLSQP stops on its cost tolerance a little above the optimum: we require the
// Gauss-Newton cost to be no worse and within 0.1 % of SLSQP's everywhere, and the commands to
// agree while the problem is well conditioned (first 3 s, errors large).
TEST(RmpcController, ConvergedGaussNewtonAgreesWithNlopt) {
  int compared = 0;
  CompareConvergedSolvers(nlohmann::json::object(), 60, [&](int k, const ControllerOutput& a, const ControllerOutput& b) {
    if (k % 5 != 0) return;
    SCOPED_TRACE("t = " + std::to_string(0.1 * k));
    ASSERT_FALSE(a.solver.failed);
    ASSERT_FALSE(b.solver.failed);
    EXPECT_EQ(b.solver.status, static_cast<int>(GaussNewtonStatus::kConverged));
    EXPECT_LE(b.solver.cost, a.solver.cost * (1.0 + 1e-9));
    EXPECT_GE(b.solver.cost, a.solver.cost * (1.0 - 1e-3));
    if (k <= 30) {
      EXPECT_NEAR(a.command[0], b.command[0], 2e-3);
      EXPECT_NEAR(a.command[1], b.command[1], 2e-3);
    }
    ++compared;
  });
  EXPECT_EQ(compared, 13);
}

// In the "tracking" reading every input is penalised, the optimum is sharp and the two solvers
// must agree on the commands themselves.
TEST(RmpcController, ConvergedGaussNewtonAgreesWithNloptOnTheTrackingReading) {
  int compared = 0;
  CompareConvergedSolvers({{"cost_reading", "tracking"}}, 100,
                          [&](int k, const ControllerOutput& a, const ControllerOutput& b) {
                            if (k % 10 != 0) return;
                            SCOPED_TRACE("t = " + std::to_string(0.1 * k));
                            ASSERT_FALSE(a.solver.failed);
                            ASSERT_FALSE(b.solver.failed);
                            EXPECT_EQ(b.solver.status, static_cast<int>(GaussNewtonStatus::kConverged));
                            EXPECT_NEAR(a.solver.cost, b.solver.cost, 1e-8 * a.solver.cost);
                            EXPECT_NEAR(a.command[0], b.command[0], 1e-4);
                            EXPECT_NEAR(a.command[1], b.command[1], 1e-4);
                            ++compared;
                          });
  EXPECT_EQ(compared, 11);
}

// The findings written into presets/rmpc-kinematic.json's description, kept true by test.
TEST(RmpcController, PresetDescriptionFindingsHold) {
  {
    SCOPED_TRACE("tracking reading stalls at a lateral offset");
    const ClosedLoop loop = RunPaperScenario({{"cost_reading", "tracking"}}, 30.0);
    const Recorder& r = loop.recorder;
    for (std::size_t k = 0; k < r.rows.size(); ++k)
      ASSERT_GE(std::fabs(r.Value(k, "x_e")) + std::fabs(r.Value(k, "y_e")), kTube) << "t = " << r.Value(k, "t");
    const std::size_t last = r.rows.size() - 1;
    EXPECT_GT(r.Value(last, "y_e"), 0.15);
    EXPECT_LT(r.Value(last, "y_e"), 0.25);
    EXPECT_LT(std::fabs(r.Value(last, "theta_e")), 0.05);
  }
  {
    SCOPED_TRACE("without the terminal heading weight the real-time iteration settles driving backwards");
    const ClosedLoop loop =
        RunPaperScenario({{"terminal_heading_weight", 0.0}, {"solver", "gauss-newton-rti"}}, 30.0);
    const Recorder& r = loop.recorder;
    const std::size_t last = r.rows.size() - 1;
    EXPECT_GT(std::fabs(r.Value(last, "theta_e")), 3.1);
    EXPECT_NEAR(r.Value(last, "u0"), -0.015, 1e-3);
    EXPECT_LT(std::fabs(r.Value(last, "x_e")) + std::fabs(r.Value(last, "y_e")), kTube);
  }
  {
    SCOPED_TRACE("a = 0.5: the first 8 SLSQP solves cannot reach the terminal set");
    const ClosedLoop loop = RunPaperScenario({{"solver", "nlopt"}, {"a", 0.5}}, 5.0);
    const Recorder& r = loop.recorder;
    for (std::size_t k = 0; k < r.rows.size(); ++k)
      EXPECT_EQ(r.Value(k, "solver_failed"), k < 8 ? 1.0 : 0.0) << "t = " << r.Value(k, "t");
  }
}

TEST(RmpcController, ResetRestoresTheWarmStart) {
  auto plant = PaperPlant();
  const ControllerContext context{*plant, 0.01, 1};
  RmpcController controller(ResolveParams(nlohmann::json::object()), context);
  const std::unique_ptr<Reference> reference_owner = PaperReference();
  const Reference& reference = *reference_owner;
  auto run = [&] {
    // A short open-loop-measured sequence: the robot is moved by the controller's own commands.
    Observation observation;
    observation.pose = kRobotStart;
    controller.Reset(observation, reference.At(0.0));
    ControllerOutput out;
    out.command = Eigen::VectorXd::Zero(2);
    out.diagnostics = Eigen::VectorXd::Zero(4);
    std::vector<double> trace;
    for (int k = 0; k < 30; ++k) {
      const ReferencePoint point = reference.At(0.1 * k);
      controller.Compute({observation, point}, out);
      trace.push_back(out.command[0]);
      trace.push_back(out.command[1]);
      trace.push_back(out.solver.iterations);
      trace.push_back(out.solver.cost);
      observation.pose = UnicycleArcStep(observation.pose, Eigen::Vector2d(out.command[0], out.command[1]), 0.1);
    }
    return trace;
  };
  const std::vector<double> first = run();
  const std::vector<double> second = run();
  EXPECT_EQ(first, second);

  // And the whole simulated run is reproducible, except for the measured solve times.
  const ClosedLoop a = RunPaperScenario(nlohmann::json::object(), 5.0);
  const ClosedLoop b = RunPaperScenario(nlohmann::json::object(), 5.0);
  ASSERT_EQ(a.recorder.rows.size(), b.recorder.rows.size());
  const int solve_us = a.recorder.layout.IndexOf("solve_us");
  for (std::size_t k = 0; k < a.recorder.rows.size(); ++k) {
    std::vector<double> row_a = a.recorder.rows[k], row_b = b.recorder.rows[k];
    row_a[static_cast<std::size_t>(solve_us)] = row_b[static_cast<std::size_t>(solve_us)] = 0;
    EXPECT_EQ(row_a, row_b) << "row " << k;
  }
}

TEST(RmpcController, LiveTuningValidatesAndTakesEffect) {
  auto plant = PaperPlant();
  const ControllerContext context{*plant, 0.01, 1};
  RmpcController controller(ResolveParams(nlohmann::json::object()), context);
  EXPECT_TRUE(controller.ValidateChanges({{"k1", 2.0}, {"q", {1.0, 1.0}}}, "/params").empty());
  const ValidationIssues rejected = controller.ValidateChanges({{"horizon", 5}, {"k2", -1.0}}, "/params");
  ASSERT_EQ(rejected.size(), 2u);
  EXPECT_NE(rejected.Message().find("/params/horizon: cannot be changed while the run goes"), std::string::npos)
      << rejected.Message();
  EXPECT_NE(rejected.Message().find("/params/k2: must be > 0"), std::string::npos) << rejected.Message();

  auto [observation, reference, out] = ComputeFirstTick(controller);
  const double measure_before = out.diagnostics[2];
  // Doubling k1 and k2 doubles the terminal measure of the same plan; the plan changes too, so
  // compare the measure of the applied plan with its own definition instead.
  controller.ApplyChanges({{"k1", 2.4}, {"k2", 2.4}});
  EXPECT_EQ(controller.parameters()["k1"], 2.4);
  controller.Reset(observation, reference);
  controller.Compute({observation, reference}, out);
  TubeMpcSettings settings;
  settings.k1 = settings.k2 = 2.4;
  TubeMpcProblem problem(settings);
  problem.SetMeasuredError(TrackingError(kRobotStart, reference.pose), 0.015, 0.04);
  EXPECT_NEAR(out.diagnostics[2], problem.TerminalMeasure(controller.last_plan().data()), 1e-12);
  EXPECT_NE(out.diagnostics[2], measure_before);
}

}  // namespace
}  // namespace wmrlab

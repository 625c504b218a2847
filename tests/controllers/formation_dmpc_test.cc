#include "controllers/formation_dmpc_controller.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "controllers/assembly/simulation_builder.h"
#include "controllers/numerics/tube_mpc_problem.h"
#include "sim/integrator.h"
#include "tests/controllers/closed_loop_run.h"
#include "tests/controllers/scenario_run.h"

namespace wmrlab {
namespace {

using testing::LoadPreset;
using testing::RecordedRun;
using testing::RunScenario;

// A leader and one follower (both unicycles) driven with constant inputs, integrated by the
// group plant itself.
struct TwoRobotGroup {
  std::unique_ptr<Plant> plant;
  const GroupPlant* group = nullptr;
  Eigen::VectorXd x;
  Eigen::VectorXd u;

  TwoRobotGroup(const Eigen::Vector3d& leader, const Eigen::Vector3d& follower, double L, double psi,
                const Eigen::Vector4d& inputs) {
    plant = testing::MakePlant(
        {{"type", "group"},
         {"params",
          {{"robots",
            {{{"plant", {{"type", "unicycle"}, {"params", {{"initial_pose", {leader.x(), leader.y(), leader.z()}}}}}}},
             {{"plant",
               {{"type", "unicycle"}, {"params", {{"initial_pose", {follower.x(), follower.y(), follower.z()}}}}}},
              {"leader", 0},
              {"distance", L},
              {"bearing", psi}}}}}}});
    group = dynamic_cast<const GroupPlant*>(plant.get());
    x = plant->InitialState();
    u = inputs;
  }

  void Advance(double duration, double dt) { Advance(x, u, duration, dt); }
  void Advance(Eigen::VectorXd& state, const Eigen::VectorXd& inputs, double duration, double dt) const {
    Rk4Workspace work;
    work.Resize(state.size());
    PlantDisturbance none;
    auto f = [&](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) { group->Derivative(t, s, inputs, none, dx); };
    const auto steps = static_cast<int>(std::llround(duration / dt));
    for (int k = 0; k < steps; ++k) Rk4Step(f, k * dt, dt, state, work);
  }

  // The follower's error of eq. 3: [x_e, y_e] = R(θ_j)ᵀ(slot − p_j) − [d, 0], θ_e = θ_i − θ_j
  // (unwrapped), optionally against the slot's direction of motion θ_i + β.
  Eigen::Vector3d Error(double look_ahead, double beta = 0.0) const { return Error(x, look_ahead, beta); }
  Eigen::Vector3d Error(const Eigen::VectorXd& state, double look_ahead, double beta = 0.0) const {
    const Eigen::Vector3d leader = group->RobotPose(state, 0), follower = group->RobotPose(state, 1);
    Eigen::Vector3d slot = FormationSlot(leader, group->link(1));
    slot.z() += beta;
    Eigen::Vector3d e = TrackingError(follower, slot);
    e.x() -= look_ahead;
    e.z() = slot.z() - follower.z();
    return e;
  }
};

// The derived model (controllers/formation_dmpc_controller.h).
Eigen::Vector3d ErrorRate(const Eigen::Vector3d& e, const Eigen::Vector4d& u, double L, double psi, double d) {
  const double v_i = u[0], w_i = u[1], v_j = u[2], w_j = u[3];
  return {w_j * e.y() - v_j + v_i * std::cos(e.z()) - L * w_i * std::sin(psi + e.z()),
          -w_j * e.x() - d * w_j + v_i * std::sin(e.z()) + L * w_i * std::cos(psi + e.z()), w_i - w_j};
}

TEST(FormationErrorModel, MatchesFiniteDifferencesOfTheSimulatedGroup) {
  const Eigen::Vector4d inputs(0.3, 0.4, 0.5, -0.2);  // leader turns, follower turns the other way
  for (double psi : {3 * M_PI / 2, 2.4}) {
    for (double d : {0.0, 0.2}) {
      TwoRobotGroup run({0.1, 0.2, 0.3}, {0.9, -0.8, 1.2}, 0.5, psi, inputs);
      const double h = 1e-3;
      for (int sample = 0; sample < 4; ++sample) {
        run.Advance(0.5, 1e-4);
        // Central difference from the simulation: integrate back by h and forward by h (the
        // unicycle is time-reversible: driving −u for h undoes h of u).
        Eigen::VectorXd before = run.x, after = run.x;
        run.Advance(before, -run.u, h, 1e-5);
        run.Advance(after, run.u, h, 1e-5);
        const Eigen::Vector3d fd = (run.Error(after, d) - run.Error(before, d)) / (2 * h);
        const Eigen::Vector3d model = ErrorRate(run.Error(d), inputs, 0.5, psi, d);
        EXPECT_LT((fd - model).cwiseAbs().maxCoeff(), 1e-6) << "psi " << psi << " d " << d << "\n"
                                                            << fd.transpose() << "\n" << model.transpose();
      }
    }
  }
}

TEST(FormationErrorModel, DiscreteMapIsTheExactFlowOverOneInterval) {
  const Eigen::Vector4d inputs(0.3, 0.4, 0.5, -0.2);
  const double L = 0.5, psi = 2.4, delta = 0.1;
  const ReferenceMotion slot_motion{inputs[0] - L * inputs[1] * std::sin(psi), L * inputs[1] * std::cos(psi), inputs[1]};
  const double beta = std::atan2(slot_motion.lateral, slot_motion.v);
  const ReferenceMotion path_motion{std::hypot(slot_motion.v, slot_motion.lateral), 0.0, inputs[1]};
  for (double d : {0.0, 0.2}) {
    TwoRobotGroup run({0.1, 0.2, 0.3}, {0.9, -0.8, 1.2}, L, psi, inputs);
    const Eigen::Vector3d e0 = run.Error(d), e0_path = run.Error(d, beta);
    run.Advance(delta, 1e-4);
    const Eigen::Vector3d predicted = ErrorTransition(e0, inputs.tail<2>(), slot_motion, d, delta);
    EXPECT_LT((predicted - run.Error(d)).cwiseAbs().maxCoeff(), 1e-10) << "d " << d;
    // The same motion seen from the slot's direction of travel (slot_heading "path").
    const Eigen::Vector3d predicted_path = ErrorTransition(e0_path, inputs.tail<2>(), path_motion, d, delta);
    EXPECT_LT((predicted_path - run.Error(d, beta)).cwiseAbs().maxCoeff(), 1e-10) << "d " << d;
  }
}

TEST(FormationErrorModel, JacobiansWithSidewaysMotionAndLookAheadMatchFiniteDifferences) {
  const ReferenceMotion motion{0.2, -0.07, 0.3};
  const double d = 0.15, delta = 0.1, h = 1e-6;
  const Eigen::Vector3d e(0.3, -0.2, 0.7);
  const Eigen::Vector2d u(0.4, -0.5);
  Eigen::Matrix3d A;
  Eigen::Matrix<double, 3, 2> B;
  ErrorTransition(e, u, motion, d, delta, &A, &B);
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d ep = e, em = e;
    ep[j] += h;
    em[j] -= h;
    const Eigen::Vector3d fd = (ErrorTransition(ep, u, motion, d, delta) - ErrorTransition(em, u, motion, d, delta)) / (2 * h);
    EXPECT_LT((fd - A.col(j)).cwiseAbs().maxCoeff(), 1e-8) << "A column " << j;
  }
  for (int j = 0; j < 2; ++j) {
    Eigen::Vector2d up = u, um = u;
    up[j] += h;
    um[j] -= h;
    const Eigen::Vector3d fd = (ErrorTransition(e, up, motion, d, delta) - ErrorTransition(e, um, motion, d, delta)) / (2 * h);
    EXPECT_LT((fd - B.col(j)).cwiseAbs().maxCoeff(), 1e-8) << "B column " << j;
  }
}

TEST(FormationErrorModel, HeadingTermOfTheTerminalSetHasExactDerivatives) {
  // Paper 001's problem: tracking cost, 8-face terminal set with k3, sideways reference motion.
  ValidationIssues issues;
  const nlohmann::json p = FormationDmpcController::RobotProblemParameters(
      FormationDmpcController::Schema().Resolve({{"look_ahead", 0.1}}, "", issues));
  ASSERT_TRUE(issues.empty()) << issues.Message();
  TubeMpcSettings s;
  s.cost_reading = TubeMpcCostReading::kTracking;
  s.q_x = s.q_y = s.q_heading = 0.02;
  s.r_1 = s.r_2 = 0.01;
  s.lambda_tube = p.at("lambda_tube").get<double>();
  s.k1 = 1.2;
  s.k2 = 0.8;
  s.k3_terminal = p.at("terminal_heading_gain").get<double>();
  s.terminal_bound = p.at("terminal_bound").get<double>();
  s.look_ahead = p.at("look_ahead").get<double>();
  s.terminal_heading_weight = p.at("terminal_heading_weight").get<double>();
  EXPECT_NEAR(s.terminal_bound, 2.0 * (1 - 0.12), 1e-15);
  EXPECT_NEAR(s.terminal_heading_weight, 0.1 * 1.2 / (2 * 0.8), 1e-15);
  TubeMpcProblem problem(s);
  ASSERT_EQ(problem.constraint_count(), 4 * 10 + 8);
  problem.SetMeasuredError({0.4, -0.3, 0.5}, ReferenceMotion{0.15, 0.04, 0.1});
  std::mt19937 random(3);
  std::uniform_real_distribution<double> uniform(-0.4, 0.4);
  const int n = problem.variable_count(), m = problem.constraint_count();
  std::vector<double> z(static_cast<std::size_t>(n));
  for (auto& value : z) value = uniform(random);
  std::vector<double> values(static_cast<std::size_t>(m)), jacobian(static_cast<std::size_t>(m * n)),
      gradient(static_cast<std::size_t>(n));
  problem.Constraints(z.data(), values.data(), jacobian.data());
  problem.Objective(z.data(), gradient.data());
  // The 8 faces' largest value is the terminal measure minus the bound.
  double largest_face = -1e300;
  for (int f = 40; f < 48; ++f) largest_face = std::max(largest_face, values[static_cast<std::size_t>(f)]);
  EXPECT_NEAR(largest_face, problem.TerminalMeasure(z.data()) - s.terminal_bound, 1e-12);
  const double h = 1e-6;
  for (int j = 0; j < n; ++j) {
    std::vector<double> zp = z, zm = z;
    zp[static_cast<std::size_t>(j)] += h;
    zm[static_cast<std::size_t>(j)] -= h;
    std::vector<double> vp(static_cast<std::size_t>(m)), vm(static_cast<std::size_t>(m));
    problem.Constraints(zp.data(), vp.data(), nullptr);
    problem.Constraints(zm.data(), vm.data(), nullptr);
    for (int i = 40; i < m; ++i)
      EXPECT_NEAR((vp[static_cast<std::size_t>(i)] - vm[static_cast<std::size_t>(i)]) / (2 * h),
                  jacobian[static_cast<std::size_t>(i * n + j)], 1e-7);
    const double fd = (problem.Objective(zp.data(), nullptr) - problem.Objective(zm.data(), nullptr)) / (2 * h);
    EXPECT_NEAR(fd, gradient[static_cast<std::size_t>(j)], 1e-7);
  }
}

// "<stem><k>" (GCC 12's -Wrestrict misfires on "literal" + std::to_string(k)).
std::string Numbered(std::string stem, int k) {
  stem += std::to_string(k);
  return stem;
}

// Largest |v|/a + |ω|/b over every robot and every recorded tick (a = b = 2).
double LargestInputSet(const RecordedRun& run, int robots) {
  double largest = 0.0;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    for (int k = 0; k < robots; ++k) {
      const std::string prefix = k == 0 ? std::string() : Numbered("r", k) + "_";
      const double set = std::fabs(run.Value(i, prefix + "u0")) / 2 + std::fabs(run.Value(i, prefix + "u1")) / 2;
      largest = std::max(largest, set);
      EXPECT_NEAR(run.Value(i, Numbered("input_set_r", k)), set, 1e-12);
    }
  }
  return largest;
}

// Latest recorded time at which `channel` was above `band` (0 if never).
double LastTimeAbove(const RecordedRun& run, const std::string& channel, double band) {
  double last = 0.0;
  for (std::size_t i = 0; i < run.rows.size(); ++i)
    if (run.Value(i, channel) > band) last = run.Value(i, "t");
  return last;
}

TEST(FormationDmpc, FormationLineFollowerReachesItsSlot) {
  const RecordedRun run = RunScenario(LoadPreset("formation-line"));
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  // Starts 1.118 m from its slot; measured: inside 5 cm from 2.0 s, inside 1 cm from 4.0 s.
  EXPECT_NEAR(run.Value(0, "formation_error_r1"), std::sqrt(1.25), 1e-12);
  EXPECT_LE(LastTimeAbove(run, "formation_error_r1", 0.05), 2.5);
  EXPECT_LE(LastTimeAbove(run, "formation_error_r1", 0.01), 4.5);
  EXPECT_LT(run.Last("formation_error_r1"), 1e-3);
  // The leader starts on its reference and stays there.
  EXPECT_LT(run.MaxPositionError(), 1e-9);
  EXPECT_LE(LargestInputSet(run, 2), 1.0 + 1e-6);
  const auto& metrics = run.outcome.metrics;
  EXPECT_EQ(metrics["solver"]["failures"], 0);
  EXPECT_LT(metrics["outputs"]["formation_error_r1"]["final"].get<double>(), 1e-3);
  EXPECT_NEAR(metrics["outputs"]["formation_error_r1"]["max"].get<double>(), std::sqrt(1.25), 1e-12);
}

TEST(FormationDmpc, FormationFiveKeepsItsDistanceAndItsSlots) {
  const RecordedRun run = RunScenario(LoadPreset("formation-five"));
  ASSERT_EQ(run.outcome.status, RunStatus::kFinished) << run.outcome.message;
  double closest = 1e300;
  for (std::size_t i = 0; i < run.rows.size(); ++i) closest = std::min(closest, run.Value(i, "min_distance"));
  EXPECT_GE(closest, 0.35);  // measured 0.369 m
  EXPECT_GE(run.outcome.metrics["outputs"]["min_distance"]["min"].get<double>(), 0.35);
  for (int k = 1; k <= 4; ++k) {
    const std::string channel = Numbered("formation_error_r", k);
    // After the first 5 s every follower stays within 15 cm of its slot through the figure
    // eight's tight lobes (measured 0.135 m); it ends within 2 cm.
    EXPECT_LT(run.MaxAbs(channel, 5.0), 0.15) << channel;
    EXPECT_LT(run.Last(channel), 0.02) << channel;
  }
  EXPECT_LE(LargestInputSet(run, 5), 1.0 + 1e-6);
  EXPECT_EQ(run.outcome.metrics["solver"]["failures"], 0);
}

TEST(FormationDmpc, PaperHeadingReadingLosesTheFormationInTurns) {
  // slot_heading "leader" (θ_e = θ_i − θ_j as printed) cannot be zero while the slot moves
  // sideways: the finding in formation-five's description.
  nlohmann::json scenario = LoadPreset("formation-five");
  scenario["controller"]["params"]["slot_heading"] = "leader";
  scenario["duration"] = 20.0;
  const RecordedRun run = RunScenario(scenario);
  double worst = 0.0;
  for (int k = 1; k <= 4; ++k) worst = std::max(worst, run.MaxAbs(Numbered("formation_error_r", k), 5.0));
  EXPECT_GT(worst, 0.3);
}

// Runs `preset` for `duration` s with the solves in sequence (threads 0) and on `threads`
// workers, and expects every recorded value but the solve times (wall clock) to be the same bit
// for bit; `compared` counts the values compared.
void ExpectParallelEqualsSequential(const std::string& preset, double duration, int threads, std::size_t& compared,
                                    const nlohmann::json& controller_params = nlohmann::json::object()) {
  nlohmann::json scenario = LoadPreset(preset);
  scenario["duration"] = duration;
  scenario["controller"]["params"].update(controller_params);
  scenario["controller"]["params"]["threads"] = 0;
  const RecordedRun sequential = RunScenario(scenario);
  scenario["controller"]["params"]["threads"] = threads;
  const RecordedRun parallel = RunScenario(scenario);
  ASSERT_EQ(sequential.layout.names, parallel.layout.names);
  ASSERT_EQ(sequential.rows.size(), parallel.rows.size());
  compared = 0;
  for (std::size_t c = 0; c < sequential.layout.names.size(); ++c) {
    const std::string& name = sequential.layout.names[c];
    if (name.rfind("solve_us", 0) == 0) continue;  // wall-clock times
    for (std::size_t i = 0; i < sequential.rows.size(); ++i) {
      ASSERT_EQ(sequential.rows[i][c], parallel.rows[i][c]) << name << " at row " << i;
      ++compared;
    }
  }
}

TEST(FormationDmpc, ParallelSolveEqualsSequentialBitForBit) {
  std::size_t compared = 0;
  ExpectParallelEqualsSequential("formation-five", 20.0, 3, compared);
  EXPECT_GT(compared, 10000u);
}

TEST(FormationDmpc, ParallelNloptSolvesEqualSequentialOnes) {
  // formation-line with NLopt's SLSQP: one optimiser per robot, used from worker threads.
  std::size_t compared = 0;
  ExpectParallelEqualsSequential("formation-line", 5.0, 1, compared, {{"solver", "nlopt"}});
  EXPECT_GT(compared, 0u);
}

TEST(FormationDmpc, TwentyRobotsGiveTheSameRunForAnyThreadCount) {
  // formation-v20 (bench_formation's largest group): threads 1, 2 and 7 against 0, bit for bit.
  for (int threads : {1, 2, 7}) {
    std::size_t compared = 0;
    ExpectParallelEqualsSequential("formation-v20", 3.0, threads, compared);
    EXPECT_GT(compared, 6000u) << "threads " << threads;  // 31 rows of about 214 channels
  }
}

TEST(FormationDmpc, TunesItsWeightsOnEveryRobot) {
  const nlohmann::json preset = LoadPreset("formation-line");
  auto plant = testing::MakePlant(preset["plant"]);
  auto controller = testing::MakeController(preset["controller"], *plant, 0.01);
  EXPECT_FALSE(controller->ValidateChanges({{"a", 1.0}}, "/params").empty());  // not tunable
  EXPECT_FALSE(controller->ValidateChanges({{"q", {-1.0, 0.1}}}, "/params").empty());
  ASSERT_TRUE(controller->ValidateChanges({{"q", {0.5, 0.3}}, {"p", {0.2, 0.1}}}, "/params").empty());
  controller->ApplyChanges({{"q", {0.5, 0.3}}, {"p", {0.2, 0.1}}});
  EXPECT_EQ(controller->parameters()["q"], nlohmann::json({0.5, 0.3}));
  // Each robot's problem now weighs [x_e, y_e, θ_e] by diag(0.5, 0.3, 0.3): run a tick and
  // compare with a controller built with those weights from the start.
  nlohmann::json tuned_spec = preset["controller"];
  tuned_spec["params"]["q"] = {0.5, 0.3};
  tuned_spec["params"]["p"] = {0.2, 0.1};
  auto tuned = testing::MakeController(tuned_spec, *plant, 0.01);
  Observation observation;
  plant->Observe(0.0, plant->InitialState(), SensorNoise{}, 0, observation);
  ReferencePoint reference;
  reference.pose = observation.pose;
  reference.v = 0.15;
  ControllerOutput a, b;
  for (ControllerOutput* out : {&a, &b}) {
    out->command = Eigen::VectorXd::Zero(4);
    out->diagnostics = Eigen::VectorXd::Zero(10);
  }
  controller->Reset(observation, reference);
  tuned->Reset(observation, reference);
  controller->Compute({observation, reference}, a);
  tuned->Compute({observation, reference}, b);
  EXPECT_EQ(a.command, b.command);
  EXPECT_EQ(a.solver.cost, b.solver.cost);
  // ...and the weights matter: the untuned controller commands something else.
  auto untuned = testing::MakeController(preset["controller"], *plant, 0.01);
  ControllerOutput c;
  c.command = Eigen::VectorXd::Zero(4);
  c.diagnostics = Eigen::VectorXd::Zero(10);
  untuned->Reset(observation, reference);
  untuned->Compute({observation, reference}, c);
  EXPECT_GT((c.command - b.command).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(FormationDmpc, RefusesPlantsItCannotDrive) {
  nlohmann::json single = LoadPreset("formation-line");
  single["plant"] = {{"type", "unicycle"}};
  try {
    ParseScenario(single);
    FAIL() << "formation-dmpc on a unicycle was accepted";
  } catch (const ValidationError& error) {
    EXPECT_EQ(error.issues().at(0).pointer, "/controller/type") << error.what();
    EXPECT_NE(std::string(error.what()).find("group"), std::string::npos) << error.what();
  }
  nlohmann::json dynamic = LoadPreset("formation-line");
  dynamic["plant"]["params"]["robots"][1]["plant"] = {{"type", "diffdrive"}};
  try {
    ParseScenario(dynamic);
    FAIL() << "formation-dmpc on a diffdrive robot was accepted";
  } catch (const ValidationError& error) {
    EXPECT_EQ(error.issues().at(0).pointer, "/controller/type") << error.what();
    EXPECT_NE(std::string(error.what()).find("commands body velocities per robot; the plant \"group\" takes mixed inputs per robot"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace wmrlab

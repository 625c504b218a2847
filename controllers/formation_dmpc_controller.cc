#include "controllers/formation_dmpc_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "controllers/models/plant_models.h"

namespace wmrlab {

namespace {

std::string Suffix(int k) { return "_r" + std::to_string(k); }

constexpr int kDiagnosticsPerRobot = 5;
// Below this slot speed [m/s] its direction of motion means nothing: the leader's heading is used.
constexpr double kStillSlotSpeed = 1e-6;

}  // namespace

const ParameterSchema& FormationDmpcController::Schema() {
  static const ParameterSchema schema{
      Between(Integer("horizon", 10, "prediction horizon N, in control intervals (T = N δ)"), 1, 100),
      Positive(Real("delta", 0.1, "s", "control interval δ: inputs are held for δ; also the controller's period")),
      Tunable(AtLeast(RealArray("q", {0.02, 0.02}, 2, "1/(m²·s)", "Q = diag(q1, q2, q2) on [x_e, y_e, θ_e] (eq. 5)"), 0.0)),
      Tunable(AtLeast(RealArray("p", {0.01, 0.01}, 2, "s/m²", "P = diag(p1, p2) on u_e = [v − v_slot, ω − ω_leader] (eq. 5)"),
                      0.0)),
      Positive(Real("a", 2.0, "m/s", "speed scale of the input set |v|/a + |ω|/b ≤ 1 (eq. 7) and of the terminal set")),
      Positive(Real("b", 2.0, "rad/s", "turn-rate scale of the input set (not given in paper 001)")),
      Between(Real("lambda_r", 0.12, "", "λ_r: the terminal set's bound is a(1 − λ_r) (eq. 8)"), 0.0, 0.999),
      Positive(Real("k1", 1.2, "1/s", "terminal-set weight on |x_e,N|; Kanayama x_e gain of the first guess")),
      Positive(Real("k2", 0.8, "1/s", "terminal-set weight on |y_e,N|; Kanayama gain; in the terminal cost d k3/(2 k2)")),
      Positive(Real("k3", 1.2, "m/(rad·s)", "terminal-set weight on |θ_e,N|; Kanayama heading gain")),
      AtLeast(Real("look_ahead", 0.0, "m",
                   "d: regulate the point d ahead of each follower's axle (eq. 3); terminal heading weight d k3/(2 k2)"),
              0.0),
      Choice("slot_heading", "path", {"path", "leader"},
             "the follower's desired heading: path = the slot's direction of motion θ_i + β (equals θ_i on a "
             "straight line); leader = θ_i as paper 001 writes θ_ij (unreachable while the leader turns)"),
      Choice("broadcast", "command", {"command", "reference"},
             "the velocity u_i a leader broadcasts: command = the [v, ω] it applied over the last interval (paper 001); "
             "reference = the motion it tracks itself this tick (the lead: [v_r, ω_r]; a follower: its slot's), which "
             "keeps a leader's corrections out of its followers' predictions (long chains, bench_formation)"),
      Choice("terminal_constraint", "hard", {"hard", "soft", "none"},
             "terminal set Ω of eq. 8: hard constraint, softened by a penalised slack, or dropped"),
      Positive(Real("slack_weight", 1000.0, "s/m", "soft terminal set: cost per m/s of terminal-set excess")),
      Choice("solver", "gauss-newton-rti", {"gauss-newton-rti", "nlopt"},
             "gauss-newton-rti (default): rti_iterations Gauss-Newton SQP steps per tick, QP by a Riccati recursion; "
             "nlopt: SLSQP with exact gradients to convergence"),
      Between(Integer("max_iterations", 100, "nlopt: most objective evaluations per solve"), 1, 100000),
      Positive(Real("tolerance", 1e-6, "", "relative stopping tolerance (nlopt ftol_rel and xtol_rel; RTI step)")),
      Between(Integer("rti_iterations", 1, "gauss-newton-rti: SQP steps per tick"), 1, 1000),
      Between(Integer("threads", 2, "worker threads solving the robots' problems beside the simulation thread (0 = "
                                    "one robot after the other; the result is the same)"),
              0, 16),
  };
  return schema;
}

nlohmann::json FormationDmpcController::RobotProblemParameters(const nlohmann::json& p) {
  const double a = p.at("a").get<double>();
  const double k2 = p.at("k2").get<double>(), k3 = p.at("k3").get<double>();
  const double d = p.at("look_ahead").get<double>();
  const double q1 = p.at("q").at(0).get<double>(), q2 = p.at("q").at(1).get<double>();
  nlohmann::json rmpc = {
      {"horizon", p.at("horizon")},
      {"delta", p.at("delta")},
      {"cost_reading", "tracking"},  // Q on [x_e, y_e, θ_e], P on [v − v_slot, ω − ω_i]
      {"q", {q1, q2}},
      {"heading_weight", q2},
      {"r", p.at("p")},
      {"terminal_heading_weight", d * k3 / (2.0 * k2)},
      {"a", a},
      {"b", p.at("b")},
      {"lambda_tube", 1.0},  // U of eq. 7: |v|/a + |ω|/b ≤ 1
      {"k1", p.at("k1")},
      {"k2", k2},
      {"k3", k3},
      {"terminal_constraint", p.at("terminal_constraint")},
      {"slack_weight", p.at("slack_weight")},
      {"algorithm", "SLSQP"},
      {"max_iterations", p.at("max_iterations")},
      {"tolerance", p.at("tolerance")},
      {"solver", p.at("solver")},
      {"rti_iterations", p.at("rti_iterations")},
      {"terminal_heading_gain", k3},
      {"terminal_bound", a * (1.0 - p.at("lambda_r").get<double>())},
      {"look_ahead", d},
  };
  ValidationIssues issues;
  nlohmann::json resolved = RmpcController::Schema().Resolve(rmpc, "/controller/params", issues);
  issues.ThrowIfAny();
  return resolved;
}

FormationDmpcController::FormationDmpcController(const nlohmann::json& params, const ControllerContext& context)
    : SchemaTunedController(Schema(), params),
      delta_(params.at("delta").get<double>()),
      look_ahead_(params.at("look_ahead").get<double>()),
      path_heading_(params.at("slot_heading").get<std::string>() == "path"),
      broadcast_reference_(params.at("broadcast").get<std::string>() == "reference"),
      a_(params.at("a").get<double>()),
      b_(params.at("b").get<double>()) {
  // A group of unicycles (its needs, FormationDmpcEntry); the links are read from its parameters.
  const std::vector<FormationLink> links = FormationLinksOf(context.plant);

  const nlohmann::json robot_params = RobotProblemParameters(params_);
  robots_.resize(links.size());
  for (int k = 0; k < robot_count(); ++k) {
    Robot& robot = robots_[static_cast<std::size_t>(k)];
    robot.link = links[static_cast<std::size_t>(k)];
    robot.mpc = std::make_unique<RmpcController>(robot_params, context);
    robot.output.command = Eigen::VectorXd::Zero(robot.mpc->command_size());
    robot.output.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(robot.mpc->diagnostic_channels().size()));
    robot.output.predicted_poses.reserve(static_cast<std::size_t>(params_.at("horizon").get<int>() + 1));
  }
  pool_ = std::make_unique<WorkerPool>(std::min(params_.at("threads").get<int>(), robot_count() - 1));
}

FormationDmpcController::~FormationDmpcController() = default;

std::vector<ChannelSpec> FormationDmpcController::diagnostic_channels() const {
  const std::vector<ChannelSpec> per_robot = {
      {"solve_us", "µs", "wall time of the robot's solve"},
      {"solver_status", "1", SolverStatusCodes()},
      {"solver_failed", "1", "1 when the robot's tick failed and the Kanayama fallback was applied, else 0"},
      {"input_set", "1", "|v|/a + |ω|/b of the robot's command"},
      {"terminal_measure", "m/s", "k1|x_e,N| + k2|y_e,N| + k3|θ_e,N| of the robot's applied plan"}};
  std::vector<ChannelSpec> channels;
  for (int k = 0; k < robot_count(); ++k)
    for (const ChannelSpec& channel : per_robot)
      channels.push_back({channel.name + Suffix(k), channel.unit, channel.description + " (robot " + std::to_string(k) + ")"});
  return channels;
}

void FormationDmpcController::Reset(const Observation& first, const ReferencePoint& reference) {
  for (auto& robot : robots_) {
    robot.mpc->Reset(first, reference);
    // Before anyone has moved, every leader is taken to move as the reference does.
    robot.broadcast_velocity = {reference.v, reference.omega};
  }
}

void FormationDmpcController::Solve(int k) {
  Robot& robot = robots_[static_cast<std::size_t>(k)];
  robot.mpc->ComputeFromError(robot.error, robot.motion, robot.pose, robot.output);
}

void FormationDmpcController::Compute(const ControllerInput& in, ControllerOutput& out) {
  const auto start = std::chrono::steady_clock::now();
  if (in.observation.extra.size() != 3 * robot_count()) {
    out.failed = true;
    out.failure_message = "formation-dmpc needs every robot's pose in Observation.extra (plant group)";
    return;
  }
  // What each robot knows at t_k: its own pose and its leader's broadcast state.
  for (int k = 0; k < robot_count(); ++k) {
    Robot& robot = robots_[static_cast<std::size_t>(k)];
    robot.pose = in.observation.extra.segment<3>(3 * k);
    if (k == 0) {
      robot.error = TrackingError(robot.pose, in.reference.pose);
      robot.motion = {in.reference.v, 0.0, in.reference.omega};
    } else {
      // The leader (index < k) has its motion of this tick already: broadcast "reference" reads it.
      const Robot& leader = robots_[static_cast<std::size_t>(robot.link.leader)];
      const Eigen::Vector3d leader_pose = in.observation.extra.segment<3>(3 * robot.link.leader);
      Eigen::Vector3d slot = FormationSlot(leader_pose, robot.link);
      const Eigen::Vector2d u_i =
          broadcast_reference_ ? Eigen::Vector2d(leader.motion.v, leader.motion.omega) : leader.broadcast_velocity;
      const double v_i = u_i.x(), omega_i = u_i.y();
      const double L = robot.link.distance, psi = robot.link.bearing;
      // The slot's velocity in the leader's frame.
      const double along = v_i - L * omega_i * std::sin(psi), across = L * omega_i * std::cos(psi);
      const double speed = std::hypot(along, across);
      if (path_heading_ && speed > kStillSlotSpeed) {
        // Desired heading: the slot's direction of motion, θ_i + β; the slot is then a unicycle
        // moving forward at `speed` and turning at ω_i (β stays constant while u_i is held).
        slot.z() += std::atan2(across, along);
        robot.motion = {speed, 0.0, omega_i};
      } else {
        robot.motion = {along, across, omega_i};
      }
      robot.error = TrackingError(robot.pose, slot);
    }
    robot.error.x() -= look_ahead_;
  }

  auto solve = [this](int k) { Solve(k); };
  pool_->ForEach(robot_count(), solve);

  SolverReport& report = out.solver;
  report = SolverReport{};
  report.present = true;
  report.status = robots_[0].output.solver.status;
  for (int k = 0; k < robot_count(); ++k) {
    Robot& robot = robots_[static_cast<std::size_t>(k)];
    const SolverReport& own = robot.output.solver;
    const double v = robot.output.command[0], omega = robot.output.command[1];
    out.command[2 * k] = v;
    out.command[2 * k + 1] = omega;
    robot.broadcast_velocity = {v, omega};
    report.iterations += own.iterations;
    report.status = std::min(report.status, own.status);
    report.failed = report.failed || own.failed;
    report.used_fallback = report.used_fallback || own.used_fallback;
    report.cost += own.cost;
    report.violation = std::max(report.violation, own.violation);
    double* diagnostics = out.diagnostics.data() + kDiagnosticsPerRobot * k;
    diagnostics[0] = own.solve_time_us;
    diagnostics[1] = own.status;
    diagnostics[2] = own.failed ? 1.0 : 0.0;
    diagnostics[3] = std::fabs(v) / a_ + std::fabs(omega) / b_;
    diagnostics[4] = robot.output.diagnostics[2];  // rmpc's terminal_measure
  }
  out.predicted_poses = robots_[0].output.predicted_poses;
  report.solve_time_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
}

void FormationDmpcController::ReadTunables() {
  // The weights live in every robot's tube MPC problem: hand each the tuned ones.
  const nlohmann::json robot = RobotProblemParameters(params_);
  const nlohmann::json tuned = {{"q", robot.at("q")}, {"heading_weight", robot.at("heading_weight")}, {"r", robot.at("r")}};
  for (auto& r : robots_) r.mpc->ApplyChanges(tuned);
}

ControllerCatalog::Entry FormationDmpcEntry() {
  return ControllerEntry<FormationDmpcController>(
      "formation-dmpc", {.plants = {"group"}, .commands = {std::string(kBodyVelocities) + " per robot"}, .measures = {kRobotPosesSignal}},
      "C2: distributed tube MPC for a formation (paper 001, eqs. 3-8): on plant group, every robot solves its own "
      "problem in parallel each δ, the lead on the reference, each follower on its slot (distance L, bearing psi) from "
      "its leader's broadcast pose and velocity; cost ‖e‖²_Q + ‖u_e‖²_P, Q = diag(q1, q2, q2), P = diag(p1, p2), "
      "terminal cost ½x² + ½y² + d k3/(2k2) θ², input set |v|/a + |ω|/b ≤ 1, terminal set k1|x| + k2|y| + k3|θ| ≤ "
      "a(1 − λ_r). Each problem is rmpc's tube MPC on the derived follower error model, by the Gauss-Newton RTI "
      "with a Riccati QP (default) or NLopt SLSQP. Command [v, ω] per robot; per-robot solve time and status as diagnostics.");
}

}  // namespace wmrlab

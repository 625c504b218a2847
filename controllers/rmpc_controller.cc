#include "controllers/rmpc_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <stdexcept>
#include <utility>

namespace wmrlab {

namespace {

nlopt::algorithm AlgorithmFromName(const std::string& name) {
  if (name == "MMA") return nlopt::LD_MMA;
  if (name == "CCSAQ") return nlopt::LD_CCSAQ;
  if (name == "COBYLA") return nlopt::LN_COBYLA;
  return nlopt::LD_SLSQP;
}

TubeMpcSettings SettingsFromParameters(const nlohmann::json& p) {
  TubeMpcSettings s;
  s.horizon = p.at("horizon").get<int>();
  s.delta = p.at("delta").get<double>();
  s.cost_reading = p.at("cost_reading").get<std::string>() == "tracking" ? TubeMpcCostReading::kTracking
                                                                          : TubeMpcCostReading::kPaperEq9;
  s.q_x = p.at("q").at(0).get<double>();
  s.q_y = p.at("q").at(1).get<double>();
  s.r_1 = p.at("r").at(0).get<double>();
  s.r_2 = p.at("r").at(1).get<double>();
  s.q_heading = p.at("heading_weight").get<double>();
  s.terminal_heading_weight = p.at("terminal_heading_weight").get<double>();
  s.a = p.at("a").get<double>();
  s.b = p.at("b").get<double>();
  s.lambda_tube = p.at("lambda_tube").get<double>();
  s.k1 = p.at("k1").get<double>();
  s.k2 = p.at("k2").get<double>();
  const std::string terminal = p.at("terminal_constraint").get<std::string>();
  s.terminal = terminal == "soft" ? TerminalConstraintMode::kSoft
               : terminal == "none" ? TerminalConstraintMode::kNone
                                    : TerminalConstraintMode::kHard;
  s.slack_weight = p.at("slack_weight").get<double>();
  s.k3_terminal = p.at("terminal_heading_gain").get<double>();
  s.terminal_bound = p.at("terminal_bound").get<double>();
  s.look_ahead = p.at("look_ahead").get<double>();
  return s;
}

double MicrosecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

const ParameterSchema& RmpcController::Schema() {
  static const ParameterSchema schema{
      Between(Integer("horizon", 10, "prediction horizon N, in control intervals (T = N δ)"), 1, 100),
      Positive(Real("delta", 0.1, "s", "control interval δ: inputs are held for δ; also the controller's period")),
      Choice("cost_reading", "paper-eq9", {"paper-eq9", "tracking"},
             "paper-eq9: Q on (x_e, y_e), R on u_e of eq. 8 (ω not penalised); tracking: R on "
             "(v − v_r cos θ_e, ω − ω_r) plus heading_weight on θ_e"),
      Tunable(AtLeast(RealArray("q", {0.4, 0.4}, 2, "1/(m²·s)", "Q = diag(q): stage weights on x_e, y_e"), 0.0)),
      Tunable(AtLeast(RealArray("r", {0.2, 0.2}, 2, "s/m²",
                                "R = diag(r): stage weights on u_e (paper-eq9) or on v − v_r cos θ_e, ω − ω_r (tracking)"),
                      0.0)),
      Tunable(AtLeast(Real("heading_weight", 0.4, "1/(rad²·s)", "tracking reading only: stage weight on θ_e²"), 0.0)),
      Tunable(AtLeast(Real("terminal_heading_weight", 0.01, "1/rad²",
                           "terminal weight on θ_e,N² (not in eq. 9; without it paper-eq9 lets the robot drive backwards)"),
                      0.0)),
      Positive(Real("a", 2.0, "m/s", "speed scale of the input tube |v|/a + |ω|/b ≤ λ_tube and of the terminal set")),
      Positive(Real("b", 2.0, "rad/s", "turn-rate scale of the input tube")),
      Between(Real("lambda_tube", 0.6636, "", "λ_tube: size of the input tube (paper 000: 0.6636)"), 1e-6, 1.0),
      Tunable(Positive(Real("k1", 1.2, "1/s", "terminal-set weight on |x_e,N| and Kanayama's x_e gain"))),
      Tunable(Positive(Real("k2", 1.2, "1/s", "terminal-set weight on |y_e,N| and Kanayama's v_r y_e gain (1/m² there)"))),
      Tunable(Positive(Real("k3", 1.2, "1/s", "Kanayama heading gain (first guess and fallback only)"))),
      Choice("terminal_constraint", "hard", {"hard", "soft", "none"},
             "terminal set k1|x_e,N| + k2|y_e,N| ≤ a λ_tube: hard constraint, softened by a penalised slack, or dropped"),
      Tunable(Positive(Real("slack_weight", 1000.0, "s/m", "soft terminal set: cost per m/s of terminal-set excess"))),
      Choice("algorithm", "SLSQP", {"SLSQP", "MMA", "CCSAQ", "COBYLA"},
             "NLopt algorithm; SLSQP, MMA and CCSAQ use the exact gradients, COBYLA none"),
      Between(Integer("max_iterations", 100, "most objective evaluations per solve (NLopt maxeval)"), 1, 100000),
      Positive(Real("tolerance", 1e-6, "", "relative stopping tolerance on the cost and on the inputs (ftol_rel, xtol_rel)")),
      Positive(Real("constraint_tolerance", 1e-6, "",
                    "largest violation of the input tube and the hard terminal set accepted from a solve")),
      Choice("solver", "gauss-newton-rti", {"gauss-newton-rti", "nlopt"},
             "gauss-newton-rti (default): rti_iterations Gauss-Newton SQP steps per tick, each QP by qp (1 = the "
             "real-time iteration; more = SQP towards convergence); nlopt: the algorithm above to convergence"),
      Between(Integer("rti_iterations", 1, "gauss-newton-rti: SQP steps per tick (1 = real-time iteration)"), 1, 1000),
      Choice("qp", "riccati", {"riccati", "dense"},
             "gauss-newton-rti: the step's QP stage by stage (Riccati recursion, cost linear in N) or condensed "
             "(dense, cost cubic in N); the same step either way"),
      Boolean("warm_start", true, "start each solve from the shifted last plan (else from the Kanayama rollout)"),
      AtLeast(Real("terminal_heading_gain", 0.0, "m/(rad·s)",
                   "k3 of a terminal set k1|x_e,N| + k2|y_e,N| + k3|θ_e,N| (paper 001 eq. 8); 0: no heading term (paper 000)"),
              0.0),
      AtLeast(Real("terminal_bound", 0.0, "m/s",
                   "right side of the terminal set (paper 001: a(1 − λ_r)); 0: a λ_tube (paper 000 eq. 10)"),
              0.0),
      AtLeast(Real("look_ahead", 0.0, "m",
                   "d: regulate the error of the point d ahead of the axle (paper 001 eq. 3); 0: the axle (paper 000)"),
              0.0),
  };
  return schema;
}

RmpcController::RmpcController(const nlohmann::json& params, const ControllerContext& context)
    : SchemaTunedController(Schema(), params),
      settings_(SettingsFromParameters(params)),
      problem_(settings_),
      optimizer_(AlgorithmFromName(params.at("algorithm").get<std::string>()),
                 static_cast<unsigned>(problem_.variable_count())),
      rti_(problem_) {
  (void)context;  // the error model needs nothing from the plant: [v, ω] is the command either way
  ReadTunables();
  solver_ = params_.at("solver").get<std::string>() == "gauss-newton-rti" ? RmpcSolver::kGaussNewtonRti
                                                                          : RmpcSolver::kNlopt;
  rti_options_.max_iterations = params_.at("rti_iterations").get<int>();
  rti_options_.step_tolerance = params_.at("tolerance").get<double>();
  rti_options_.qp = params_.at("qp").get<std::string>() == "dense" ? GaussNewtonQp::kDense : GaussNewtonQp::kRiccati;
  warm_start_ = params_.at("warm_start").get<bool>();
  constraint_tolerance_ = params_.at("constraint_tolerance").get<double>();

  const auto n = static_cast<std::size_t>(problem_.variable_count());
  const auto m = static_cast<std::size_t>(problem_.constraint_count());
  std::vector<double> lower(n), upper(n);
  problem_.Bounds(lower.data(), upper.data());
  optimizer_.set_lower_bounds(lower);
  optimizer_.set_upper_bounds(upper);
  optimizer_.set_min_objective(&RmpcController::ObjectiveCallback, this);
  // Solvers keep a margin below our own acceptance check.
  if (m > 0)
    optimizer_.add_inequality_mconstraint(&RmpcController::ConstraintCallback, this,
                                          std::vector<double>(m, 0.1 * constraint_tolerance_));
  optimizer_.set_maxeval(params_.at("max_iterations").get<int>());
  optimizer_.set_ftol_rel(params_.at("tolerance").get<double>());
  optimizer_.set_xtol_rel(params_.at("tolerance").get<double>());
  plan_.assign(n, 0.0);
  candidate_.assign(n, 0.0);
}

void RmpcController::ReadTunables() {
  settings_ = SettingsFromParameters(params_);
  gains_ = {settings_.k1, settings_.k2, params_.at("k3").get<double>()};
  problem_.UpdateSettings(settings_);
}

std::vector<ChannelSpec> RmpcController::diagnostic_channels() const {
  return {{"tube_measure", "m", "|x_e| + |y_e| (paper 000 Fig. 2's tube is < 0.0542)"},
          {"input_tube", "1", "|v|/a + |ω|/b of the command"},
          {"terminal_measure", "m/s", "k1|x_e,N| + k2|y_e,N| of the applied plan (k1, k2 in 1/s)"},
          {"terminal_excess", "m/s", "(terminal_measure − a λ_tube)⁺"}};
}

const char* SolverStatusCodes() {
  return "solver status: NLopt's nlopt_result (1 success, 2 stopval, 3 ftol, 4 xtol, 5 maxeval, 6 maxtime "
         "reached; −1 failure, −2 invalid args, −3 out of memory, −4 roundoff limited, −5 forced stop) or, for "
         "gauss-newton-rti, GaussNewtonStatus (1 converged, 2 step budget used, −1 QP infeasible, −2 QP not "
         "convex, −3 QP iteration limit)";
}

void RmpcController::Reset(const Observation& first, const ReferencePoint& reference) {
  (void)first;
  (void)reference;
  std::fill(plan_.begin(), plan_.end(), 0.0);
  std::fill(candidate_.begin(), candidate_.end(), 0.0);
  have_plan_ = false;
}

double RmpcController::ObjectiveCallback(unsigned n, const double* z, double* gradient, void* data) {
  (void)n;
  return static_cast<RmpcController*>(data)->problem_.Objective(z, gradient);
}

void RmpcController::ConstraintCallback(unsigned m, double* values, unsigned n, const double* z, double* jacobian,
                                        void* data) {
  (void)m;
  (void)n;
  static_cast<RmpcController*>(data)->problem_.Constraints(z, values, jacobian);
}

int RmpcController::Solve(SolverReport& report) {
  if (solver_ == RmpcSolver::kGaussNewtonRti) {
    const GaussNewtonStatus status = rti_.Solve(problem_, candidate_.data(), rti_options_);
    report.iterations = rti_.iterations();
    return static_cast<int>(status);
  }
  double cost = 0.0;
  int status = 0;
  try {
    status = static_cast<int>(optimizer_.optimize(candidate_, cost));
  } catch (const nlopt::roundoff_limited&) {
    status = static_cast<int>(nlopt::ROUNDOFF_LIMITED);
  } catch (const nlopt::forced_stop&) {
    status = static_cast<int>(nlopt::FORCED_STOP);
  } catch (const std::bad_alloc&) {
    status = static_cast<int>(nlopt::OUT_OF_MEMORY);
  } catch (const std::invalid_argument&) {
    status = static_cast<int>(nlopt::INVALID_ARGS);
  } catch (const std::exception&) {
    status = static_cast<int>(nlopt::FAILURE);
  }
  report.iterations = optimizer_.get_numevals();
  return status;
}

void RmpcController::Compute(const ControllerInput& in, ControllerOutput& out) {
  Eigen::Vector3d e0 = TrackingError(in.observation.pose, in.reference.pose);
  e0.x() -= settings_.look_ahead;
  ComputeFromError(e0, ReferenceMotion{in.reference.v, 0.0, in.reference.omega}, in.observation.pose, out);
}

void RmpcController::ComputeFromError(const Eigen::Vector3d& e0, const ReferenceMotion& reference,
                                      const Eigen::Vector3d& pose, ControllerOutput& out) {
  const auto start = std::chrono::steady_clock::now();
  problem_.SetMeasuredError(e0, reference);

  // First guess: the shifted last plan, or the terminal controller rolled out.
  if (warm_start_ && have_plan_)
    problem_.ShiftedPlan(plan_.data(), gains_, candidate_.data());
  else
    problem_.TerminalControllerPlan(gains_, candidate_.data());

  SolverReport& report = out.solver;
  report = SolverReport{};
  report.present = true;
  report.status = Solve(report);

  // Our own verdict: finite, inside the input tube, inside the hard terminal set.
  const bool hard_terminal = settings_.terminal == TerminalConstraintMode::kHard;
  const double cost = problem_.Objective(candidate_.data(), nullptr);
  const double input_violation = problem_.InputViolation(candidate_.data());
  const double terminal_excess = problem_.TerminalExcess(candidate_.data());
  const double violation = std::max(input_violation, hard_terminal ? terminal_excess : 0.0);
  const bool solver_failed = report.status < 0;
  const bool accepted = !solver_failed && std::isfinite(cost) && violation <= constraint_tolerance_;

  if (accepted) {
    plan_.swap(candidate_);
    report.cost = cost;
    report.violation = violation;
  } else {
    // Fallback: the terminal controller at the measured error, scaled into the input tube; its
    // rollout becomes the plan shown and the violation reported.
    problem_.TerminalControllerPlan(gains_, plan_.data());
    report.failed = true;
    report.used_fallback = true;
    report.cost = problem_.Objective(plan_.data(), nullptr);
    report.violation = std::max(problem_.InputViolation(plan_.data()),
                                hard_terminal ? problem_.TerminalExcess(plan_.data()) : 0.0);
  }
  // After a failure the next guess is a fresh terminal-controller rollout, not a bad iterate.
  have_plan_ = accepted;

  const double v = plan_[0], omega = plan_[1];
  out.command[0] = v;
  out.command[1] = omega;

  const int N = settings_.horizon;
  out.predicted_poses.resize(static_cast<std::size_t>(N + 1));
  out.predicted_poses[0] = pose;
  for (int i = 0; i < N; ++i) {
    out.predicted_poses[static_cast<std::size_t>(i + 1)] = UnicycleArcStep(
        out.predicted_poses[static_cast<std::size_t>(i)], Eigen::Vector2d(plan_[2 * i], plan_[2 * i + 1]), settings_.delta);
  }

  const double terminal_measure = problem_.TerminalMeasure(plan_.data());
  out.diagnostics[0] = std::fabs(e0.x()) + std::fabs(e0.y());
  out.diagnostics[1] = problem_.InputTube(v, omega);
  out.diagnostics[2] = terminal_measure;
  out.diagnostics[3] = std::max(0.0, terminal_measure - settings_.TerminalBound());
  report.solve_time_us = MicrosecondsSince(start);
}

ControllerCatalog::Entry RmpcEntry() {
  return ControllerEntry<RmpcController>(
      "rmpc", {.plants = {"unicycle", "velcmd"}, .commands = {kBodyVelocities}, .measures = {kPoseSignal}},
      "C1: robust tube MPC for the unicycle's tracking error (paper 000, Algorithm 1, eqs. 5-10): single shooting over "
      "N intervals of δ on the exact error map, cost of eq. 9 (or a tracking reading), input tube |v|/a + |ω|/b ≤ "
      "λ_tube, terminal set k1|x_e| + k2|y_e| ≤ aλ_tube (hard, soft or none). Solved by a Gauss-Newton real-time "
      "iteration with a Riccati QP (default), the SQP to convergence (rti_iterations > 1), or NLopt SLSQP with exact "
      "gradients (or MMA, CCSAQ, COBYLA); warm start from the shifted plan; every "
      "solution checked, the Kanayama law scaled into the tube as first guess and fallback. Command [v, ω].");
}

}  // namespace wmrlab

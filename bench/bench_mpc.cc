// bench_mpc: per-step solve time of the tube MPC (paper 000, Algorithm 1) in closed loop on the
// rmpc-kinematic preset (presets/rmpc-kinematic.json: robot [0.4, −0.2, −π/2], reference
// unicycle from [0, 0, π/3] with v_r = 0.015 m/s, ω_r = 0.04 rad/s, δ = 0.1 s, N = 10, 301
// ticks over 30 s), run through the simulator kRepetitions times. Every applied plan is checked
// against the input tube and the terminal set independently of the controller. When built with IPOPT (WMRLAB_HAVE_IPOPT), the same problems
// (same measured error, same first guess) are solved with IPOPT — exact gradients and
// constraint Jacobians, limited-memory quasi-Newton Hessian — and the ratio of the medians is
// printed. The same loop is also run with the Gauss-Newton real-time iteration
// (solver "gauss-newton-rti"). The last line of output is one JSON object: median_us, p99_us,
// ratio are NLopt SLSQP's (the default solver); rti_* the real-time iteration's.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/rmpc_controller.h"
#include "controllers/assembly/simulation_builder.h"
#include "controllers/numerics/tube_mpc_problem.h"
#include "server/scenarios/presets.h"
#include "sim/simulator.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

#ifdef WMRLAB_HAVE_IPOPT
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Woverloaded-virtual"
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#pragma GCC diagnostic pop
#endif

namespace wmrlab {
namespace {

constexpr int kRepetitions = 5;

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto index = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size()))) - 1;
  return values[std::min(index, values.size() - 1)];
}

// One tick's problem as the controller saw it, so another solver can be given the same one.
struct RecordedProblem {
  Eigen::Vector3d error;
  double v_r = 0, omega_r = 0;
  std::vector<double> guess;
  double cost = 0;  // the cost of the plan the controller applied
  bool failed = false;
};

struct LoopResult {
  std::vector<double> solve_us;
  std::vector<double> iterations;
  std::vector<RecordedProblem> problems;  // from the first repetition
  double max_violation = 0;               // over every applied plan (input tube, hard terminal set)
  int failures = 0;
  double tube_entry_time = -1;            // last entry into |x_e| + |y_e| < 0.0542
  Eigen::Vector3d final_error = Eigen::Vector3d::Zero();
  int ticks = 0;
};

// Reads every control tick of the preset's run: the solver report from the channels, the plan
// from the controller itself, and checks the plan against the constraints independently.
class TickRecorder final : public SampleSink {
 public:
  TickRecorder(const Simulation& simulation, LoopResult& result, bool record_problems)
      : simulation_(simulation), result_(result), record_problems_(record_problems) {}
  void OnStart(const ChannelLayout& layout) override { layout_ = layout; }
  void OnSample(const Sample& sample) override {
    const auto value = [&](const char* name) { return sample.values[static_cast<std::size_t>(layout_.IndexOf(name))]; };
    const auto& controller = dynamic_cast<const RmpcController&>(simulation_.controller());
    const Eigen::Vector3d error(value("x_e"), value("y_e"), value("theta_e"));
    const double v_r = value("v_ref"), omega_r = value("omega_ref");
    const bool failed = value("solver_failed") > 0;
    checker_.SetMeasuredError(error, v_r, omega_r);
    if (record_problems_) {
      // The guess this tick's solve started from, rebuilt as the controller builds it.
      RecordedProblem problem{error, v_r, omega_r, std::vector<double>(static_cast<std::size_t>(checker_.variable_count())),
                              value("solver_cost"), failed};
      if (previous_accepted_)
        checker_.ShiftedPlan(previous_plan_.data(), gains_, problem.guess.data());
      else
        checker_.TerminalControllerPlan(gains_, problem.guess.data());
      result_.problems.push_back(std::move(problem));
      if (failed) ++result_.failures;
      const double tube = std::fabs(error.x()) + std::fabs(error.y());
      if (tube >= 0.0542) result_.tube_entry_time = -1;
      else if (result_.tube_entry_time < 0) result_.tube_entry_time = sample.t;
      result_.final_error = error;
      ++result_.ticks;
    }
    const std::vector<double>& plan = controller.last_plan();
    result_.solve_us.push_back(value("solve_us"));
    result_.iterations.push_back(value("solver_iterations"));
    result_.max_violation = std::max({result_.max_violation, checker_.InputViolation(plan.data()),
                                      failed ? 0.0 : checker_.TerminalExcess(plan.data())});
    previous_accepted_ = !failed;
    previous_plan_ = plan;
  }

 private:
  const Simulation& simulation_;
  LoopResult& result_;
  bool record_problems_;
  ChannelLayout layout_;
  TubeMpcProblem checker_{TubeMpcSettings{}};  // the preset's settings are the defaults
  const KanayamaGains gains_{1.2, 1.2, 1.2};
  bool previous_accepted_ = false;
  std::vector<double> previous_plan_;
};

// presets/rmpc-kinematic.json, run kRepetitions times, with controller parameters overridden.
LoopResult RunClosedLoop(const nlohmann::json& overrides) {
  nlohmann::json scenario = PresetLibrary(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets").Load("rmpc-kinematic");
  for (const auto& [key, value] : overrides.items()) scenario["controller"]["params"][key] = value;
  LoopResult result;
  for (int repetition = 0; repetition < kRepetitions; ++repetition) {
    const std::unique_ptr<Simulation> simulation = BuildSimulation(ParseScenario(scenario));
    TickRecorder recorder(*simulation, result, repetition == 0);
    SampleSink* sinks[] = {&recorder};
    simulation->Run(sinks);
  }
  return result;
}

#ifdef WMRLAB_HAVE_IPOPT
// The horizon problem for IPOPT: dense Jacobian, c(z) ≤ 0 as g(z) ∈ [−∞, 0].
class TubeMpcNlp final : public Ipopt::TNLP {
 public:
  TubeMpcNlp(TubeMpcProblem& problem, const std::vector<double>& guess) : problem_(problem), guess_(guess) {}
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = problem_.variable_count();
    m = problem_.constraint_count();
    nnz_jac_g = n * m;
    nnz_h_lag = 0;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    (void)n;
    problem_.Bounds(x_l, x_u);
    for (Ipopt::Index i = 0; i < problem_.variable_count(); ++i) {
      x_l[i] = std::max(x_l[i], -1e19);
      x_u[i] = std::min(x_u[i], 1e19);
    }
    for (Ipopt::Index i = 0; i < m; ++i) {
      g_l[i] = -1e19;
      g_u[i] = 0.0;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    if (init_x) std::copy(guess_.begin(), guess_.begin() + n, x);
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj_value) override {
    obj_value = problem_.Objective(x, nullptr);
    return std::isfinite(obj_value);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* grad_f) override {
    problem_.Objective(x, grad_f);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    problem_.Constraints(x, g, nullptr);
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* iRow,
                  Ipopt::Index* jCol, Ipopt::Number* values) override {
    if (!values) {
      for (Ipopt::Index i = 0; i < m; ++i)
        for (Ipopt::Index j = 0; j < n; ++j) {
          iRow[i * n + j] = i;
          jCol[i * n + j] = j;
        }
      return true;
    }
    values_.resize(static_cast<std::size_t>(m));
    problem_.Constraints(x, values_.data(), values);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number obj_value, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    solution_.assign(x, x + n);
    cost_ = obj_value;
  }
  const std::vector<double>& solution() const { return solution_; }
  double cost() const { return cost_; }
  Ipopt::SolverReturn status() const { return status_; }

 private:
  TubeMpcProblem& problem_;
  const std::vector<double>& guess_;
  std::vector<double> values_, solution_;
  double cost_ = 0;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
};

struct IpoptResult {
  std::vector<double> solve_us;
  std::vector<double> iterations;
  double max_violation = 0;
  int failures = 0;
  double worst_cost_gap = 0;  // max over ticks of (IPOPT cost − controller cost), both feasible
};

IpoptResult SolveWithIpopt(const std::vector<RecordedProblem>& problems) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetNumericValue("tol", 1e-6);
  app->Options()->SetNumericValue("constr_viol_tol", 1e-7);
  app->Options()->SetIntegerValue("max_iter", 500);
  IpoptResult result;
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    result.failures = static_cast<int>(problems.size());
    return result;
  }
  TubeMpcProblem problem(TubeMpcSettings{});
  for (int repetition = 0; repetition < 2; ++repetition) {
    for (const RecordedProblem& recorded : problems) {
      problem.SetMeasuredError(recorded.error, recorded.v_r, recorded.omega_r);
      Ipopt::SmartPtr<TubeMpcNlp> nlp = new TubeMpcNlp(problem, recorded.guess);
      const auto start = std::chrono::steady_clock::now();
      const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(nlp);
      result.solve_us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
      if (repetition > 0) continue;
      if (Ipopt::SmartPtr<Ipopt::SolveStatistics> statistics = app->Statistics(); Ipopt::IsValid(statistics))
        result.iterations.push_back(statistics->IterationCount());
      const bool solved = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
      if (!solved || nlp->solution().empty()) {
        ++result.failures;
        continue;
      }
      const double violation =
          std::max(problem.InputViolation(nlp->solution().data()), problem.TerminalExcess(nlp->solution().data()));
      result.max_violation = std::max(result.max_violation, violation);
      if (!recorded.failed) result.worst_cost_gap = std::max(result.worst_cost_gap, nlp->cost() - recorded.cost);
    }
  }
  return result;
}
#endif

int Main() {
  const LoopResult slsqp = RunClosedLoop(nlohmann::json::object());
  const double median = Percentile(slsqp.solve_us, 0.5), p99 = Percentile(slsqp.solve_us, 0.99);
  std::printf("rmpc SLSQP (N = 10, %d ticks x %d runs): median %.1f us, p99 %.1f us, max %.1f us\n", slsqp.ticks,
              kRepetitions, median, p99, Percentile(slsqp.solve_us, 1.0));
  std::printf("  objective evaluations per solve: median %.0f, p99 %.0f, max %.0f\n", Percentile(slsqp.iterations, 0.5),
              Percentile(slsqp.iterations, 0.99), Percentile(slsqp.iterations, 1.0));
  std::printf("  failures %d, max violation of applied plans %.3g, tube entry %.1f s, final error [%.2e, %.2e, %.2e]\n",
              slsqp.failures, slsqp.max_violation, slsqp.tube_entry_time, slsqp.final_error.x(),
              slsqp.final_error.y(), slsqp.final_error.z());
  const LoopResult rti = RunClosedLoop({{"solver", "gauss-newton-rti"}});
  const double rti_median = Percentile(rti.solve_us, 0.5), rti_p99 = Percentile(rti.solve_us, 0.99);
  std::printf("rmpc Gauss-Newton RTI (1 SQP step per tick): median %.1f us, p99 %.1f us, max %.1f us\n", rti_median,
              rti_p99, Percentile(rti.solve_us, 1.0));
  std::printf("  failures %d, max violation of applied plans %.3g, tube entry %.1f s, final error [%.2e, %.2e, %.2e]\n",
              rti.failures, rti.max_violation, rti.tube_entry_time, rti.final_error.x(), rti.final_error.y(),
              rti.final_error.z());
  nlohmann::json summary = {{"bench", "mpc"},
                            {"median_us", median},
                            {"p99_us", p99},
                            {"max_us", Percentile(slsqp.solve_us, 1.0)},
                            {"failures", slsqp.failures},
                            {"max_violation", slsqp.max_violation},
                            {"tube_entry_s", slsqp.tube_entry_time},
                            {"rti_median_us", rti_median},
                            {"rti_p99_us", rti_p99},
                            {"rti_failures", rti.failures},
                            {"rti_max_violation", rti.max_violation},
                            {"rti_tube_entry_s", rti.tube_entry_time}};
#ifdef WMRLAB_HAVE_IPOPT
  const IpoptResult ipopt = SolveWithIpopt(slsqp.problems);
  const double ipopt_median = Percentile(ipopt.solve_us, 0.5);
  std::printf("IPOPT (L-BFGS Hessian, exact gradients, same guesses): median %.1f us, p99 %.1f us, failures %d, "
              "max violation %.3g, worst cost gap vs controller %.3g\n",
              ipopt_median, Percentile(ipopt.solve_us, 0.99), ipopt.failures, ipopt.max_violation,
              ipopt.worst_cost_gap);
  std::printf("  IPOPT iterations per solve: median %.0f, p99 %.0f\n", Percentile(ipopt.iterations, 0.5),
              Percentile(ipopt.iterations, 0.99));
  std::printf("ratio of medians IPOPT / SLSQP: %.1f, IPOPT / RTI: %.1f\n", ipopt_median / median,
              ipopt_median / rti_median);
  summary["ipopt_median_us"] = ipopt_median;
  summary["ipopt_p99_us"] = Percentile(ipopt.solve_us, 0.99);
  summary["ipopt_failures"] = ipopt.failures;
  summary["ratio"] = ipopt_median / median;
  summary["rti_ratio"] = ipopt_median / rti_median;
#else
  std::printf("IPOPT: not built (pkg-config found no ipopt)\n");
#endif
  std::printf("%s\n", summary.dump().c_str());
  return 0;
}

}  // namespace
}  // namespace wmrlab

int main() { return wmrlab::Main(); }

// bench_mpc: per-step solve time and closed-loop result of the tube MPC (paper 000, Algorithm 1)
// for every solver on the rmpc-kinematic problem (presets/rmpc-kinematic.json: initial error
// [−0.2, −0.4, 5π/6], v_r = 0.015 m/s, ω_r = 0.04 rad/s, δ = 0.1 s, N = 10, 301 ticks over 30 s).
//
//  1. Closed loop, per solver: the exact error map (tube_mpc_problem.h; the unicycle plant's
//     zero-order-hold flow) driven by that solver's plans, warm-started from the shifted plan,
//     every plan checked against the input tube and the hard terminal set (rmpc's acceptance
//     1e-6) with the Kanayama fallback — rmpc's own logic. Closed-loop cost = Σ_k δ ‖r(e_k, u_k)‖²
//     (eq. 9's stage cost of what was applied). Only the solver call is timed, for every solver.
//  2. Recorded problems: the default solver's loop records (e_0, first guess) of every tick;
//     every solver solves those same problems, in order (IPOPT's duals carried from one to the
//     next as in its loop); per problem the cost gap to IPOPT's solution.
//  3. The horizon sweep N = 5, 10, 20, 40, 80 of the real-time iteration with the Riccati QP and
//     with the dense QP; the exponent fitted to median time against N (least squares in log-log).
//  4. The MPC presets as shipped (through the simulator, the controller's own solve_us, which
//     includes building the guess and the checks), the figures the presets' descriptions quote.
// Solvers: gauss-newton-rti (1 SQP step per tick, rmpc's default and the presets'), gn-sqp (SQP to
// convergence, at most 50 steps), slsqp (NLopt, as rmpc configures it), ipopt (built with
// WMRLAB_HAVE_IPOPT: exact Hessian of the Lagrangian, primal-dual warm start). Tolerances:
// relative 1e-6 (cost, step, IPOPT's tol), constraints held to 1e-7.
// `bench_mpc --presets` runs part 4 alone (with BENCH_MPC_METRICS=<dir> it also writes each
// preset's run metrics there, <preset>.json, for the figures of its description; bench/preset_timings.py
// writes its median and p99 into each preset's description). The last line of output is one JSON object.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/mpc_bench_solvers.h"
#include "controllers/assembly/simulation_builder.h"
#include "server/scenarios/presets.h"
#include "sim/simulator.h"
#include "sim/types.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using bench::BenchSolver;

constexpr int kLoopRepetitions = 3;
constexpr int kTicks = 301;
constexpr double kAcceptance = 1e-6;  // rmpc's constraint_tolerance
constexpr double kTube = 0.0542;      // paper 000 Fig. 2: |x_e| + |y_e| < 0.0542
const KanayamaGains kGains{1.2, 1.2, 1.2};

// The calling thread's CPU time [µs]: unlike the wall clock it does not count the time the
// scheduler gives other processes, so it stays meaningful on a loaded machine.
double ThreadCpuMicroseconds() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) * 1e6 + static_cast<double>(now.tv_nsec) * 1e-3;
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto index = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size()))) - 1;
  return values[std::min(index, values.size() - 1)];
}

std::string Machine() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line, model = "unknown";
  while (std::getline(cpuinfo, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " threads";
}

std::string Load() {
  std::ifstream loadavg("/proc/loadavg");
  std::string one, five, fifteen;
  loadavg >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

struct Scene {
  TubeMpcSettings settings;
  Eigen::Vector3d error;
  double v_r = 0, omega_r = 0;
};

// presets/rmpc-kinematic.json's problem (its controller parameters are TubeMpcSettings' defaults).
Scene KinematicScene() {
  const nlohmann::json preset = PresetLibrary(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets").Load("rmpc-kinematic");
  const auto pose = [](const nlohmann::json& p) {
    return Eigen::Vector3d(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
  };
  Scene scene;
  scene.error = TrackingError(pose(preset["plant"]["params"]["initial_pose"]), pose(preset["reference"]["params"]["initial_pose"]));
  scene.v_r = preset["reference"]["params"]["v"].get<double>();
  scene.omega_r = preset["reference"]["params"]["omega"].get<double>();
  return scene;
}

struct Problem {
  Eigen::Vector3d error;
  std::vector<double> guess;
};

struct LoopOutcome {
  std::vector<double> solve_us, cpu_us, iterations;
  std::vector<Problem> problems;
  double cost = 0;  // closed-loop Σ δ ‖r(e_k, u_k)‖²
  double max_violation = 0;
  int failures = 0;
  double tube_entry_s = -1;
  Eigen::Vector3d final_error = Eigen::Vector3d::Zero();
};

bool Accept(TubeMpcProblem& problem, const std::vector<double>& z, double* violation) {
  const double cost = problem.Objective(z.data(), nullptr);
  *violation = std::max(problem.InputViolation(z.data()), problem.TerminalExcess(z.data()));
  return std::isfinite(cost) && *violation <= kAcceptance;
}

double StageCost(TubeMpcProblem& problem, const std::vector<double>& plan) {
  std::vector<TubeMpcProblem::StageModel> stages(static_cast<std::size_t>(problem.horizon()));
  TubeMpcProblem::TerminalModel terminal;
  problem.StageModels(plan.data(), stages.data(), terminal);
  return stages[0].r.squaredNorm();
}


LoopOutcome RunLoop(BenchSolver& solver, TubeMpcProblem& problem, const Scene& scene, int repetitions) {
  LoopOutcome outcome;
  const auto n = static_cast<std::size_t>(problem.variable_count());
  for (int repetition = 0; repetition < repetitions; ++repetition) {
    solver.Restart();
    Eigen::Vector3d e = scene.error;
    std::vector<double> plan(n), z(n);
    bool have_plan = false;
    for (int tick = 0; tick < kTicks; ++tick) {
      problem.SetMeasuredError(e, scene.v_r, scene.omega_r);
      if (have_plan) problem.ShiftedPlan(plan.data(), kGains, z.data());
      else problem.TerminalControllerPlan(kGains, z.data());
      if (repetition == 0) outcome.problems.push_back({e, z});
      const double cpu_start = ThreadCpuMicroseconds();
      const auto start = std::chrono::steady_clock::now();
      const bool solved = solver.Solve(problem, z);
      outcome.solve_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
      outcome.cpu_us.push_back(ThreadCpuMicroseconds() - cpu_start);
      outcome.iterations.push_back(solver.iterations());
      double violation = 0;
      const bool accepted = solved && Accept(problem, z, &violation);
      if (accepted) {
        plan = z;
      } else {
        problem.TerminalControllerPlan(kGains, plan.data());
        solver.Restart();
        if (repetition == 0) ++outcome.failures;
      }
      have_plan = accepted;
      if (repetition > 0) {
        e = ErrorTransition(e, Eigen::Vector2d(plan[0], plan[1]), scene.v_r, scene.omega_r, scene.settings.delta);
        continue;
      }
      outcome.max_violation = std::max({outcome.max_violation, problem.InputViolation(plan.data()),
                                        accepted ? problem.TerminalExcess(plan.data()) : 0.0});
      outcome.cost += StageCost(problem, plan);
      const double tube = std::fabs(e.x()) + std::fabs(e.y());
      if (tube >= kTube) outcome.tube_entry_s = -1;
      else if (outcome.tube_entry_s < 0) outcome.tube_entry_s = tick * scene.settings.delta;
      e = ErrorTransition(e, Eigen::Vector2d(plan[0], plan[1]), scene.v_r, scene.omega_r, scene.settings.delta);
      outcome.final_error = e;
    }
  }
  return outcome;
}

struct RecordedOutcome {
  std::vector<double> solve_us, cpu_us, costs;  // cost NaN where the solution was not accepted
  int failures = 0;
};

RecordedOutcome SolveRecorded(BenchSolver& solver, TubeMpcProblem& problem, const Scene& scene,
                              const std::vector<Problem>& problems) {
  RecordedOutcome outcome;
  for (int repetition = 0; repetition < 2; ++repetition) {
    solver.Restart();
    for (const Problem& recorded : problems) {
      problem.SetMeasuredError(recorded.error, scene.v_r, scene.omega_r);
      std::vector<double> z = recorded.guess;
      const double cpu_start = ThreadCpuMicroseconds();
      const auto start = std::chrono::steady_clock::now();
      const bool solved = solver.Solve(problem, z);
      outcome.solve_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
      outcome.cpu_us.push_back(ThreadCpuMicroseconds() - cpu_start);
      double violation = 0;
      const bool accepted = solved && Accept(problem, z, &violation);
      if (!accepted) solver.Restart();
      if (repetition > 0) continue;
      if (!accepted) ++outcome.failures;
      outcome.costs.push_back(accepted ? problem.Objective(z.data(), nullptr) : std::numeric_limits<double>::quiet_NaN());
    }
  }
  return outcome;
}

std::unique_ptr<BenchSolver> MakeSolver(const std::string& name, TubeMpcProblem& problem) {
  if (name == "gauss-newton-rti")
    return std::make_unique<bench::GaussNewtonSolver>(name, problem, 1, GaussNewtonQp::kRiccati);
  if (name == "gauss-newton-rti-dense")
    return std::make_unique<bench::GaussNewtonSolver>(name, problem, 1, GaussNewtonQp::kDense);
  if (name == "gn-sqp") return std::make_unique<bench::GaussNewtonSolver>(name, problem, 50, GaussNewtonQp::kRiccati);
  if (name == "slsqp") return std::make_unique<bench::SlsqpSolver>(problem);
#ifdef WMRLAB_HAVE_IPOPT
  if (name == "ipopt") return std::make_unique<bench::IpoptSolver>();
#endif
  return nullptr;
}

// Part 4: the presets as shipped, through the simulator.
nlohmann::json PresetTimings() {
  nlohmann::json figures = nlohmann::json::object();
  const PresetLibrary library(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets");
  for (const char* name : {"rmpc-kinematic", "rmpc-cascade", "formation-line", "formation-five", "formation-v20"}) {
    std::vector<double> medians, p99s;
    nlohmann::json solver, last_metrics;
    const nlohmann::json preset = library.Load(name);
    // The solver the preset runs (a cascade's is its outer MPC's); absent = the schema's default.
    const nlohmann::json& params = preset["controller"]["params"];
    const nlohmann::json& mpc = params.contains("outer") ? params["outer"]["params"] : params;
    const std::string solver_name = mpc.value("solver", std::string("gauss-newton-rti"));
    for (int repetition = 0; repetition < kLoopRepetitions; ++repetition) {
      const std::unique_ptr<Simulation> simulation = PrepareRun(preset).simulation;
      const RunOutcome outcome = simulation->Run({});
      solver = outcome.metrics["solver"];
      last_metrics = outcome.metrics;
      medians.push_back(solver["solve_us_median"].get<double>());
      p99s.push_back(solver["solve_us_p99"].get<double>());
    }
    const double median = Percentile(medians, 0.5), p99 = Percentile(p99s, 0.5);
    std::printf("preset %-15s solver %s, solve (controller's solve_us, median of %d runs): median %.1f us, p99 %.1f us; "
                "solves %s, failures %s\n",
                name, solver_name.c_str(), kLoopRepetitions, median, p99, solver["solves"].dump().c_str(),
                solver["failures"].dump().c_str());
    figures[name] = {{"solver", solver_name}, {"median_us", median}, {"p99_us", p99}, {"failures", solver["failures"]}};
    if (const char* dump = std::getenv("BENCH_MPC_METRICS")) {
      std::ofstream(std::string(dump) + "/" + name + ".json") << nlohmann::json(last_metrics).dump(1);
    }
  }
  return figures;
}

int Main(int argc, char** argv) {
  const bool presets_only = argc > 1 && std::strcmp(argv[1], "--presets") == 0;
  nlohmann::json summary = {{"bench", "mpc"}, {"machine", Machine()}, {"load_before", Load()}};
  if (presets_only) {
    summary["presets"] = PresetTimings();
    summary["load_after"] = Load();
    std::printf("%s\n", summary.dump().c_str());
    return 0;
  }
  const Scene scene = KinematicScene();
  std::vector<std::string> names = {"gauss-newton-rti", "gn-sqp", "slsqp"};
#ifdef WMRLAB_HAVE_IPOPT
  names.push_back("ipopt");
#else
  std::printf("IPOPT: not built (pkg-config found no ipopt; bash scripts/setup --bench installs it)\n");
#endif

  // 1. Closed loops; the default's problems are recorded.
  TubeMpcProblem problem(scene.settings);
  std::vector<Problem> recorded;
  nlohmann::json solvers = nlohmann::json::object();
  for (const std::string& name : names) {
    const std::unique_ptr<BenchSolver> solver = MakeSolver(name, problem);
    const LoopOutcome loop = RunLoop(*solver, problem, scene, kLoopRepetitions);
    if (recorded.empty()) recorded = loop.problems;
    const double median = Percentile(loop.solve_us, 0.5), p99 = Percentile(loop.solve_us, 0.99);
    const double cpu_median = Percentile(loop.cpu_us, 0.5), cpu_p99 = Percentile(loop.cpu_us, 0.99);
    std::printf("%-17s closed loop (N = 10, %d ticks x %d): wall median %.1f us, p99 %.1f us, max %.1f us; thread CPU "
                "median %.1f us, p99 %.1f us; iterations median %.0f, max %.0f\n",
                name.c_str(), kTicks, kLoopRepetitions, median, p99, Percentile(loop.solve_us, 1.0), cpu_median, cpu_p99,
                Percentile(loop.iterations, 0.5), Percentile(loop.iterations, 1.0));
    std::printf("                  closed-loop cost %.6f, failures %d, max violation %.3g, tube entry %.1f s, "
                "final error [%.2e, %.2e, %.2e]\n",
                loop.cost, loop.failures, loop.max_violation, loop.tube_entry_s, loop.final_error.x(),
                loop.final_error.y(), loop.final_error.z());
    solvers[name] = {{"median_us", median},          {"p99_us", p99}, {"cpu_median_us", cpu_median},
                     {"cpu_p99_us", cpu_p99}, {"iterations_max", Percentile(loop.iterations, 1.0)},
                     {"max_us", Percentile(loop.solve_us, 1.0)}, {"closed_loop_cost", loop.cost},
                     {"failures", loop.failures},    {"max_violation", loop.max_violation},
                     {"tube_entry_s", loop.tube_entry_s}};
  }

  // 2. The default's recorded problems, every solver.
  std::vector<std::vector<double>> costs;
  for (const std::string& name : names) {
    const std::unique_ptr<BenchSolver> solver = MakeSolver(name, problem);
    const RecordedOutcome outcome = SolveRecorded(*solver, problem, scene, recorded);
    costs.push_back(outcome.costs);
    solvers[name]["recorded"] = {{"median_us", Percentile(outcome.solve_us, 0.5)},
                                 {"p99_us", Percentile(outcome.solve_us, 0.99)},
                                 {"cpu_median_us", Percentile(outcome.cpu_us, 0.5)},
                                 {"cpu_p99_us", Percentile(outcome.cpu_us, 0.99)},
                                 {"failures", outcome.failures}};
#ifdef WMRLAB_HAVE_IPOPT
    if (name == "ipopt")
      solvers[name]["hessian_us_per_solve"] =
          dynamic_cast<bench::IpoptSolver&>(*solver).hessian_us() / static_cast<double>(outcome.solve_us.size());
#endif
  }
  const std::string& baseline = names.back();  // ipopt when built, else slsqp
  for (std::size_t s = 0; s < names.size(); ++s) {
    std::vector<double> gaps;
    for (std::size_t k = 0; k < recorded.size(); ++k) {
      const double mine = costs[s][k], reference = costs.back()[k];
      if (std::isfinite(mine) && std::isfinite(reference)) gaps.push_back((mine - reference) / std::max(reference, 1e-12));
    }
    nlohmann::json& entry = solvers[names[s]];
    entry["recorded"]["cost_gap_median"] = Percentile(gaps, 0.5);
    entry["recorded"]["cost_gap_max"] = Percentile(gaps, 1.0);
    entry["ratio_to_" + baseline] = solvers[baseline]["median_us"].get<double>() / entry["median_us"].get<double>();
    entry["cpu_ratio_to_" + baseline] =
        solvers[baseline]["cpu_median_us"].get<double>() / entry["cpu_median_us"].get<double>();
    entry["closed_loop_cost_gap_to_" + baseline] =
        entry["closed_loop_cost"].get<double>() / solvers[baseline]["closed_loop_cost"].get<double>() - 1.0;
    std::printf("%-17s recorded problems: median %.1f us, p99 %.1f us, failures %d; cost gap to %s: median %.2e, "
                "max %.2e; %s / this (closed-loop medians): wall %.1f, CPU %.1f; closed-loop cost gap %+.3f %%\n",
                names[s].c_str(), entry["recorded"]["median_us"].get<double>(), entry["recorded"]["p99_us"].get<double>(),
                entry["recorded"]["failures"].get<int>(), baseline.c_str(), Percentile(gaps, 0.5), Percentile(gaps, 1.0),
                baseline.c_str(), entry["ratio_to_" + baseline].get<double>(),
                entry["cpu_ratio_to_" + baseline].get<double>(), 100.0 * entry["closed_loop_cost_gap_to_" + baseline].get<double>());
  }
  summary["solvers"] = solvers;
  summary["default_solver"] = "gauss-newton-rti";
  summary["median_us"] = solvers["gauss-newton-rti"]["median_us"];
  summary["p99_us"] = solvers["gauss-newton-rti"]["p99_us"];
  summary["ratio_to_" + baseline] = solvers["gauss-newton-rti"]["ratio_to_" + baseline];
  summary["cpu_median_us"] = solvers["gauss-newton-rti"]["cpu_median_us"];
  summary["cpu_p99_us"] = solvers["gauss-newton-rti"]["cpu_p99_us"];
  summary["cpu_ratio_to_" + baseline] = solvers["gauss-newton-rti"]["cpu_ratio_to_" + baseline];

  // 3. Horizon sweep.
  nlohmann::json sweep = nlohmann::json::object();
  for (const char* name : {"gauss-newton-rti", "gauss-newton-rti-dense"}) {
    std::vector<double> log_n, log_t;
    nlohmann::json rows = nlohmann::json::object();
    for (int horizon : {5, 10, 20, 40, 80}) {
      Scene scaled = scene;
      scaled.settings.horizon = horizon;
      TubeMpcProblem sized(scaled.settings);
      const std::unique_ptr<BenchSolver> solver = MakeSolver(name, sized);
      const LoopOutcome loop = RunLoop(*solver, sized, scaled, kLoopRepetitions);
      const double median = Percentile(loop.solve_us, 0.5), p99 = Percentile(loop.solve_us, 0.99);
      const double cpu_median = Percentile(loop.cpu_us, 0.5);
      std::printf("%-22s N = %2d: wall median %.1f us, p99 %.1f us; CPU median %.1f us, p99 %.1f us; failures %d, "
                  "closed-loop cost %.6f\n",
                  name, horizon, median, p99, cpu_median, Percentile(loop.cpu_us, 0.99), loop.failures, loop.cost);
      rows[std::to_string(horizon)] = {{"median_us", median},
                                       {"p99_us", p99},
                                       {"cpu_median_us", cpu_median},
                                       {"cpu_p99_us", Percentile(loop.cpu_us, 0.99)},
                                       {"failures", loop.failures},
                                       {"closed_loop_cost", loop.cost}};
      log_n.push_back(std::log(horizon));
      log_t.push_back(std::log(median));
    }
    // Least-squares slope of log t against log N.
    const double mean_n = std::accumulate(log_n.begin(), log_n.end(), 0.0) / static_cast<double>(log_n.size());
    const double mean_t = std::accumulate(log_t.begin(), log_t.end(), 0.0) / static_cast<double>(log_t.size());
    double num = 0, den = 0;
    for (std::size_t k = 0; k < log_n.size(); ++k) {
      num += (log_n[k] - mean_n) * (log_t[k] - mean_t);
      den += (log_n[k] - mean_n) * (log_n[k] - mean_n);
    }
    const double exponent = num / den;
    const double ratio_40_10 = rows["40"]["median_us"].get<double>() / rows["10"]["median_us"].get<double>();
    std::printf("%-22s fitted exponent (wall median ~ N^k): k = %.2f; N = 40 / N = 10: %.2f\n", name, exponent,
                ratio_40_10);
    rows["exponent"] = exponent;
    rows["ratio_40_to_10"] = ratio_40_10;
    sweep[name] = rows;
  }
  summary["horizon_sweep"] = sweep;
  summary["exponent"] = sweep["gauss-newton-rti"]["exponent"];

  // 4. Presets.
  summary["presets"] = PresetTimings();
  summary["load_after"] = Load();
  std::printf("%s\n", summary.dump().c_str());
  return 0;
}

}  // namespace
}  // namespace wmrlab

int main(int argc, char** argv) { return wmrlab::Main(argc, argv); }

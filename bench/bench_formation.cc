// bench_formation: how the distributed tube MPC (C2 formation-dmpc, paper 001) scales with the
// group: presets/formation-v20.json (a V of 20 unicycles, each wing a chain, on a figure-eight
// sized for it) cut to its first R = 2, 5, 10, 20 robots (a prefix of the V is a V: every robot's
// leader comes before it). Every group is run with the worker pool (threads 2: the robots'
// problems solved in parallel beside the simulation thread) and without it (threads 0: one robot
// after the other), kDuration simulated seconds each, kRepetitions times. Figures: wall time per
// simulated second (median over the repetitions), the controller's solve time per tick (median,
// p99: all robots of one tick), solver failures (ticks where a robot's plan failed rmpc's check,
// so the Kanayama law scaled into the input set drove it: which robot and its lowest solver
// status, rmpc's SolverStatusCodes), the process's CPU time over wall time (above 1: the pool
// really ran robots at the same time), and the exponent of wall time against R (least squares in
// log-log). Then the same groups with paper 001's broadcast (broadcast command: a leader sends
// the [v, ω] it applied) to show where those failures come from. Solves are bit-for-bit the same
// for any thread count (tests/controllers/formation_dmpc_test.cc).
// The last line of output is one JSON object.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "server/scenarios/presets.h"
#include "sim/simulator.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

constexpr int kRepetitions = 3;
constexpr double kDuration = 40.0;  // s simulated
constexpr double kDelta = 0.1;      // s, formation-v20's control interval
constexpr int kGroupSizes[] = {2, 5, 10, 20};

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? 0.0 : values[values.size() / 2];
}

std::string Load() {
  std::ifstream loadavg("/proc/loadavg");
  std::string one, five, fifteen;
  loadavg >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

// formation-v20's first `robots` robots.
nlohmann::json GroupScenario(int robots, int threads, const std::string& broadcast) {
  nlohmann::json scenario = PresetLibrary(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets").Load("formation-v20");
  scenario["name"] = "formation-v" + std::to_string(robots);
  scenario["duration"] = kDuration;
  scenario["controller"]["params"]["threads"] = threads;
  scenario["controller"]["params"]["broadcast"] = broadcast;
  nlohmann::json& list = scenario["plant"]["params"]["robots"];
  list.erase(list.begin() + robots, list.end());
  return scenario;
}

// " r7: 2 ticks, lowest status -1; ..." for the robots that fell back.
std::string FallbackRobots(const nlohmann::json& outputs, int robots) {
  std::string failing;
  for (int k = 0; k < robots; ++k) {
    const std::string suffix = "_r" + std::to_string(k);
    const double fraction = outputs["solver_failed" + suffix]["mean"].get<double>();
    if (fraction <= 0) continue;
    char line[96];
    std::snprintf(line, sizeof line, " r%d: %.0f ticks, lowest status %.0f;", k, fraction * kDuration / kDelta,
                  outputs["solver_status" + suffix]["min"].get<double>());
    failing += line;
  }
  return failing.empty() ? "" : " (fallback:" + failing + ")";
}

// CPU seconds of the whole process so far (every thread): CPU over wall above 1 shows the pool
// really solving in parallel, whatever the machine's load does to the wall time.
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

double LargestFormationError(const nlohmann::json& outputs, int robots) {
  double worst = 0;
  for (int k = 1; k < robots; ++k) worst = std::max(worst, outputs["formation_error_r" + std::to_string(k)]["max"].get<double>());
  return worst;
}

// One group: the figures above, printed and returned as JSON.
nlohmann::json MeasureGroup(int robots, int threads, const std::string& broadcast, int repetitions, double& per_second) {
  std::vector<double> wall, median, p99, cpu_over_wall;
  nlohmann::json metrics;
  for (int repetition = 0; repetition < repetitions; ++repetition) {
    const auto simulation = PrepareRun(GroupScenario(robots, threads, broadcast)).simulation;
    const double cpu_start = ProcessCpuSeconds();
    const RunOutcome outcome = simulation->Run({});
    cpu_over_wall.push_back((ProcessCpuSeconds() - cpu_start) / outcome.wall_seconds);
    metrics = outcome.metrics;
    wall.push_back(outcome.wall_seconds / kDuration);
    median.push_back(metrics["solver"]["solve_us_median"].get<double>());
    p99.push_back(metrics["solver"]["solve_us_p99"].get<double>());
  }
  per_second = Median(wall);
  const nlohmann::json& solver = metrics["solver"];
  const nlohmann::json& outputs = metrics["outputs"];
  std::printf("broadcast %s, threads %d, %2d robots: wall %.2f ms per simulated second; solve per tick median %.1f us, "
              "p99 %.1f us; CPU/wall %.2f; solves %s, failures %s%s; largest formation error %.3f m, closest robots %.3f m\n",
              broadcast.c_str(), threads, robots, 1e3 * per_second, Median(median), Median(p99), Median(cpu_over_wall),
              solver["solves"].dump().c_str(), solver["failures"].dump().c_str(), FallbackRobots(outputs, robots).c_str(),
              LargestFormationError(outputs, robots), outputs["min_distance"]["min"].get<double>());
  return {{"wall_ms_per_simulated_s", 1e3 * per_second},
          {"solve_median_us", Median(median)},
          {"solve_p99_us", Median(p99)},
          {"cpu_over_wall", Median(cpu_over_wall)},
          {"failures", solver["failures"]},
          {"largest_formation_error_m", LargestFormationError(outputs, robots)}};
}

int Main() {
  nlohmann::json summary = {{"bench", "formation"},
                            {"preset", "formation-v20"},
                            {"simulated_s", kDuration},
                            {"machine_threads", std::thread::hardware_concurrency()},
                            {"load_before", Load()}};
  nlohmann::json rows = nlohmann::json::object();
  for (int threads : {2, 0}) {
    std::vector<double> log_r, log_t;
    for (int robots : kGroupSizes) {
      double per_second = 0;
      rows["threads_" + std::to_string(threads)][std::to_string(robots)] =
          MeasureGroup(robots, threads, "reference", kRepetitions, per_second);
      log_r.push_back(std::log(robots));
      log_t.push_back(std::log(per_second));
    }
    const double mean_r = std::accumulate(log_r.begin(), log_r.end(), 0.0) / static_cast<double>(log_r.size());
    const double mean_t = std::accumulate(log_t.begin(), log_t.end(), 0.0) / static_cast<double>(log_t.size());
    double num = 0, den = 0;
    for (std::size_t k = 0; k < log_r.size(); ++k) {
      num += (log_r[k] - mean_r) * (log_t[k] - mean_t);
      den += (log_r[k] - mean_r) * (log_r[k] - mean_r);
    }
    std::printf("threads %d: wall time grows as R^%.2f\n", threads, num / den);
    rows["threads_" + std::to_string(threads)]["exponent"] = num / den;
  }
  // Paper 001's broadcast on the same groups (once each, with the pool): where the failures are.
  nlohmann::json paper = nlohmann::json::object();
  for (int robots : kGroupSizes) {
    double per_second = 0;
    paper[std::to_string(robots)] = MeasureGroup(robots, 2, "command", 1, per_second);
  }
  summary["groups"] = rows;
  summary["broadcast_command"] = paper;
  summary["load_after"] = Load();
  std::printf("%s\n", summary.dump().c_str());
  return 0;
}

}  // namespace
}  // namespace wmrlab

int main() { return wmrlab::Main(); }

// bench_formation: how the distributed tube MPC (C2 formation-dmpc, paper 001) scales with the
// group: presets/formation-five.json's controller and figure-eight reference, with groups of
// R = 2, 5, 10, 16 unicycles (16: the most sim/group_plant.h takes) in a V (robots 1 and 2
// behind-left and behind-right of the lead at 0.5 m, ψ = 5π/6 and 7π/6; robot k ≥ 3 behind robot
// k − 2 the same way, so each wing is a chain),
// each follower starting 0.1 m and 0.1 rad off its slot. Every group is run with the worker pool
// (threads 2: the robots' problems solved in parallel) and without it (threads 0), 20 simulated
// seconds each, kRepetitions times. Figures: wall time per simulated second (median over the
// repetitions), the controller's solve time per tick (median, p99: all robots of one tick), solver
// failures, and the exponent of wall time against R (least squares in log-log). Solves are
// bit-for-bit the same with and without the pool (tests/controllers/formation_dmpc_test.cc).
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

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "server/scenarios/presets.h"
#include "sim/simulator.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

constexpr int kRepetitions = 3;
constexpr double kDuration = 20.0;  // s simulated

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

// formation-five with `robots` robots in the V described above.
nlohmann::json GroupScenario(int robots, int threads) {
  nlohmann::json scenario = PresetLibrary(std::filesystem::path(WMRLAB_SOURCE_DIR) / "presets").Load("formation-five");
  scenario["name"] = "formation-v" + std::to_string(robots);
  scenario["duration"] = kDuration;
  scenario["controller"]["params"]["threads"] = threads;
  const double left = 5.0 * M_PI / 6.0, right = 7.0 * M_PI / 6.0, distance = 0.5;
  std::vector<Eigen::Vector3d> slots = {Eigen::Vector3d(0.0, 0.0, M_PI / 4.0)};
  nlohmann::json list = nlohmann::json::array();
  list.push_back({{"plant", {{"type", "unicycle"}, {"params", {{"initial_pose", {0.0, 0.0, M_PI / 4.0}}}}}}});
  for (int k = 1; k < robots; ++k) {
    const int leader = k <= 2 ? 0 : k - 2;
    const double bearing = k % 2 == 1 ? left : right;
    const Eigen::Vector3d& p = slots[static_cast<std::size_t>(leader)];
    const Eigen::Vector3d slot(p.x() + distance * std::cos(bearing + p.z()), p.y() + distance * std::sin(bearing + p.z()), p.z());
    slots.push_back(slot);
    list.push_back({{"plant",
                     {{"type", "unicycle"},
                      {"params", {{"initial_pose", {slot.x() - 0.1, slot.y(), slot.z() + 0.1}}}}}},
                    {"leader", leader},
                    {"distance", distance},
                    {"bearing", bearing}});
  }
  scenario["plant"]["params"]["robots"] = list;
  return scenario;
}

int Main() {
  nlohmann::json summary = {{"bench", "formation"},
                            {"machine_threads", std::thread::hardware_concurrency()},
                            {"load_before", Load()}};
  nlohmann::json rows = nlohmann::json::object();
  for (int threads : {2, 0}) {
    std::vector<double> log_r, log_t;
    for (int robots : {2, 5, 10, 16}) {
      std::vector<double> wall, median, p99;
      nlohmann::json solver;
      for (int repetition = 0; repetition < kRepetitions; ++repetition) {
        const RunOutcome outcome = PrepareRun(GroupScenario(robots, threads)).simulation->Run({});
        solver = outcome.metrics["solver"];
        wall.push_back(outcome.wall_seconds / kDuration);
        median.push_back(solver["solve_us_median"].get<double>());
        p99.push_back(solver["solve_us_p99"].get<double>());
      }
      const double per_second = Median(wall);
      std::printf("threads %d, %2d robots: wall %.2f ms per simulated second; solve per tick median %.1f us, p99 %.1f us; "
                  "solves %s, failures %s\n",
                  threads, robots, 1e3 * per_second, Median(median), Median(p99), solver["solves"].dump().c_str(),
                  solver["failures"].dump().c_str());
      rows["threads_" + std::to_string(threads)][std::to_string(robots)] = {{"wall_ms_per_simulated_s", 1e3 * per_second},
                                                                            {"solve_median_us", Median(median)},
                                                                            {"solve_p99_us", Median(p99)},
                                                                            {"failures", solver["failures"]}};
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
  summary["groups"] = rows;
  summary["load_after"] = Load();
  std::printf("%s\n", summary.dump().c_str());
  return 0;
}

}  // namespace
}  // namespace wmrlab

int main() { return wmrlab::Main(); }

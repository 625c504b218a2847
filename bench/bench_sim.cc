// bench_sim: how fast the simulation core runs.
//   1. P2 (diffdrive, paper 000 platform) RK4 steps per second at dt = 1 ms through the Plant
//      interface, against a baseline in the same process: the same equations hand-inlined on
//      fixed-size vectors (no virtual calls, no dynamic vectors). The ratio says what the
//      interface costs, whatever the machine's speed.
//   2. The closed-loop real-time factor of the rmpc-cascade preset (1 kHz plant, 10 Hz MPC,
//      1 kHz computed-torque inner loop), without sinks.
// Prints median and p99 over repetitions and ends with one JSON line of the figures.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "sim/catalog.h"
#include "sim/diffdrive_plant.h"
#include "sim/integrator.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/presets.h"

namespace {

using Clock = std::chrono::steady_clock;

struct Stats {
  double median = 0, p99 = 0;
};

Stats Summarise(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  auto at = [&](double f) {
    return values[std::min(values.size() - 1, static_cast<std::size_t>(std::ceil(f * static_cast<double>(values.size())) - 1))];
  };
  return {at(0.5), at(0.99)};
}

// Steps per second of the Plant-interface RK4 loop.
double InterfaceStepsPerSecond(const wmrlab::Plant& plant, int steps) {
  Eigen::VectorXd x = plant.InitialState();
  const Eigen::VectorXd u = Eigen::Vector2d(0.3, 0.2);
  wmrlab::PlantDisturbance disturbance;
  wmrlab::Rk4Workspace w;
  w.Resize(x.size());
  auto f = [&](double t, const Eigen::VectorXd& s, Eigen::VectorXd& dx) {
    disturbance.torque = {std::sin(t / 20), 2 * std::sin(t / 20)};
    plant.Derivative(t, s, u, disturbance, dx);
  };
  const auto start = Clock::now();
  for (int k = 0; k < steps; ++k) wmrlab::Rk4Step(f, k * 1e-3, 1e-3, x, w);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!std::isfinite(x.sum())) std::printf("non-finite state\n");
  return steps / seconds;
}

// The same model hand-inlined on fixed-size vectors: the baseline.
double InlineStepsPerSecond(const wmrlab::DiffDriveModel& m, int steps) {
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  const Eigen::Vector2d inertia = m.Inertia();
  const double r = m.r, b = m.b, mcd = m.m_c * m.d;
  auto f = [&](double t, const Vec5& s) {
    const double dR = std::sin(t / 20), dL = 2 * std::sin(t / 20);
    const double tR = 0.3 - dR, tL = 0.2 - dL;
    Vec5 dx;
    dx << s[3] * std::cos(s[2]), s[3] * std::sin(s[2]), s[4], ((tR + tL) / r + mcd * s[4] * s[4]) / inertia[0],
        (b * (tR - tL) / r - mcd * s[4] * s[3]) / inertia[1];
    return dx;
  };
  Vec5 x = Vec5::Zero();
  const double dt = 1e-3;
  const auto start = Clock::now();
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const Vec5 k1 = f(t, x), k2 = f(t + dt / 2, x + dt / 2 * k1), k3 = f(t + dt / 2, x + dt / 2 * k2),
               k4 = f(t + dt, x + dt * k3);
    x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!std::isfinite(x.sum())) std::printf("non-finite state\n");
  return steps / seconds;
}

}  // namespace

int main() {
  const auto* entry = wmrlab::Plants().Find("diffdrive");
  wmrlab::ValidationIssues issues;
  const auto plant = entry->make(entry->schema.Resolve(nullptr, "/plant/params", issues));
  const auto& diffdrive = dynamic_cast<const wmrlab::DiffDrivePlant&>(*plant);

  constexpr int kSteps = 2'000'000, kRepeats = 9;
  std::vector<double> interface_rates, inline_rates;
  for (int i = 0; i < kRepeats; ++i) {
    interface_rates.push_back(InterfaceStepsPerSecond(diffdrive, kSteps));
    inline_rates.push_back(InlineStepsPerSecond(diffdrive.model(), kSteps));
  }
  const Stats ours = Summarise(interface_rates), baseline = Summarise(inline_rates);
  // For a rate the tail that matters is the slow one: with 9 repetitions the p99 is the slowest.
  const double slowest = *std::min_element(interface_rates.begin(), interface_rates.end());
  std::printf("P2 RK4 dt=1ms, Plant interface: median %.2f M steps/s, p99 (slowest) %.2f M steps/s\n",
              ours.median / 1e6, slowest / 1e6);
  std::printf("P2 RK4 dt=1ms, hand-inlined baseline: median %.2f M steps/s\n", baseline.median / 1e6);
  std::printf("interface / baseline: %.2f\n", ours.median / baseline.median);

  // Closed loop: the rmpc-cascade preset without sinks with each outer solver: the Gauss-Newton
  // real-time iteration (as shipped) and NLopt's SLSQP.
  const nlohmann::json preset = wmrlab::PresetLibrary(wmrlab::FindPresetsDirectory()).Load("rmpc-cascade");
  auto realtime_factors_of = [](const nlohmann::json& scenario_json, double& simulated) {
    std::vector<double> factors;
    for (int i = 0; i < 5; ++i) {
      auto simulation = wmrlab::PrepareRun(scenario_json).simulation;
      const wmrlab::RunOutcome outcome = simulation->Run({});
      if (outcome.status != wmrlab::RunStatus::kFinished) std::printf("run ended %s\n", wmrlab::ToString(outcome.status));
      simulated = outcome.end_time;
      factors.push_back(outcome.end_time / outcome.wall_seconds);
    }
    return factors;
  };
  double simulated = 0;
  nlohmann::json slsqp_preset = preset, rti_preset = preset;
  slsqp_preset["controller"]["params"]["outer"]["params"]["solver"] = "nlopt";
  rti_preset["controller"]["params"]["outer"]["params"]["solver"] = "gauss-newton-rti";
  const std::vector<double> slsqp_factors = realtime_factors_of(slsqp_preset, simulated);
  const std::vector<double> rti_factors = realtime_factors_of(rti_preset, simulated);
  const Stats rtf = Summarise(slsqp_factors), rti_rtf = Summarise(rti_factors);
  const double rtf_min = *std::min_element(slsqp_factors.begin(), slsqp_factors.end());
  const double rti_min = *std::min_element(rti_factors.begin(), rti_factors.end());
  std::printf("rmpc-cascade closed loop (%.0f s simulated, no sinks), Gauss-Newton RTI outer (as shipped): median %.0fx "
              "real time, slowest %.0fx\n",
              simulated, rti_rtf.median, rti_min);
  std::printf("rmpc-cascade closed loop, NLopt SLSQP outer: median %.0fx real time, slowest %.0fx (RTI / SLSQP %.1f)\n",
              rtf.median, rtf_min, rti_rtf.median / rtf.median);

  nlohmann::json figures = {{"bench", "sim"},
                            {"p2_rk4_steps_per_s_median", ours.median},
                            {"p2_rk4_steps_per_s_p99_slowest", slowest},
                            {"p2_rk4_inline_baseline_steps_per_s_median", baseline.median},
                            {"interface_to_baseline_ratio", ours.median / baseline.median},
                            {"rmpc_cascade_realtime_factor_median", rti_rtf.median},
                            {"rmpc_cascade_realtime_factor_min", rti_min},
                            {"rmpc_cascade_slsqp_realtime_factor_median", rtf.median},
                            {"rmpc_cascade_slsqp_realtime_factor_min", rtf_min}};
  std::printf("%s\n", figures.dump().c_str());
  return 0;
}

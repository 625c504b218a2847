#pragma once
// Run metrics of docs/models.md, accumulated incrementally at every integration step (not only at
// the recorded samples), so they do not depend on the record rate.
//
// Per error channel e (x_e, y_e, θ_e and the position error ‖[x_e, y_e]‖), over duration T:
//   e_max = max|e|,  mean ē = ∫e dt / T (paper 003 eq. 21),  s_e² = ∫e² dt / T (eq. 22's s²),
//   RMS = √(s_e²),  IAE = ∫|e| dt,  ISE = ∫e² dt,  ITAE = ∫t|e| dt,  final = e(T),
//   settling_time = first time after which |e| stays within `settling_band`.
// Inputs u: effort ∫uᵀu dt, chattering L²(τ) = ∫(u − ū)ᵀ(u − ū) dt / T (paper 003), per-channel
// peak |u|. Solver: solve-time median / p99 / max, failures, fallbacks, largest violation.
// Constraint violations: count of ticks where a controller reported violation > tolerance.
// Outputs (a plant's Outputs() and a controller's diagnostics, by name): min, max, mean = ∫y dt / T,
// rms = √(∫y² dt / T) and final, under "outputs" (absent when none were declared); with a
// start_time option also their from_start {min, max, mean, rms} over t >= start_time, and each
// input's from_start {mean, chattering_l2} (with the sum over inputs at the top level).
// Integrals use the rectangle rule at the integration step dt (dt ≤ 1 ms in practice).
//
// Options (MetricOptions, the scenario's "metric_options"): start_time t₀ > 0 adds, per error
// channel, "from_start": {start_time, e_max, mean, s2, rms} over t ≥ t₀ (mean and s2 divide by
// T − t₀), so a start transient does not decide e_max. sample_period h > 0 adds "sample_sums":
// {sample_period, mean = Σ_k e_k / T, s2 = Σ_k e_k² / T} with k over samples h apart and T in
// seconds — paper 003's eqs. 21-22 read literally (a sum over samples divided by a time), which is
// the time average divided by h; computed as ∫e dt / (h T), exact for h = dt with the rectangle
// rule. Both blocks nest (from_start carries its own sample_sums).

#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/controller.h"
#include "sim/run_settings.h"

namespace wmrlab {

class MetricsAccumulator {
 public:
  MetricsAccumulator(std::vector<std::string> error_names, std::vector<std::string> input_names,
                     std::vector<double> settling_bands, MetricOptions options = {});

  void AddStep(double t, double dt, std::span<const double> errors, std::span<const double> inputs);
  void AddSolve(const SolverReport& report);
  // Names the values AddOutputs will receive, in order (call before the first AddOutputs).
  void DeclareOutputs(std::vector<std::string> names);
  // `t` is the step's time, for the outputs' from_start window (MetricOptions::start_time).
  void AddOutputs(double t, double dt, std::span<const double> values);
  // The metrics as JSON: {"errors": {name: {...}}, "inputs": {...}, "solver": {...}}. A channel
  // that saw no data reports 0; a value that is not finite (a diverging run's effort can
  // overflow) is written as null, so the JSON is always writable and never carries NaN/Inf.
  nlohmann::json Finish() const;

 private:
  struct ErrorChannel {
    std::string name;
    double band = 0;
    double max_abs = 0, sum = 0, sum_sq = 0, iae = 0, itae = 0, last = 0;
    double late_max_abs = 0, late_sum = 0, late_sum_sq = 0;  // over t >= options_.start_time
    double last_outside = 0;  // last time |e| > band
    bool ever_outside = false;
  };
  struct InputChannel {
    std::string name;
    double sum = 0, sum_sq = 0, peak = 0;
    double late_sum = 0, late_sum_sq = 0;  // over t >= options_.start_time
  };
  std::vector<ErrorChannel> errors_;
  std::vector<InputChannel> inputs_;
  struct OutputChannel {
    std::string name;
    double min = 0, max = 0, sum = 0, sum_sq = 0, last = 0, time = 0;
    bool seen = false;
    double late_min = 0, late_max = 0, late_sum = 0, late_sum_sq = 0, late_time = 0;  // t >= start_time
    bool late_seen = false;
  };
  std::vector<OutputChannel> outputs_;
  MetricOptions options_;
  double duration_ = 0, late_duration_ = 0;
  double first_t_ = 0;
  bool started_ = false;
  std::vector<double> solve_times_us_;
  int solves_ = 0, solver_failures_ = 0, fallbacks_ = 0, violations_ = 0;
  double max_violation_ = 0;
  double total_iterations_ = 0;
};

}  // namespace wmrlab

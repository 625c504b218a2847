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
// rms = √(∫y² dt / T) and final, under "outputs" (absent when none were declared).
// Integrals use the rectangle rule at the integration step dt (dt ≤ 1 ms in practice).

#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/controller.h"

namespace wmrlab {

class MetricsAccumulator {
 public:
  MetricsAccumulator(std::vector<std::string> error_names, std::vector<std::string> input_names,
                     std::vector<double> settling_bands);

  void AddStep(double t, double dt, std::span<const double> errors, std::span<const double> inputs);
  void AddSolve(const SolverReport& report);
  // Names the values AddOutputs will receive, in order (call before the first AddOutputs).
  void DeclareOutputs(std::vector<std::string> names);
  void AddOutputs(double dt, std::span<const double> values);
  // The metrics as JSON: {"errors": {name: {...}}, "inputs": {...}, "solver": {...}}. A channel
  // that saw no data reports 0; a value that is not finite (a diverging run's effort can
  // overflow) is written as null, so the JSON is always writable and never carries NaN/Inf.
  nlohmann::json Finish() const;

 private:
  struct ErrorChannel {
    std::string name;
    double band = 0;
    double max_abs = 0, sum = 0, sum_sq = 0, iae = 0, itae = 0, last = 0;
    double last_outside = 0;  // last time |e| > band
    bool ever_outside = false;
  };
  struct InputChannel {
    std::string name;
    double sum = 0, sum_sq = 0, peak = 0;
  };
  std::vector<ErrorChannel> errors_;
  std::vector<InputChannel> inputs_;
  struct OutputChannel {
    std::string name;
    double min = 0, max = 0, sum = 0, sum_sq = 0, last = 0, time = 0;
    bool seen = false;
  };
  std::vector<OutputChannel> outputs_;
  double duration_ = 0;
  double first_t_ = 0;
  bool started_ = false;
  std::vector<double> solve_times_us_;
  int solves_ = 0, solver_failures_ = 0, fallbacks_ = 0, violations_ = 0;
  double max_violation_ = 0;
  double total_iterations_ = 0;
};

}  // namespace wmrlab

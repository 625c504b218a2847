#include "sim/metrics.h"

#include <algorithm>
#include <cmath>

namespace wmrlab {

namespace {
// A metric of a diverged run may be NaN or ±Inf: it stays that number here, and every writer of
// JSON text (server/common/json_output.h) turns it into the string "NaN" / "Infinity" / "-Infinity",
// so that a reader can tell "not finite" from "absent" (null would say neither).
nlohmann::json MetricValue(double value) { return nlohmann::json(value); }

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t index =
      std::min(values.size() - 1, static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(values.size())) - 1));
  return values[index];
}
}  // namespace

MetricsAccumulator::MetricsAccumulator(std::vector<std::string> error_names, std::vector<std::string> input_names,
                                       std::vector<double> settling_bands, MetricOptions options)
    : options_(options) {
  for (std::size_t i = 0; i < error_names.size(); ++i) {
    ErrorChannel channel;
    channel.name = std::move(error_names[i]);
    channel.band = i < settling_bands.size() ? settling_bands[i] : 0.05;
    errors_.push_back(std::move(channel));
  }
  for (auto& name : input_names) {
    InputChannel channel;
    channel.name = std::move(name);
    inputs_.push_back(std::move(channel));
  }
}

void MetricsAccumulator::AddStep(double t, double dt, std::span<const double> errors, std::span<const double> inputs) {
  if (!started_) {
    first_t_ = t;
    started_ = true;
  }
  // Measured from first to last time rather than summed, so 20 000 steps of 1 ms make 20 s exactly.
  duration_ = t + dt - first_t_;
  const double elapsed = t - first_t_;
  const bool late = options_.start_time > 0 && elapsed >= options_.start_time - 1e-9 * dt;
  if (late) late_duration_ += dt;
  const std::size_t n_errors = std::min(errors.size(), errors_.size());
  for (std::size_t i = 0; i < n_errors; ++i) {
    ErrorChannel& c = errors_[i];
    const double e = errors[i], magnitude = std::fabs(e);
    c.max_abs = std::max(c.max_abs, magnitude);
    c.sum += e * dt;
    c.sum_sq += e * e * dt;
    c.iae += magnitude * dt;
    c.itae += elapsed * magnitude * dt;
    c.last = e;
    if (late) {
      c.late_max_abs = std::max(c.late_max_abs, magnitude);
      c.late_sum += e * dt;
      c.late_sum_sq += e * e * dt;
    }
    if (magnitude > c.band) {
      c.last_outside = elapsed;
      c.ever_outside = true;
    }
  }
  const std::size_t n_inputs = std::min(inputs.size(), inputs_.size());
  for (std::size_t i = 0; i < n_inputs; ++i) {
    InputChannel& c = inputs_[i];
    c.sum += inputs[i] * dt;
    c.sum_sq += inputs[i] * inputs[i] * dt;
    c.peak = std::max(c.peak, std::fabs(inputs[i]));
    if (late) {
      c.late_sum += inputs[i] * dt;
      c.late_sum_sq += inputs[i] * inputs[i] * dt;
    }
  }
}

void MetricsAccumulator::AddSolve(const SolverReport& report) {
  if (!report.present) return;
  ++solves_;
  solve_times_us_.push_back(report.solve_time_us);
  total_iterations_ += report.iterations;
  if (report.failed) ++solver_failures_;
  if (report.used_fallback) ++fallbacks_;
  if (report.violation > 1e-6) ++violations_;
  max_violation_ = std::max(max_violation_, report.violation);
}

void MetricsAccumulator::DeclareOutputs(std::vector<std::string> names) {
  outputs_.clear();
  for (auto& name : names) {
    OutputChannel channel;
    channel.name = std::move(name);
    outputs_.push_back(std::move(channel));
  }
}

void MetricsAccumulator::AddOutputs(double t, double dt, std::span<const double> values) {
  const std::size_t n = std::min(values.size(), outputs_.size());
  const bool late = options_.start_time > 0 && t - first_t_ >= options_.start_time - 1e-9 * dt;
  for (std::size_t i = 0; i < n; ++i) {
    OutputChannel& c = outputs_[i];
    const double y = values[i];
    c.min = c.seen ? std::min(c.min, y) : y;
    c.max = c.seen ? std::max(c.max, y) : y;
    c.seen = true;
    c.sum += y * dt;
    c.sum_sq += y * y * dt;
    c.time += dt;
    c.last = y;
    if (late) {
      c.late_min = c.late_seen ? std::min(c.late_min, y) : y;
      c.late_max = c.late_seen ? std::max(c.late_max, y) : y;
      c.late_seen = true;
      c.late_sum += y * dt;
      c.late_sum_sq += y * y * dt;
      c.late_time += dt;
    }
  }
}

nlohmann::json MetricsAccumulator::Finish() const {
  const double T = duration_;
  nlohmann::json errors = nlohmann::json::object();
  for (const auto& c : errors_) {
    const double mean = T > 0 ? c.sum / T : 0.0;
    const double mean_square = T > 0 ? c.sum_sq / T : 0.0;
    errors[c.name] = {
        {"e_max", MetricValue(c.max_abs)},
        {"mean", MetricValue(mean)},
        {"s2", MetricValue(mean_square)},
        {"rms", MetricValue(std::sqrt(mean_square))},
        {"iae", MetricValue(c.iae)},
        {"ise", MetricValue(c.sum_sq)},
        {"itae", MetricValue(c.itae)},
        {"final", MetricValue(c.last)},
        {"settling_band", MetricValue(c.band)},
        // Time after which |e| stayed inside the band; null when it was outside at the end.
        {"settling_time", std::fabs(c.last) > c.band ? nlohmann::json(nullptr)
                                                      : MetricValue(c.ever_outside ? c.last_outside : 0.0)},
    };
    // Σ_k e_k / T over samples h apart = (∫e dt / h) / T: the time integral counts each sample dt/h times.
    const double h = options_.sample_period;
    const auto sample_sums = [h](double integral, double integral_sq, double window) {
      return nlohmann::json{{"sample_period", MetricValue(h)},
                            {"mean", MetricValue(window > 0 ? integral / h / window : 0.0)},
                            {"s2", MetricValue(window > 0 ? integral_sq / h / window : 0.0)}};
    };
    if (h > 0) errors[c.name]["sample_sums"] = sample_sums(c.sum, c.sum_sq, T);
    if (options_.start_time > 0) {
      const double W = late_duration_;
      const double late_mean_square = W > 0 ? c.late_sum_sq / W : 0.0;
      nlohmann::json window = {{"start_time", MetricValue(options_.start_time)},
                               {"duration", MetricValue(W)},
                               {"e_max", MetricValue(c.late_max_abs)},
                               {"mean", MetricValue(W > 0 ? c.late_sum / W : 0.0)},
                               {"s2", MetricValue(late_mean_square)},
                               {"rms", MetricValue(std::sqrt(late_mean_square))}};
      if (h > 0) window["sample_sums"] = sample_sums(c.late_sum, c.late_sum_sq, W);
      errors[c.name]["from_start"] = std::move(window);
    }
  }
  nlohmann::json inputs = nlohmann::json::object();
  double effort = 0, chattering = 0, late_chattering = 0;
  for (const auto& c : inputs_) {
    const double mean = T > 0 ? c.sum / T : 0.0;
    // ∫(u − ū)² dt / T = mean of u² − ū²; clamp the rounding that can make it slightly negative.
    const double variance = T > 0 ? std::max(0.0, c.sum_sq / T - mean * mean) : 0.0;
    effort += c.sum_sq;
    chattering += variance;
    inputs[c.name] = {{"mean", MetricValue(mean)}, {"peak", MetricValue(c.peak)}, {"effort", MetricValue(c.sum_sq)},
                      {"chattering_l2", MetricValue(variance)}};
    if (options_.start_time > 0) {
      const double W = late_duration_;
      const double late_mean = W > 0 ? c.late_sum / W : 0.0;
      const double late_variance = W > 0 ? std::max(0.0, c.late_sum_sq / W - late_mean * late_mean) : 0.0;
      late_chattering += late_variance;
      inputs[c.name]["from_start"] = {{"start_time", MetricValue(options_.start_time)},
                                      {"mean", MetricValue(late_mean)},
                                      {"chattering_l2", MetricValue(late_variance)}};
    }
  }
  nlohmann::json out = {{"duration", MetricValue(T)},
                        {"errors", std::move(errors)},
                        {"inputs", std::move(inputs)},
                        {"effort", MetricValue(effort)},
                        {"chattering_l2", MetricValue(chattering)}};
  if (options_.start_time > 0)
    out["from_start"] = {{"start_time", MetricValue(options_.start_time)}, {"chattering_l2", MetricValue(late_chattering)}};
  if (!outputs_.empty()) {
    nlohmann::json outputs = nlohmann::json::object();
    for (const auto& c : outputs_) {
      const double mean = c.time > 0 ? c.sum / c.time : c.last;
      const double mean_square = c.time > 0 ? c.sum_sq / c.time : c.last * c.last;
      outputs[c.name] = {{"min", MetricValue(c.min)}, {"max", MetricValue(c.max)}, {"mean", MetricValue(mean)},
                         {"rms", MetricValue(std::sqrt(mean_square))}, {"final", MetricValue(c.last)}};
      if (options_.start_time > 0) {
        const double W = c.late_time;
        outputs[c.name]["from_start"] = {{"start_time", MetricValue(options_.start_time)},
                                         {"min", MetricValue(c.late_min)},
                                         {"max", MetricValue(c.late_max)},
                                         {"mean", MetricValue(W > 0 ? c.late_sum / W : c.last)},
                                         {"rms", MetricValue(std::sqrt(W > 0 ? c.late_sum_sq / W : c.last * c.last))}};
      }
    }
    out["outputs"] = std::move(outputs);
  }
  if (solves_ > 0) {
    out["solver"] = {{"solves", solves_},
                     {"failures", solver_failures_},
                     {"fallbacks", fallbacks_},
                     {"constraint_violations", violations_},
                     {"max_violation", MetricValue(max_violation_)},
                     {"mean_iterations", MetricValue(total_iterations_ / solves_)},
                     {"solve_us_median", MetricValue(Percentile(solve_times_us_, 0.5))},
                     {"solve_us_p99", MetricValue(Percentile(solve_times_us_, 0.99))},
                     {"solve_us_max", MetricValue(Percentile(solve_times_us_, 1.0))}};
  }
  return out;
}

}  // namespace wmrlab

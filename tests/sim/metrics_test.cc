#include "sim/metrics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

TEST(Metrics, IntegratesErrorStatisticsOverTheRun) {
  MetricsAccumulator metrics({"e"}, {"u0"}, {0.1});
  // e(t) = 1 − t on [0, 1] sampled at dt = 1e-4; u alternates ±2 (chattering) around 1.
  const double dt = 1e-4;
  const int steps = 10000;
  for (int k = 0; k <= steps; ++k) {
    const double t = k * dt;
    const double e[] = {1.0 - t};
    const double u[] = {1.0 + ((k % 2) ? 2.0 : -2.0)};
    metrics.AddStep(t, k < steps ? dt : 0.0, e, u);
  }
  const nlohmann::json m = metrics.Finish();
  const auto& e = m["errors"]["e"];
  EXPECT_NEAR(m["duration"].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(e["e_max"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(e["mean"].get<double>(), 0.5, 1e-3);       // ∫(1 − t) dt
  EXPECT_NEAR(e["s2"].get<double>(), 1.0 / 3.0, 1e-3);   // ∫(1 − t)² dt
  EXPECT_NEAR(e["rms"].get<double>(), std::sqrt(1.0 / 3.0), 1e-3);
  EXPECT_NEAR(e["iae"].get<double>(), 0.5, 1e-3);
  EXPECT_NEAR(e["itae"].get<double>(), 1.0 / 6.0, 1e-3);  // ∫t(1 − t) dt
  EXPECT_NEAR(e["final"].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(e["settling_time"].get<double>(), 0.9, 1e-3);  // |e| ≤ 0.1 from t = 0.9 on
  const auto& u = m["inputs"]["u0"];
  EXPECT_NEAR(u["mean"].get<double>(), 1.0, 1e-3);
  EXPECT_NEAR(u["chattering_l2"].get<double>(), 4.0, 1e-2);  // (u − ū)² = 4 at every step
  EXPECT_NEAR(u["peak"].get<double>(), 3.0, 1e-12);
  EXPECT_FALSE(m.contains("solver"));
}

// Issue 16 (paper 003): e_max after a start transient, and the Σ/T reading of mean and s².
TEST(Metrics, StartTimeWindowAndSampleSumsReadings) {
  MetricOptions options;
  options.start_time = 0.5;
  options.sample_period = 1e-3;
  MetricsAccumulator metrics({"e"}, {}, {0.1}, options);
  metrics.DeclareOutputs({"y"});
  // e = 1 − t on [0, 1] at dt = 1e-3: over t ≥ 0.5 it is at most 0.5, its mean 0.25.
  const double dt = 1e-3;
  const int steps = 1000;
  for (int k = 0; k < steps; ++k) {
    const double e[] = {1.0 - k * dt};
    metrics.AddStep(k * dt, dt, e, {});
    metrics.AddOutputs(k * dt, dt, e);
  }
  const nlohmann::json m = metrics.Finish();
  const auto& e = m["errors"]["e"];
  EXPECT_NEAR(e["e_max"].get<double>(), 1.0, 1e-12);
  const auto& late = e["from_start"];
  EXPECT_NEAR(late["start_time"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(late["duration"].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(late["e_max"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(late["mean"].get<double>(), 0.25, 1e-3);
  EXPECT_NEAR(late["s2"].get<double>(), 1.0 / 12.0, 1e-3);  // ∫ over [0, 0.5] of s² ds / 0.5
  // Σ_k e_k / T with 1000 samples over 1 s: 1000 × the time average.
  double sum = 0, sum_sq = 0;
  for (int k = 0; k < steps; ++k) sum += 1.0 - k * dt, sum_sq += (1.0 - k * dt) * (1.0 - k * dt);
  EXPECT_NEAR(e["sample_sums"]["mean"].get<double>(), sum / 1.0, 1e-9);
  EXPECT_NEAR(e["sample_sums"]["s2"].get<double>(), sum_sq / 1.0, 1e-9);
  EXPECT_NEAR(late["sample_sums"]["mean"].get<double>(), 1000.0 * late["mean"].get<double>(), 1e-9);
  const auto& y = m["outputs"]["y"];
  EXPECT_NEAR(y["max"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(y["from_start"]["max"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(y["from_start"]["mean"].get<double>(), 0.25, 1e-3);
}

TEST(Metrics, NoOptionsNoExtraBlocks) {
  MetricsAccumulator metrics({"e"}, {}, {0.1});
  const double e[] = {1.0};
  metrics.AddStep(0.0, 1e-3, e, {});
  const nlohmann::json m = metrics.Finish();
  EXPECT_FALSE(m["errors"]["e"].contains("from_start"));
  EXPECT_FALSE(m["errors"]["e"].contains("sample_sums"));
}

TEST(Metrics, UnsettledChannelHasNoSettlingTime) {
  MetricsAccumulator metrics({"e"}, {}, {0.1});
  const double e[] = {1.0};
  metrics.AddStep(0.0, 0.1, e, {});
  metrics.AddStep(0.1, 0.0, e, {});
  EXPECT_TRUE(metrics.Finish()["errors"]["e"]["settling_time"].is_null());
}

TEST(Metrics, SummarisesSolverReports) {
  MetricsAccumulator metrics({}, {}, {});
  for (int i = 1; i <= 100; ++i) {
    SolverReport report;
    report.present = true;
    report.solve_time_us = i;
    report.iterations = 4;
    report.failed = (i % 25 == 0);
    report.violation = i == 50 ? 0.2 : 0.0;
    metrics.AddSolve(report);
  }
  const nlohmann::json s = metrics.Finish()["solver"];
  EXPECT_EQ(s["solves"], 100);
  EXPECT_EQ(s["failures"], 4);
  EXPECT_EQ(s["constraint_violations"], 1);
  EXPECT_DOUBLE_EQ(s["max_violation"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(s["solve_us_median"].get<double>(), 50.0);
  EXPECT_DOUBLE_EQ(s["solve_us_p99"].get<double>(), 99.0);
  EXPECT_DOUBLE_EQ(s["solve_us_max"].get<double>(), 100.0);
}

TEST(Metrics, SummarisesDeclaredOutputs) {
  MetricsAccumulator metrics({"e"}, {"u0"}, {0.1});
  metrics.DeclareOutputs({"distance", "flag"});
  // distance(t) = 2 + sin(2πt) on [0, 1]; flag is 1 on the second half only.
  const double dt = 1e-4;
  const int steps = 10000;
  for (int k = 0; k <= steps; ++k) {
    const double t = k * dt;
    const double outputs[] = {2.0 + std::sin(2 * M_PI * t), t >= 0.5 ? 1.0 : 0.0};
    metrics.AddOutputs(t, k < steps ? dt : 0.0, outputs);
  }
  const nlohmann::json m = metrics.Finish();
  const auto& distance = m["outputs"]["distance"];
  EXPECT_NEAR(distance["min"].get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(distance["max"].get<double>(), 3.0, 1e-6);
  EXPECT_NEAR(distance["mean"].get<double>(), 2.0, 1e-6);
  EXPECT_NEAR(distance["rms"].get<double>(), std::sqrt(4.5), 1e-6);  // mean of 4 + 4 sin + sin²
  EXPECT_NEAR(distance["final"].get<double>(), 2.0, 1e-9);
  const auto& flag = m["outputs"]["flag"];
  EXPECT_EQ(flag["min"].get<double>(), 0.0);
  EXPECT_EQ(flag["max"].get<double>(), 1.0);
  EXPECT_NEAR(flag["mean"].get<double>(), 0.5, 1e-3);
  // Without declared outputs there is no "outputs" section.
  EXPECT_FALSE(MetricsAccumulator({"e"}, {"u0"}, {0.1}).Finish().contains("outputs"));
}

}  // namespace
}  // namespace wmrlab

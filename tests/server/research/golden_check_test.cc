// The tolerance check of a run against its baseline: absolute, relative and time tolerances, the
// first violation per channel, runs that end early, metrics.

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "server/research/golden_check.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

Series MakeSeries(const std::vector<double>& t, const std::vector<double>& x) {
  Series series;
  series.channels = {"t", "x"};
  series.columns = {t, x};
  series.total_samples = static_cast<std::int64_t>(t.size());
  return series;
}

RunRecord MakeRun(std::int64_t id, json metrics = json::object()) {
  RunRecord run;
  run.id = id;
  run.channels = {"t", "x"};
  run.status = "finished";
  run.metrics = std::move(metrics);
  return run;
}

CheckSpec Spec(const json& body) {
  ValidationIssues issues;
  CheckSpec spec = ParseCheckSpec(body, issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return spec;
}

std::vector<double> Times(int n, double dt) {
  std::vector<double> t;
  for (int i = 0; i < n; ++i) t.push_back(i * dt);
  return t;
}

std::vector<double> Sine(const std::vector<double>& t, double shift = 0, double gain = 1) {
  std::vector<double> x;
  for (double v : t) x.push_back(gain * std::sin(v - shift));
  return x;
}

TEST(GoldenCheckTest, IdenticalSeriesPass) {
  const auto t = Times(101, 0.1);
  const json report = CheckRun(Spec(json::object()), MakeRun(2), MakeSeries(t, Sine(t)), MakeRun(1), MakeSeries(t, Sine(t)));
  EXPECT_TRUE(report["pass"]) << report.dump();
  EXPECT_EQ(report["channels"][0]["compared"], 101);
}

TEST(GoldenCheckTest, AbsoluteAndRelativeTolerancesAndTheFirstViolation) {
  const auto t = Times(101, 0.1);
  auto shifted = Sine(t);
  for (std::size_t i = 50; i < shifted.size(); ++i) shifted[i] += 0.01;  // from t = 5 s
  const json tight = CheckRun(Spec({{"channels", {{"x", {{"abs", 0.005}, {"rel", 0.0}}}}}}), MakeRun(2),
                              MakeSeries(t, shifted), MakeRun(1), MakeSeries(t, Sine(t)));
  EXPECT_FALSE(tight["pass"]);
  EXPECT_EQ(tight["failed_channels"], json::array({"x"}));
  EXPECT_NEAR(tight["channels"][0]["first_violation"]["t"].get<double>(), 5.0, 1e-12);
  EXPECT_NEAR(tight["channels"][0]["max_error"].get<double>(), 0.01, 1e-12);
  const json loose = CheckRun(Spec({{"channels", {{"x", {{"abs", 0.02}}}}}}), MakeRun(2), MakeSeries(t, shifted),
                              MakeRun(1), MakeSeries(t, Sine(t)));
  EXPECT_TRUE(loose["pass"]) << loose.dump();
  // rel: 2 % of |baseline| (|sin| up to 1) admits 0.01 only where |sin| >= 0.5.
  const json relative = CheckRun(Spec({{"channels", {{"x", {{"abs", 0.0}, {"rel", 0.02}}}}}}), MakeRun(2),
                                 MakeSeries(t, shifted), MakeRun(1), MakeSeries(t, Sine(t)));
  EXPECT_FALSE(relative["pass"]);
  const double first = relative["channels"][0]["first_violation"]["t"];
  EXPECT_GT(first, 5.0);
  EXPECT_LT(std::abs(std::sin(first)), 0.5);
}

TEST(GoldenCheckTest, ATimeToleranceAdmitsASmallDelay) {
  const auto t = Times(1001, 0.01);
  // A ramp from t = 1 s, and the same ramp 50 ms late.
  auto ramp = [&](double delay) {
    std::vector<double> x;
    for (double v : t) x.push_back(std::max(0.0, v - 1.0 - delay));
    return x;
  };
  const auto delayed = ramp(0.05);
  const json strict = CheckRun(Spec({{"default", {{"abs", 1e-3}, {"rel", 0.0}}}}), MakeRun(2), MakeSeries(t, delayed),
                               MakeRun(1), MakeSeries(t, ramp(0)));
  EXPECT_FALSE(strict["pass"]);
  EXPECT_NEAR(strict["channels"][0]["first_violation"]["t"].get<double>(), 1.01, 1e-9);
  const json tolerant = CheckRun(Spec({{"default", {{"abs", 1e-3}, {"rel", 0.0}, {"time", 0.06}}}}), MakeRun(2),
                                 MakeSeries(t, delayed), MakeRun(1), MakeSeries(t, ramp(0)));
  EXPECT_TRUE(tolerant["pass"]) << tolerant["channels"][0].dump();
}

TEST(GoldenCheckTest, ARunThatEndsEarlyFailsAtItsEnd) {
  const auto t = Times(101, 0.1);
  const std::vector<double> short_t(t.begin(), t.begin() + 40);
  const json report =
      CheckRun(Spec(json::object()), MakeRun(2), MakeSeries(short_t, Sine(short_t)), MakeRun(1), MakeSeries(t, Sine(t)));
  EXPECT_FALSE(report["pass"]);
  EXPECT_EQ(report["channels"][0]["first_violation"]["reason"], "ended");
  EXPECT_NEAR(report["channels"][0]["first_violation"]["t"].get<double>(), 3.9, 1e-12);
}

TEST(GoldenCheckTest, MetricsWithTolerancesAndWallClockOnesSkipped) {
  const json base = {{"errors", {{"x_e", {{"itae", 1.0}}}}}, {"solver", {{"solve_us_median", 10.0}}}};
  const json run = {{"errors", {{"x_e", {{"itae", 1.05}}}}}, {"solver", {{"solve_us_median", 99.0}}}};
  const auto t = Times(3, 1);
  const Series series = MakeSeries(t, {0, 0, 0});
  const json strict = CheckRun(Spec(json::object()), MakeRun(2, run), series, MakeRun(1, base), series);
  EXPECT_EQ(strict["failed_metrics"], json::array({"/errors/x_e/itae"}));  // solve_us_median not checked
  const json loose = CheckRun(Spec({{"metrics", {{"/errors/x_e/itae", {{"rel", 0.1}}}}}}), MakeRun(2, run), series,
                              MakeRun(1, base), series);
  EXPECT_TRUE(loose["pass"]) << loose.dump();
}

TEST(GoldenCheckTest, BadToleranceBodiesNameTheField) {
  ValidationIssues issues;
  ParseCheckSpec({{"channels", {{"x", {{"abs", -1}}}}}, {"default", {{"slack", 1}}}, {"baseline", "one"}}, issues);
  std::set<std::string> pointers;
  for (const auto& issue : issues.issues()) pointers.insert(issue.pointer);
  EXPECT_TRUE(pointers.count("/channels/x/abs"));
  EXPECT_TRUE(pointers.count("/default/slack"));
  EXPECT_TRUE(pointers.count("/baseline"));
}

}  // namespace
}  // namespace wmrlab

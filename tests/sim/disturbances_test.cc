#include "sim/disturbances.h"

#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "sim/catalog.h"

namespace wmrlab {
namespace {

using nlohmann::json;

ValidationIssues Problems(const std::string& type, const json& params) {
  ValidationIssues issues;
  Disturbances().ResolveSpec({{"type", type}, {"params", params}}, "/disturbances/0", issues);
  return issues;
}

std::unique_ptr<Disturbance> Make(const std::string& type, const json& params, std::uint64_t seed = 1, int index = 0) {
  ValidationIssues issues;
  const json resolved = Disturbances().ResolveSpec({{"type", type}, {"params", params}}, "/disturbances/0", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return Disturbances().Find(type)->make(resolved["params"], seed, index);
}

PlantDisturbance At(const Disturbance& disturbance, double t) {
  PlantDisturbance out;
  disturbance.AddTo(t, out);
  return out;
}

TEST(Disturbances, EveryTypeIsRegisteredAndItsDefaultsResolve) {
  for (const std::string type : {"sine", "step", "constant", "gaussian", "paper000-torque"}) {
    ASSERT_NE(Disturbances().Find(type), nullptr) << type;
    EXPECT_TRUE(Problems(type, nullptr).empty()) << type;
    EXPECT_EQ(Make(type, json::object())->type(), type);
  }
}

TEST(Disturbances, SineIsExactOnTheChosenChannel) {
  const auto sine = Make("sine", {{"target", "pose_rate"}, {"channel", 2}, {"amplitude", 0.3}, {"frequency", 2.0},
                                  {"phase", 0.5}, {"offset", -0.1}});
  for (double t : {0.0, 0.25, 1.0, 17.3}) {
    const PlantDisturbance d = At(*sine, t);
    EXPECT_EQ(d.pose_rate.z(), -0.1 + 0.3 * std::sin(2.0 * t + 0.5));
    EXPECT_EQ(d.pose_rate.head<2>().norm(), 0.0);
    EXPECT_EQ(d.torque.norm(), 0.0);
    EXPECT_EQ(d.slip.norm(), 0.0);
  }
}

TEST(Disturbances, StepSwitchesExactlyAtItsTime) {
  const auto step = Make("step", {{"target", "slip"}, {"weights", {1.0, -1.0, 0.5}}, {"time", 2.0}, {"before", 0.2},
                                  {"after", 1.0}});
  EXPECT_EQ(At(*step, 1.999999).slip, Eigen::Vector3d(0.2, -0.2, 0.1));
  EXPECT_EQ(At(*step, 2.0).slip, Eigen::Vector3d(1.0, -1.0, 0.5));
  EXPECT_EQ(At(*step, 50.0).slip, Eigen::Vector3d(1.0, -1.0, 0.5));
}

TEST(Disturbances, ContributionsAddUp) {
  const auto constant = Make("constant", {{"channel", 1}, {"value", 0.7}});
  const auto paper = Make("paper000-torque", json::object());
  PlantDisturbance d;
  constant->AddTo(40.0, d);
  paper->AddTo(40.0, d);
  EXPECT_EQ(d.torque, Eigen::Vector2d(std::sin(2.0), 0.7 + 2.0 * std::sin(2.0)));
}

TEST(Disturbances, Paper000TorqueIsTheWheelTorqueOfSection4) {
  const auto paper = Make("paper000-torque", {{"scale", 1.0}});
  for (double t : {0.0, 10.0, 31.4159, 100.0}) {
    const PlantDisturbance d = At(*paper, t);
    EXPECT_EQ(d.torque, Eigen::Vector2d(std::sin(t / 20), 2 * std::sin(t / 20)));
    EXPECT_EQ(d.pose_rate.norm() + d.slip.norm(), 0.0);
  }
  EXPECT_EQ(At(*Make("paper000-torque", {{"scale", 0.5}}), 10.0).torque, Eigen::Vector2d(0.5, 1.0) * std::sin(0.5));
}

TEST(Disturbances, GaussianIsAPureFunctionOfTimeAndSeed) {
  const json params = {{"target", "torque"}, {"weights", {1.0, 1.0}}, {"std", 0.5}, {"hold", 0.01}};
  const auto a = Make("gaussian", params, 7, 0), again = Make("gaussian", params, 7, 0);
  const auto other_seed = Make("gaussian", params, 8, 0), other_index = Make("gaussian", params, 7, 1);
  int seed_differs = 0, index_differs = 0, channels_differ = 0;
  for (int k = 0; k < 1000; ++k) {
    const double t = 0.01 * k + 0.003;
    // Same time, same value, whatever was asked before (RK4 evaluates stages out of order).
    EXPECT_EQ(At(*a, t).torque, At(*again, t).torque);
    EXPECT_EQ(At(*a, t).torque, At(*a, t).torque);
    // Held over its slot.
    EXPECT_EQ(At(*a, t).torque, At(*a, 0.01 * k + 0.0099).torque);
    seed_differs += At(*a, t).torque != At(*other_seed, t).torque;
    index_differs += At(*a, t).torque != At(*other_index, t).torque;
    channels_differ += At(*a, t).torque.x() != At(*a, t).torque.y();
  }
  EXPECT_EQ(seed_differs, 1000);
  EXPECT_EQ(index_differs, 1000);
  EXPECT_EQ(channels_differ, 1000);
}

TEST(Disturbances, GaussianHasTheStatedMeanAndDeviation) {
  const double mean = 0.3, std_dev = 2.0;
  const auto noise = Make("gaussian", {{"target", "pose_rate"}, {"channel", 1}, {"mean", mean}, {"std", std_dev},
                                       {"hold", 0.5}}, 42, 3);
  constexpr int kDraws = 20000;
  double sum = 0, sum_sq = 0, lag_product = 0, previous = 0;
  for (int k = 0; k < kDraws; ++k) {
    const double value = At(*noise, 0.5 * k + 0.25).pose_rate.y();
    sum += value;
    sum_sq += value * value;
    if (k > 0) lag_product += (value - mean) * (previous - mean);
    previous = value;
  }
  const double sample_mean = sum / kDraws;
  const double sample_std = std::sqrt(sum_sq / kDraws - sample_mean * sample_mean);
  // 5 standard errors: σ/√n = 0.014 for the mean, ≈ σ/√(2n) = 0.01 for the deviation.
  EXPECT_NEAR(sample_mean, mean, 5 * std_dev / std::sqrt(kDraws));
  EXPECT_NEAR(sample_std, std_dev, 5 * std_dev / std::sqrt(2.0 * kDraws));
  // Successive draws are independent: lag-1 correlation within 5/√n of 0.
  EXPECT_NEAR(lag_product / (kDraws - 1) / (std_dev * std_dev), 0.0, 5 / std::sqrt(kDraws));
}

TEST(Disturbances, RoutingProblemsAreNamed) {
  EXPECT_EQ(Problems("sine", {{"target", "torque"}, {"channel", 2}}).Message(),
            "/disturbances/0/params/channel: must be < 2 (target torque has 2 channels), got 2");
  EXPECT_EQ(Problems("step", {{"target", "slip"}, {"weights", {1.0, 2.0}}}).Message(),
            "/disturbances/0/params/weights: must have 3 elements for target slip (or be empty), got [1.0,2.0]");
  EXPECT_EQ(Problems("constant", {{"weights", {1.0, 2.0}}, {"channel", 1}}).Message(),
            "/disturbances/0/params/channel: must not be given together with weights (weights name every channel), got 1");
  EXPECT_EQ(Problems("gaussian", {{"target", "wheels"}, {"hold", 0}}).Message(),
            "/disturbances/0/params/hold: must be > 0, got 0\n"
            "/disturbances/0/params/target: must be one of: torque, pose_rate, slip, force, got \"wheels\"");
}

}  // namespace
}  // namespace wmrlab

// The seeded random-walk disturbance (paper 004's slowly varying slip).
#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "sim/catalog.h"
#include "sim/disturbances.h"

namespace wmrlab {
namespace {

using nlohmann::json;

std::unique_ptr<Disturbance> MakeWalk(const json& params, std::uint64_t seed = 1, int index = 0) {
  ValidationIssues issues;
  const json resolved = Disturbances().ResolveSpec({{"type", "random-walk"}, {"params", params}}, "/d", issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return Disturbances().Find("random-walk")->make(resolved["params"], seed, index);
}

Eigen::Vector3d SlipAt(const Disturbance& d, double t) {
  PlantDisturbance out;
  d.AddTo(t, out);
  return out.slip;
}

const json kSlipWalk = {{"target", "slip"}, {"weights", {1.0, 1.0, 1.0}}, {"intensity", 0.02}, {"hold", 0.5},
                        {"start", 0.01}};

TEST(RandomWalkDisturbance, IsAPureFunctionOfTimeSeedAndIndex) {
  const auto walk = MakeWalk(kSlipWalk, 7), again = MakeWalk(kSlipWalk, 7);
  const auto other_seed = MakeWalk(kSlipWalk, 8), other_index = MakeWalk(kSlipWalk, 7, 1);
  EXPECT_EQ(SlipAt(*walk, 0.0), Eigen::Vector3d::Constant(0.01));
  // Forward, then backwards and out of order: the same values (the cache replays the walk).
  std::vector<Eigen::Vector3d> forward;
  for (int k = 0; k <= 400; ++k) forward.push_back(SlipAt(*walk, 0.05 * k));
  for (int k = 400; k >= 0; k -= 7) EXPECT_EQ(SlipAt(*walk, 0.05 * k), forward[static_cast<std::size_t>(k)]);
  int seed_differs = 0, index_differs = 0;
  for (int k = 20; k <= 400; ++k) {
    EXPECT_EQ(SlipAt(*again, 0.05 * k), forward[static_cast<std::size_t>(k)]);
    seed_differs += SlipAt(*other_seed, 0.05 * k) != forward[static_cast<std::size_t>(k)];
    index_differs += SlipAt(*other_index, 0.05 * k) != forward[static_cast<std::size_t>(k)];
    // Independent channels.
    EXPECT_NE(forward[static_cast<std::size_t>(k)].x(), forward[static_cast<std::size_t>(k)].y());
  }
  EXPECT_EQ(seed_differs, 381);
  EXPECT_EQ(index_differs, 381);
}

TEST(RandomWalkDisturbance, IsContinuousAndLinearBetweenKnots) {
  const auto walk = MakeWalk(kSlipWalk, 3);
  for (int knot = 0; knot < 40; ++knot) {
    const double t0 = 0.5 * knot, t1 = t0 + 0.5;
    const Eigen::Vector3d a = SlipAt(*walk, t0), b = SlipAt(*walk, t1);
    EXPECT_LT((SlipAt(*walk, t0 + 0.2) - (a + 0.4 * (b - a))).norm(), 1e-15);
    // Approaching the next knot from the left meets the value at it.
    EXPECT_LT((SlipAt(*walk, t1 - 1e-9) - b).norm(), 1e-9);
  }
}

TEST(RandomWalkDisturbance, SpreadGrowsAsIntensityTimesRootTimeAndLimitHolds) {
  // Over many seeds the walk at t = 50 s has mean start and standard deviation intensity·√50.
  const double intensity = 0.02, t = 50.0;
  double sum = 0, sum_sq = 0;
  const int seeds = 2000;
  for (int seed = 0; seed < seeds; ++seed) {
    const double value = SlipAt(*MakeWalk({{"target", "slip"}, {"channel", 0}, {"intensity", intensity}, {"hold", 0.5}},
                                          static_cast<std::uint64_t>(seed)),
                                t)
                             .x();
    sum += value;
    sum_sq += value * value;
  }
  const double mean = sum / seeds, std_dev = std::sqrt(sum_sq / seeds - mean * mean);
  const double expected = intensity * std::sqrt(t);
  EXPECT_NEAR(mean, 0.0, 4.0 * expected / std::sqrt(seeds));
  EXPECT_NEAR(std_dev, expected, 0.06 * expected);

  const auto bounded = MakeWalk({{"target", "slip"}, {"channel", 2}, {"intensity", 0.5}, {"hold", 0.1}, {"limit", 0.05}});
  double peak = 0;
  for (int k = 0; k < 2000; ++k) peak = std::max(peak, std::fabs(SlipAt(*bounded, 0.013 * k).z()));
  EXPECT_LE(peak, 0.05);
  EXPECT_GT(peak, 0.049);  // it does reach the bound
}

TEST(RandomWalkDisturbance, RejectsBadParameters) {
  ValidationIssues issues;
  Disturbances().ResolveSpec({{"type", "random-walk"}, {"params", {{"hold", 0}, {"intensity", -1}, {"limit", -2}}}},
                             "/disturbances/1", issues);
  const std::string message = issues.Message();
  EXPECT_NE(message.find("/disturbances/1/params/hold"), std::string::npos) << message;
  EXPECT_NE(message.find("/disturbances/1/params/intensity"), std::string::npos) << message;
  EXPECT_NE(message.find("/disturbances/1/params/limit"), std::string::npos) << message;
}

}  // namespace
}  // namespace wmrlab

// The statistics of study verdicts against SciPy 1.10's figures (scipy.special.betainc,
// scipy.stats.t, ttest_rel, wilcoxon with method="approx", correction=True).

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "server/research/study_stats.h"

namespace wmrlab {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(StudyStatsTest, IncompleteBetaMatchesScipy) {
  EXPECT_NEAR(RegularizedIncompleteBeta(2, 3, 0.4), 0.5247999999999999, 1e-13);
  EXPECT_NEAR(RegularizedIncompleteBeta(0.5, 0.5, 0.9), 0.7951672353008662, 1e-13);
  EXPECT_NEAR(RegularizedIncompleteBeta(50, 60, 0.45), 0.4642352914306064, 1e-12);
  EXPECT_EQ(RegularizedIncompleteBeta(2, 3, 0), 0);
  EXPECT_EQ(RegularizedIncompleteBeta(2, 3, 1), 1);
  EXPECT_TRUE(std::isnan(RegularizedIncompleteBeta(-1, 3, 0.5)));
}

TEST(StudyStatsTest, StudentTCdfAndQuantileMatchScipy) {
  EXPECT_NEAR(StudentTCdf(-2.1, 7), 0.0369355981064613, 1e-13);
  EXPECT_NEAR(StudentTCdf(1.3, 3.5), 0.863702292097815, 1e-13);
  EXPECT_NEAR(StudentTCdf(0, 4), 0.5, 1e-15);
  EXPECT_NEAR(StudentTQuantile(0.975, 9), 2.2621571627409915, 1e-10);
  EXPECT_NEAR(StudentTQuantile(0.025, 9), -2.2621571627409915, 1e-10);
}

const std::vector<double> kA = {51, 49, 58, 47, 52, 50, 56, 48, 60, 45};
const std::vector<double> kB = {55, 50, 61, 52, 51, 57, 60, 49, 62, 45};

TEST(StudyStatsTest, PairedTTestMatchesScipy) {
  const PairedTest test = PairedTTest(kA, kB, PairedExpectation::kALess, 0.95);
  EXPECT_EQ(test.n, 10u);
  EXPECT_NEAR(test.statistic, -3.344222410278922, 1e-12);
  EXPECT_NEAR(test.p_value, 0.00430110289224826, 1e-12);
  EXPECT_EQ(test.df, 9);
  EXPECT_TRUE(test.significant);
  EXPECT_LT(test.ci_high, 0);
  const PairedTest other_way = PairedTTest(kA, kB, PairedExpectation::kAGreater, 0.95);
  EXPECT_NEAR(other_way.p_value, 1 - 0.00430110289224826, 1e-12);
  EXPECT_FALSE(other_way.significant);
}

TEST(StudyStatsTest, WilcoxonMatchesScipysNormalApproximationWithTiesAndZeros) {
  const PairedTest test = WilcoxonSignedRank(kA, kB, PairedExpectation::kALess, 0.95);
  EXPECT_EQ(test.w_plus, 2.0);
  EXPECT_NEAR(test.statistic, -2.3798564692349187, 1e-12);
  EXPECT_NEAR(test.p_value, 0.00865969128055974, 1e-12);
  EXPECT_TRUE(test.significant);
  EXPECT_NEAR(WilcoxonSignedRank(kB, kA, PairedExpectation::kAGreater, 0.95).p_value, 0.00865969128055974, 1e-12);
}

TEST(StudyStatsTest, SummaryLeavesOutNaNAndGivesTheIntervalOfTheMean) {
  const std::vector<double> values = {1, 2, 3, 4, kNaN};
  const SampleSummary s = Summarize(values, 0.95);
  EXPECT_EQ(s.n, 4u);
  EXPECT_EQ(s.nan, 1u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_NEAR(s.sd, std::sqrt(5.0 / 3.0), 1e-15);
  // scipy.stats.t.interval(0.95, 3, loc=2.5, scale=sem) = (0.4457397432391206, 4.554260256760879)
  EXPECT_NEAR(s.ci_low, 0.4457397432391206, 1e-9);
  EXPECT_NEAR(s.ci_high, 4.554260256760879, 1e-9);
}

TEST(StudyStatsTest, PairsWithAMissingValueAreLeftOut) {
  std::vector<double> a = kA, b = kB;
  a[0] = kNaN;
  const PairedTest test = PairedTTest(a, b, PairedExpectation::kALess, 0.95);
  EXPECT_EQ(test.n, 9u);
}

}  // namespace
}  // namespace wmrlab

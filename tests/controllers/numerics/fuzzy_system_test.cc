#include "controllers/numerics/fuzzy_system.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

// The centroid's ends by brute force: a ratio of linear functions of the strengths takes its
// extremes at vertices of the box [lower, upper]ᴹ, so enumerating all 2ᴹ vertices is exact.
IntervalCentroid BruteForceCentroid(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                    const Eigen::VectorXd& y) {
  const int count = static_cast<int>(y.size());
  IntervalCentroid best{1e300, -1e300};
  for (unsigned mask = 0; mask < (1U << count); ++mask) {
    double num = 0, den = 0;
    for (int j = 0; j < count; ++j) {
      const double f = (mask >> j) & 1U ? upper[j] : lower[j];
      num += f * y[j];
      den += f;
    }
    best.left = std::min(best.left, num / den);
    best.right = std::max(best.right, num / den);
  }
  return best;
}

TEST(KarnikMendelCentroid, MatchesBruteForceOnRandomIntervals) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0), value(-5.0, 5.0);
  KarnikMendelScratch order;
  for (int trial = 0; trial < 300; ++trial) {
    const int count = 1 + trial % 12;
    Eigen::VectorXd lower(count), upper(count), y(count);
    for (int j = 0; j < count; ++j) {
      const double a = unit(random), b = unit(random);
      lower[j] = std::min(a, b) * (trial % 3 == 0 ? 0.0 : 1.0);  // some with lower = 0
      upper[j] = std::max(a, b);
      y[j] = trial % 5 == 0 ? std::round(value(random)) : value(random);  // ties too
    }
    lower[0] = std::max(lower[0], 0.05);  // Σ lower > 0
    upper[0] = std::max(upper[0], lower[0]);
    Eigen::VectorXd left_basis, right_basis;
    const IntervalCentroid km = KarnikMendelCentroid(lower, upper, y, order, &left_basis, &right_basis);
    const IntervalCentroid brute = BruteForceCentroid(lower, upper, y);
    ASSERT_NEAR(km.left, brute.left, 1e-12) << "trial " << trial;
    ASSERT_NEAR(km.right, brute.right, 1e-12) << "trial " << trial;
    ASSERT_LE(km.left, km.right + 1e-12);
    // The bases reproduce the ends and are convex weights inside the firing intervals.
    EXPECT_NEAR(left_basis.dot(y), km.left, 1e-12);
    EXPECT_NEAR(right_basis.dot(y), km.right, 1e-12);
    EXPECT_NEAR(left_basis.sum(), 1.0, 1e-12);
    EXPECT_GE(left_basis.minCoeff(), 0.0);
  }
}

// The ends by brute force over the switch points of the sorted consequents, each sum taken
// directly in long double: the reference for the wide footprints, where M is too large for the
// 2ᴹ vertices and a running sum would cancel.
IntervalCentroid SwitchPointCentroid(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                     const Eigen::VectorXd& y) {
  const int count = static_cast<int>(y.size());
  std::vector<int> order(static_cast<std::size_t>(count));
  for (int j = 0; j < count; ++j) order[static_cast<std::size_t>(j)] = j;
  std::sort(order.begin(), order.end(), [&y](int a, int b) { return y[a] < y[b]; });
  long double best_left = 1e300L, best_right = -1e300L;
  for (int k = 0; k <= count; ++k) {
    long double left_num = 0, left_den = 0, right_num = 0, right_den = 0;
    for (int p = 0; p < count; ++p) {
      const int j = order[static_cast<std::size_t>(p)];
      const long double for_left = p < k ? upper[j] : lower[j], for_right = p < k ? lower[j] : upper[j];
      left_num += for_left * y[j];
      left_den += for_left;
      right_num += for_right * y[j];
      right_den += for_right;
    }
    if (left_den > 0) best_left = std::min(best_left, left_num / left_den);
    if (right_den > 0) best_right = std::max(best_right, right_num / right_den);
  }
  return {static_cast<double>(best_left), static_cast<double>(best_right)};
}

// Issue 16's bug: at footprints of 0.9 and more the lower strengths are tiny beside the upper
// ones, and the former running sums (Σ upper − Σ gaps) returned wrong, infinite or
// out-of-hull ends. Footprint 1 makes the lower sets spikes (all lower strengths 0 off-centre).
TEST(KarnikMendelCentroid, WideFootprintsMatchTheSwitchPointReferenceAndStayInTheHull) {
  for (const double footprint : {0.9, 0.95, 0.99, 1.0}) {
    FuzzyRuleBaseParams p;
    p.inputs = 2;
    p.sets_per_input = 5;
    p.width = 0.6;
    p.footprint = footprint;
    p.kind = FuzzyKind::kIntervalType2;
    FuzzyRuleBase rules(p, {0.5, 2.0});
    std::mt19937 random(11);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    Eigen::VectorXd lower(rules.rule_count()), upper(rules.rule_count()), phi(rules.rule_count());
    Eigen::VectorXd basis(rules.rule_count());
    KarnikMendelScratch scratch;
    for (int trial = 0; trial < 200; ++trial) {
      for (int j = 0; j < phi.size(); ++j) phi[j] = 4.0 * unit(random) + (trial % 2 ? 100.0 : 0.0);  // offsets too
      // Inputs on and off the grid (the clamp, the centres where a spike fires).
      const Eigen::Vector2d x = trial % 10 == 0 ? Eigen::Vector2d(0.25, -1.0) : Eigen::Vector2d(0.6 * unit(random), 2.4 * unit(random));
      rules.Fire(x, lower, upper);
      ASSERT_TRUE(lower.allFinite() && upper.allFinite()) << "footprint " << footprint;
      const IntervalCentroid km = KarnikMendelCentroid(lower, upper, phi, scratch);
      const IntervalCentroid reference = SwitchPointCentroid(lower, upper, phi);
      const double scale = phi.cwiseAbs().maxCoeff();
      ASSERT_NEAR(km.left, reference.left, 1e-12 * scale) << "footprint " << footprint << " trial " << trial;
      ASSERT_NEAR(km.right, reference.right, 1e-12 * scale) << "footprint " << footprint << " trial " << trial;
      // Inside the hull of the consequents up to the rounding of one division (f·y / f).
      const double ulps = 4 * std::numeric_limits<double>::epsilon() * scale;
      ASSERT_GE(km.left, phi.minCoeff() - ulps);
      ASSERT_LE(km.right, phi.maxCoeff() + ulps);
      ASSERT_LE(km.left, km.right);
      const double y = rules.Evaluate(x, phi, basis);
      ASSERT_TRUE(std::isfinite(y));
      ASSERT_NEAR(y, 0.5 * (km.left + km.right), 1e-12 * scale);
      ASSERT_NEAR(basis.sum(), 1.0, 1e-12);
    }
  }
}

TEST(KarnikMendelCentroid, DegenerateIntervalIsTheWeightedAverage) {
  const Eigen::Vector3d f(0.2, 0.5, 0.3), y(-1.0, 2.0, 4.0);
  KarnikMendelScratch order;
  const IntervalCentroid c = KarnikMendelCentroid(f, f, y, order);
  const double average = f.dot(y) / f.sum();
  EXPECT_DOUBLE_EQ(c.left, average);
  EXPECT_DOUBLE_EQ(c.right, average);
}

FuzzyRuleBaseParams Params(FuzzyKind kind, double footprint, int sets = 5) {
  FuzzyRuleBaseParams p;
  p.inputs = 2;
  p.sets_per_input = sets;
  p.width = 0.6;
  p.footprint = footprint;
  p.kind = kind;
  return p;
}

TEST(FuzzyRuleBase, ZeroFootprintIntervalType2EqualsType1) {
  FuzzyRuleBase type1(Params(FuzzyKind::kType1, 0.0), {0.5, 2.0});
  FuzzyRuleBase type2(Params(FuzzyKind::kIntervalType2, 0.0), {0.5, 2.0});
  std::mt19937 random(3);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  Eigen::VectorXd phi(type1.rule_count()), basis1(type1.rule_count()), basis2(type1.rule_count());
  for (int trial = 0; trial < 50; ++trial) {
    for (int j = 0; j < phi.size(); ++j) phi[j] = 3.0 * value(random);
    const Eigen::Vector2d x(0.7 * value(random), 2.5 * value(random));
    const double y1 = type1.Evaluate(x, phi, basis1);
    const double y2 = type2.Evaluate(x, phi, basis2);
    EXPECT_NEAR(y1, y2, 1e-12);
    EXPECT_LT((basis1 - basis2).lpNorm<Eigen::Infinity>(), 1e-12);
  }
}

TEST(FuzzyRuleBase, IntervalType2OutputLiesBetweenItsEndsAndItsBasisIsExact) {
  FuzzyRuleBase type2(Params(FuzzyKind::kIntervalType2, 0.4), {1.0, 1.0});
  Eigen::VectorXd phi(type2.rule_count()), basis(type2.rule_count());
  for (int j = 0; j < phi.size(); ++j) phi[j] = std::sin(1.3 * j);
  const Eigen::Vector2d x(0.3, -0.45);
  const double y = type2.Evaluate(x, phi, basis);
  EXPECT_NEAR(basis.dot(phi), y, 1e-12);
  EXPECT_NEAR(basis.sum(), 1.0, 1e-12);
  Eigen::VectorXd lower(type2.rule_count()), upper(type2.rule_count());
  type2.Fire(x, lower, upper);
  EXPECT_TRUE((lower.array() <= upper.array()).all());
  EXPECT_GT((upper - lower).maxCoeff(), 0.01);  // a real footprint
  KarnikMendelScratch order;
  const IntervalCentroid c = KarnikMendelCentroid(lower, upper, phi, order);
  EXPECT_LT(c.left, c.right);
  EXPECT_NEAR(y, 0.5 * (c.left + c.right), 1e-12);
}

// Nie-Tan type reduction: the closed form Σ(f̲ + f̄)φ / Σ(f̲ + f̄), finite up to fou = 1, inside
// the KM interval [y_l, y_r] (it is a weighted average with weights inside the firing intervals).
TEST(FuzzyRuleBase, NieTanIsTheMidpointCentroidAndLiesInTheKarnikMendelInterval) {
  for (const double footprint : {0.0, 0.3, 0.9, 0.99, 1.0}) {
    FuzzyRuleBaseParams p = Params(FuzzyKind::kIntervalType2, footprint);
    p.type_reduction = TypeReduction::kNieTan;
    FuzzyRuleBase nie_tan(p, {1.0, 1.0});
    std::mt19937 random(11);
    std::uniform_real_distribution<double> value(-1.0, 1.0);
    Eigen::VectorXd phi(nie_tan.rule_count()), basis(nie_tan.rule_count());
    Eigen::VectorXd lower(nie_tan.rule_count()), upper(nie_tan.rule_count());
    for (int trial = 0; trial < 30; ++trial) {
      for (int j = 0; j < phi.size(); ++j) phi[j] = 2.0 * value(random);
      const Eigen::Vector2d x(1.1 * value(random), 1.1 * value(random));
      const double y = nie_tan.Evaluate(x, phi, basis);
      ASSERT_TRUE(std::isfinite(y)) << "footprint " << footprint;
      nie_tan.Fire(x, lower, upper);
      const Eigen::VectorXd mid = lower + upper;
      EXPECT_NEAR(y, mid.dot(phi) / mid.sum(), 1e-12);
      EXPECT_NEAR(basis.dot(phi), y, 1e-12);
      KarnikMendelScratch scratch;
      const IntervalCentroid c = KarnikMendelCentroid(lower, upper, phi, scratch);
      EXPECT_GE(y, c.left - 1e-12);
      EXPECT_LE(y, c.right + 1e-12);
    }
  }
}

TEST(FuzzyRuleBase, BasisIsAPartitionOfUnityAndPeaksAtTheNearestRule) {
  FuzzyRuleBase type1(Params(FuzzyKind::kType1, 0.0), {1.0, 1.0});
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(type1.rule_count()), basis(type1.rule_count());
  // At the origin the central rule (set 2 of 5 on both inputs: j = 2 + 2·5) dominates.
  type1.Evaluate(Eigen::Vector2d::Zero(), phi, basis);
  EXPECT_EQ(type1.central_rule(), 12);
  Eigen::Index peak;
  basis.maxCoeff(&peak);
  EXPECT_EQ(peak, 12);
  EXPECT_NEAR(basis.sum(), 1.0, 1e-12);
  // Far outside the grid the input is clamped: the corner rule fires, nothing is 0/0.
  type1.Evaluate(Eigen::Vector2d(1e6, -1e6), phi, basis);
  EXPECT_TRUE(basis.allFinite());
  basis.maxCoeff(&peak);
  EXPECT_EQ(peak, 4);  // set 4 on input 0, set 0 on input 1
}

TEST(FuzzyRuleBase, ConstantConsequentsGiveThatConstant) {
  // A fuzzy system whose consequents are all c outputs c everywhere, T1 and IT2.
  for (FuzzyKind kind : {FuzzyKind::kType1, FuzzyKind::kIntervalType2}) {
    FuzzyRuleBase system(Params(kind, 0.3, 3), {1.0, 1.0});
    const Eigen::VectorXd phi = Eigen::VectorXd::Constant(system.rule_count(), 2.5);
    Eigen::VectorXd basis(system.rule_count());
    EXPECT_NEAR(system.Evaluate(Eigen::Vector2d(0.2, 0.9), phi, basis), 2.5, 1e-12);
  }
}

}  // namespace
}  // namespace wmrlab

#include "server/research/study_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wmrlab {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The continued fraction of I_x(a, b) (modified Lentz), convergent for x < (a + 1) / (a + b + 2).
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  constexpr double kEpsilon = 1e-15;
  double c = 1.0;
  double d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double fraction = d;
  for (int m = 1; m <= 500; ++m) {
    const double dm = static_cast<double>(m);
    // Even step: d_{2m} = m (b - m) x / ((a + 2m - 1)(a + 2m)).
    double term = dm * (b - dm) * x / ((a + 2 * dm - 1) * (a + 2 * dm));
    d = 1.0 + term * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + term / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    fraction *= d * c;
    // Odd step: d_{2m+1} = -(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1)).
    term = -(a + dm) * (a + b + dm) * x / ((a + 2 * dm) * (a + 2 * dm + 1));
    d = 1.0 + term * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + term / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    fraction *= delta;
    if (std::fabs(delta - 1.0) < kEpsilon) break;
  }
  return fraction;
}

std::vector<double> Finite(std::span<const double> values) {
  std::vector<double> out;
  for (double v : values)
    if (std::isfinite(v)) out.push_back(v);
  return out;
}

// Differences a_i - b_i of the pairs where both are finite.
std::vector<double> PairDifferences(std::span<const double> a, std::span<const double> b) {
  std::vector<double> d;
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i])) d.push_back(a[i] - b[i]);
  return d;
}

void FillMeanAndInterval(PairedTest& test, const std::vector<double>& d, double confidence) {
  const SampleSummary summary = Summarize(d, confidence);
  test.n = summary.n;
  test.mean_difference = summary.mean;
  test.sd_difference = summary.sd;
  test.ci_low = summary.ci_low;
  test.ci_high = summary.ci_high;
}

}  // namespace

double RegularizedIncompleteBeta(double a, double b, double x) {
  if (!(a > 0) || !(b > 0) || !(x >= 0) || !(x <= 1)) return kNaN;
  if (x == 0) return 0;
  if (x == 1) return 1;
  // ln of x^a (1-x)^b / (a B(a, b)), the prefactor of the continued fraction.
  const double log_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1) / (a + b + 2)) return std::exp(log_front) * BetaContinuedFraction(a, b, x) / a;
  // The symmetry I_x(a, b) = 1 - I_{1-x}(b, a) keeps the fraction in its convergent region.
  return 1.0 - std::exp(log_front) * BetaContinuedFraction(b, a, 1.0 - x) / b;
}

double StudentTCdf(double t, double df) {
  if (std::isnan(t) || !(df > 0)) return kNaN;
  if (std::isinf(t)) return t > 0 ? 1.0 : 0.0;
  // P(|T| > |t|) = I_{df/(df+t^2)}(df/2, 1/2).
  const double tail = 0.5 * RegularizedIncompleteBeta(df / 2, 0.5, df / (df + t * t));
  return t > 0 ? 1.0 - tail : tail;
}

double StudentTQuantile(double p, double df) {
  if (!(p > 0) || !(p < 1) || !(df > 0)) return kNaN;
  double low = -1.0, high = 1.0;
  while (StudentTCdf(low, df) > p) low *= 2;
  while (StudentTCdf(high, df) < p) high *= 2;
  for (int i = 0; i < 200 && high - low > 1e-13 * std::max(1.0, std::fabs(low)); ++i) {
    const double middle = 0.5 * (low + high);
    (StudentTCdf(middle, df) < p ? low : high) = middle;
  }
  return 0.5 * (low + high);
}

double NormalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

SampleSummary Summarize(std::span<const double> values, double confidence) {
  SampleSummary summary;
  std::vector<double> finite = Finite(values);
  summary.n = finite.size();
  summary.nan = values.size() - finite.size();
  if (finite.empty()) {
    summary.mean = summary.sd = summary.min = summary.max = summary.median = summary.ci_low = summary.ci_high = kNaN;
    return summary;
  }
  std::sort(finite.begin(), finite.end());
  double sum = 0;
  for (double v : finite) sum += v;
  const double n = static_cast<double>(finite.size());
  summary.mean = sum / n;
  double squares = 0;
  for (double v : finite) squares += (v - summary.mean) * (v - summary.mean);
  summary.sd = finite.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
  summary.min = finite.front();
  summary.max = finite.back();
  const std::size_t half = finite.size() / 2;
  summary.median = finite.size() % 2 == 1 ? finite[half] : 0.5 * (finite[half - 1] + finite[half]);
  if (finite.size() > 1) {
    const double t = StudentTQuantile(0.5 + confidence / 2, n - 1);
    const double half_width = t * summary.sd / std::sqrt(n);
    summary.ci_low = summary.mean - half_width;
    summary.ci_high = summary.mean + half_width;
  } else {
    summary.ci_low = summary.ci_high = summary.mean;
  }
  return summary;
}

PairedTest PairedTTest(std::span<const double> a, std::span<const double> b, PairedExpectation expect,
                       double confidence) {
  PairedTest test;
  const std::vector<double> d = PairDifferences(a, b);
  FillMeanAndInterval(test, d, confidence);
  if (d.size() < 2) {
    test.statistic = kNaN;
    test.p_value = 1;
    return test;
  }
  const double n = static_cast<double>(d.size());
  test.df = n - 1;
  if (test.sd_difference == 0) {
    // Every pair differs by the same amount: the sign of that amount decides alone.
    test.statistic = test.mean_difference == 0 ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), test.mean_difference);
  } else {
    test.statistic = test.mean_difference / (test.sd_difference / std::sqrt(n));
  }
  test.p_value = expect == PairedExpectation::kALess ? StudentTCdf(test.statistic, test.df)
                                                     : 1.0 - StudentTCdf(test.statistic, test.df);
  test.significant = test.p_value < 1 - confidence;
  return test;
}

PairedTest WilcoxonSignedRank(std::span<const double> a, std::span<const double> b, PairedExpectation expect,
                              double confidence) {
  PairedTest test;
  const std::vector<double> all = PairDifferences(a, b);
  FillMeanAndInterval(test, all, confidence);
  std::vector<double> d;  // zero differences carry no sign: left out (Wilcoxon's convention)
  for (double v : all)
    if (v != 0) d.push_back(v);
  if (d.empty()) {
    test.statistic = 0;
    test.p_value = 1;
    return test;
  }
  std::vector<std::size_t> order(d.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return std::fabs(d[x]) < std::fabs(d[y]); });
  double tie_correction = 0;
  for (std::size_t start = 0; start < order.size();) {
    std::size_t end = start;
    while (end + 1 < order.size() && std::fabs(d[order[end + 1]]) == std::fabs(d[order[start]])) ++end;
    const double rank = 0.5 * static_cast<double>(start + end) + 1.0;  // the tied ranks' average, 1-based
    for (std::size_t k = start; k <= end; ++k)
      if (d[order[k]] > 0) test.w_plus += rank;
    const double tied = static_cast<double>(end - start + 1);
    tie_correction += tied * tied * tied - tied;
    start = end + 1;
  }
  const double n = static_cast<double>(d.size());
  const double mean = n * (n + 1) / 4;
  const double variance = n * (n + 1) * (2 * n + 1) / 24 - tie_correction / 48;
  const double sd = std::sqrt(variance);
  // Continuity correction of half a rank towards the mean, in the tested tail.
  if (expect == PairedExpectation::kALess) {
    test.statistic = (test.w_plus - mean + 0.5) / sd;
    test.p_value = NormalCdf(test.statistic);
  } else {
    test.statistic = (test.w_plus - mean - 0.5) / sd;
    test.p_value = 1.0 - NormalCdf(test.statistic);
  }
  test.significant = test.p_value < 1 - confidence;
  return test;
}

}  // namespace wmrlab

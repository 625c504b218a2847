#pragma once
// The statistics of a study's verdicts (docs/studies.md): summaries with the 95 % confidence
// interval of the mean, the paired t-test (Student's t CDF through the regularized incomplete
// beta function, written here: no statistics library is a dependency) and the Wilcoxon
// signed-rank test with the normal approximation. Pure functions of plain numbers.

#include <cstddef>
#include <span>
#include <vector>

namespace wmrlab {

// I_x(a, b) for a, b > 0 and x in [0, 1] (Lentz's continued fraction; ~1e-14 relative).
double RegularizedIncompleteBeta(double a, double b, double x);
// P(T <= t) for Student's t with `df` > 0 degrees of freedom.
double StudentTCdf(double t, double df);
// The t with StudentTCdf(t, df) == p, for p in (0, 1) (bisection on the CDF).
double StudentTQuantile(double p, double df);
double NormalCdf(double z);

struct SampleSummary {
  std::size_t n = 0;        // finite values
  std::size_t nan = 0;      // values left out: NaN (failed runs) or infinite
  double mean = 0, sd = 0, min = 0, max = 0, median = 0;
  double ci_low = 0, ci_high = 0;  // `confidence` interval of the mean (t-based); = mean when n < 2
};
SampleSummary Summarize(std::span<const double> values, double confidence = 0.95);

// H1 of a one-sided paired test on d = a - b: "a<b" (mean d < 0) or "a>b" (mean d > 0).
enum class PairedExpectation { kALess, kAGreater };

struct PairedTest {
  std::size_t n = 0;           // pairs used (both finite)
  double mean_difference = 0;  // mean of a - b
  double sd_difference = 0;
  double ci_low = 0, ci_high = 0;  // two-sided `confidence` interval of the mean difference
  double statistic = 0;        // t (t-test) or z (Wilcoxon, with continuity correction)
  double df = 0;               // t-test only
  double w_plus = 0;           // Wilcoxon only: rank sum of the positive differences
  double p_value = 1;          // one-sided, in the direction of the expectation
  bool significant = false;    // p_value < 1 - confidence
};
PairedTest PairedTTest(std::span<const double> a, std::span<const double> b, PairedExpectation expect,
                       double confidence);
PairedTest WilcoxonSignedRank(std::span<const double> a, std::span<const double> b, PairedExpectation expect,
                              double confidence);

}  // namespace wmrlab

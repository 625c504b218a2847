#include "controllers/numerics/fuzzy_system.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numeric>

namespace wmrlab {

IntervalCentroid KarnikMendelCentroid(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                      const Eigen::VectorXd& y, KarnikMendelScratch& scratch,
                                      Eigen::VectorXd* left_basis, Eigen::VectorXd* right_basis) {
  const int count = static_cast<int>(y.size());
  assert(lower.size() == count && upper.size() == count);
  const auto size = static_cast<std::size_t>(count);
  std::vector<int>& order = scratch.order;
  order.resize(size);  // no allocation once sized
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&y](int a, int b) { return y[a] < y[b]; });

  // Switch after the first k sorted rules, k = 0..M. Left end: upper strengths for the first k
  // (the small consequents pull the centroid down), lower after; right end: the opposite.
  // Every sum is built by adding, never by taking a gap away from a total: at a wide footprint
  // the lower strengths are tiny next to the upper ones, and "Σ upper − Σ gaps" would leave
  // rounding noise (or a negative number) where Σ lower should be. So the lower-after and
  // upper-after tails are summed backwards first, the heads forwards as k grows.
  scratch.lower_tail.resize(size + 1);
  scratch.upper_tail.resize(size + 1);
  scratch.lower_tail[size] = {0.0, 0.0};
  scratch.upper_tail[size] = {0.0, 0.0};
  for (int k = count - 1; k >= 0; --k) {
    const int j = order[static_cast<std::size_t>(k)];
    const auto at = static_cast<std::size_t>(k);
    scratch.lower_tail[at] = {scratch.lower_tail[at + 1].num + lower[j] * y[j], scratch.lower_tail[at + 1].den + lower[j]};
    scratch.upper_tail[at] = {scratch.upper_tail[at + 1].num + upper[j] * y[j], scratch.upper_tail[at + 1].den + upper[j]};
  }
  double best_left = std::numeric_limits<double>::infinity();
  double best_right = -std::numeric_limits<double>::infinity();
  int best_left_k = count, best_right_k = 0;  // all upper: Σ upper > 0, always defined
  double upper_head_num = 0, upper_head_den = 0, lower_head_num = 0, lower_head_den = 0;
  for (int k = 0; k <= count; ++k) {
    if (k > 0) {
      const int j = order[static_cast<std::size_t>(k - 1)];
      upper_head_num += upper[j] * y[j];
      upper_head_den += upper[j];
      lower_head_num += lower[j] * y[j];
      lower_head_den += lower[j];
    }
    const auto at = static_cast<std::size_t>(k);
    // A switch point whose strengths are all zero (every lower strength underflowed) has no
    // centroid; it is skipped, not divided by.
    const double left_den = upper_head_den + scratch.lower_tail[at].den;
    const double right_den = lower_head_den + scratch.upper_tail[at].den;
    if (left_den > 0) {
      const double left = (upper_head_num + scratch.lower_tail[at].num) / left_den;
      if (left < best_left) best_left = left, best_left_k = k;
    }
    if (right_den > 0) {
      const double right = (lower_head_num + scratch.upper_tail[at].num) / right_den;
      if (right > best_right) best_right = right, best_right_k = k;
    }
  }
  if (left_basis) {
    left_basis->resize(count);
    for (int k = 0; k < count; ++k) {
      const int j = order[static_cast<std::size_t>(k)];
      (*left_basis)[j] = k < best_left_k ? upper[j] : lower[j];
    }
    *left_basis /= left_basis->sum();
  }
  if (right_basis) {
    right_basis->resize(count);
    for (int k = 0; k < count; ++k) {
      const int j = order[static_cast<std::size_t>(k)];
      (*right_basis)[j] = k < best_right_k ? lower[j] : upper[j];
    }
    *right_basis /= right_basis->sum();
  }
  return {best_left, best_right};
}

FuzzyRuleBase::FuzzyRuleBase(FuzzyRuleBaseParams params, std::vector<double> ranges) : params_(params) {
  assert(params_.inputs >= 1 && params_.sets_per_input >= 2);
  assert(static_cast<int>(ranges.size()) == params_.inputs);
  for (double range : ranges) inverse_ranges_.push_back(1.0 / range);
  const int m = params_.sets_per_input;
  const double spacing = 2.0 / (m - 1);
  for (int i = 0; i < m; ++i) centres_.push_back(-1.0 + spacing * i);
  const double sigma = params_.width * spacing;
  const double fou = params_.kind == FuzzyKind::kIntervalType2 ? params_.footprint : 0.0;
  sigma_lower_ = sigma * (1.0 - fou);
  sigma_upper_ = sigma * (1.0 + fou);
  rule_count_ = 1;
  for (int i = 0; i < params_.inputs; ++i) rule_count_ *= m;
  // Rule index j = Σ_i s_i mⁱ with s_i the set of input i; the middle set is m/2 (exact centre
  // for odd m).
  central_rule_ = 0;
  for (int i = 0, stride = 1; i < params_.inputs; ++i, stride *= m) central_rule_ += (m / 2) * stride;
  lower_.resize(rule_count_);
  upper_.resize(rule_count_);
  left_basis_.resize(rule_count_);
  right_basis_.resize(rule_count_);
  membership_lower_.resize(static_cast<std::size_t>(params_.inputs * m));
  membership_upper_.resize(static_cast<std::size_t>(params_.inputs * m));
  centroid_scratch_.Reserve(rule_count_);
}

void FuzzyRuleBase::Fire(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::VectorXd& lower,
                         Eigen::VectorXd& upper) const {
  const int m = params_.sets_per_input;
  // n·m exponentials, then one product per rule.
  double* mu_lower = membership_lower_.data();
  double* mu_upper = membership_upper_.data();
  for (int i = 0; i < params_.inputs; ++i) {
    const double normalised = std::clamp(x[i] * inverse_ranges_[static_cast<std::size_t>(i)], -1.0, 1.0);
    for (int s = 0; s < m; ++s) {
      const double d = normalised - centres_[static_cast<std::size_t>(s)];
      // At fou = 1 the lower set has no width: a spike at its centre (exp(-0/0) would be NaN).
      mu_lower[i * m + s] = sigma_lower_ > 0 ? std::exp(-d * d / (2.0 * sigma_lower_ * sigma_lower_)) : (d == 0 ? 1.0 : 0.0);
      mu_upper[i * m + s] = std::exp(-d * d / (2.0 * sigma_upper_ * sigma_upper_));
    }
  }
  for (int j = 0; j < rule_count_; ++j) {
    double fl = 1.0, fu = 1.0;
    for (int i = 0, rest = j; i < params_.inputs; ++i, rest /= m) {
      const int s = rest % m;
      fl *= mu_lower[i * m + s];
      fu *= mu_upper[i * m + s];
    }
    lower[j] = fl;
    upper[j] = fu;
  }
}

double FuzzyRuleBase::Evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& phi,
                               Eigen::VectorXd& basis) {
  assert(phi.size() == rule_count_ && basis.size() == rule_count_);
  Fire(x, lower_, upper_);
  if (params_.kind == FuzzyKind::kType1) {
    basis = upper_ / upper_.sum();
    return basis.dot(phi);
  }
  if (params_.type_reduction == TypeReduction::kNieTan) {
    // Σ upper > 0 always (the upper sets are Gaussians on a clamped input), so the sum is positive.
    basis = lower_ + upper_;
    basis /= basis.sum();
    return basis.dot(phi);
  }
  const IntervalCentroid centroid = KarnikMendelCentroid(lower_, upper_, phi, centroid_scratch_, &left_basis_, &right_basis_);
  basis = 0.5 * (left_basis_ + right_basis_);
  return 0.5 * (centroid.left + centroid.right);
}

}  // namespace wmrlab

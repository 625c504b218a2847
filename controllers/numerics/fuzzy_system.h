#pragma once
// A reusable adaptive fuzzy approximator y = ξ(x)ᵀφ (paper 004, eqs. 12-13), type-1 or interval
// type-2, with the same rule base for both so that a comparison of the two is fair.
//
// Rule base: a grid. Each of the n inputs is normalised by its range (x̄ = x / range) and clamped
// to [−1, 1] (so some rule always fires: far outside the grid a Gaussian product underflows to 0
// and ξ = f / Σf would be 0/0); each input has m Gaussian sets with centres evenly spaced on
// [−1, 1] (spacing Δ = 2/(m − 1)) and nominal width σ = width · Δ. The M = mⁿ rules are all
// combinations; rule j fires with the product of its inputs' memberships (product t-norm).
//
// Type-1: μ(x̄) = exp(−(x̄ − c)² / (2σ²)), f_j = Π μ, ξ_j = f_j / Σ_k f_k (centre-average
// defuzzification), y = ξᵀφ.
//
// Interval type-2, Gaussian with uncertain width σ ∈ [σ(1 − fou), σ(1 + fou)], 0 ≤ fou ≤ 1
// ("footprint of uncertainty"): the lower membership uses the narrow width, the upper the wide
// one, so every rule fires with an interval [f̲_j, f̄_j]. Type reduction by the centroid
// (Karnik-Mendel) of the interval set:
//   y_l = min over f_j ∈ [f̲_j, f̄_j] of Σ f_j φ_j / Σ f_j,   y_r = max of the same,
//   y = (y_l + y_r) / 2.
// The extremes lie at a switch point: with the consequents sorted ascending, y_l takes f̄ for
// the rules up to the switch point L and f̲ after it, y_r the opposite (f̲ up to R, f̄ after).
// Instead of the KM iteration we evaluate every switch point with running sums and keep the
// best: the same exact optimum, O(M log M) for the sort, no iteration count to tune.
// Each end is then linear in φ: y_l = ξ_lᵀφ with ξ_l,j = w_j / Σ w (w the chosen firing
// strengths), and likewise ξ_r. The basis returned is ξ = (ξ_l + ξ_r)/2, so y = ξᵀφ exactly,
// and ξ is the gradient ∂y/∂φ wherever the switch points do not move (they are piecewise
// constant in φ): this is the ξ(e) the adaptive law φ̇ = −Γ ξ hᵀ e needs. With fou = 0 the
// interval collapses to the type-1 firing and the result equals type-1's exactly.
//
// Type reduction alternative (type_reduction = kNieTan, Nie & Tan 2008): the closed form
//   y = Σ (f̲_j + f̄_j) φ_j / Σ (f̲_j + f̄_j),
// the centroid of the firing intervals' midpoints, with no sort and no switch point; its basis
// ξ_j = (f̲_j + f̄_j) / Σ (f̲ + f̄) is exact (y is linear in φ). It is a type-1 system whose
// membership is the average of the lower and upper sets, so it can differ from KM's (y_l + y_r)/2.
//
// Evaluate never allocates: the buffers are sized at construction.

#include <vector>

#include <Eigen/Core>

namespace wmrlab {

enum class FuzzyKind { kType1, kIntervalType2 };
enum class TypeReduction { kKarnikMendel, kNieTan };

struct FuzzyRuleBaseParams {
  int inputs = 2;                // n
  int sets_per_input = 5;        // m ≥ 2
  double width = 0.6;            // σ / Δ, > 0
  double footprint = 0.0;        // fou in [0, 1], IT2 only (1: the lower sets are spikes)
  FuzzyKind kind = FuzzyKind::kType1;
  TypeReduction type_reduction = TypeReduction::kKarnikMendel;  // IT2 only
};

// The centroid of an interval type-2 set with consequents `y` and firing intervals
// [lower, upper] (0 ≤ lower ≤ upper, Σ upper > 0; lower may be all zero): its ends and the
// bases with y_l = ξ_lᵀ y, y_r = ξ_rᵀ y.
struct IntervalCentroid {
  double left = 0, right = 0;
};
// Scratch for KarnikMendelCentroid: the sort order and the backward tail sums (no allocation
// once reserved for the rule count).
struct KarnikMendelScratch {
  struct Sum {
    double num = 0, den = 0;  // Σ f_j y_j, Σ f_j
  };
  std::vector<int> order;
  std::vector<Sum> lower_tail, upper_tail;
  void Reserve(int count) {
    order.reserve(static_cast<std::size_t>(count));
    lower_tail.reserve(static_cast<std::size_t>(count) + 1);
    upper_tail.reserve(static_cast<std::size_t>(count) + 1);
  }
};
IntervalCentroid KarnikMendelCentroid(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                      const Eigen::VectorXd& y, KarnikMendelScratch& scratch,
                                      Eigen::VectorXd* left_basis = nullptr, Eigen::VectorXd* right_basis = nullptr);

class FuzzyRuleBase {
 public:
  // `ranges`: the scale of each input (> 0), one per input.
  FuzzyRuleBase(FuzzyRuleBaseParams params, std::vector<double> ranges);

  int rule_count() const { return rule_count_; }
  int input_count() const { return params_.inputs; }
  const FuzzyRuleBaseParams& params() const { return params_; }
  // The rule whose every set is centred at 0 (the "zero error" rule) when m is odd, else the
  // rule nearest to it: a representative weight to plot.
  int central_rule() const { return central_rule_; }

  // Firing intervals at x (type-1: lower = upper).
  void Fire(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::VectorXd& lower, Eigen::VectorXd& upper) const;

  // y = ξ(x)ᵀφ; writes ξ to `basis` (sized rule_count()).
  double Evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& phi, Eigen::VectorXd& basis);

 private:
  FuzzyRuleBaseParams params_;
  std::vector<double> inverse_ranges_;
  std::vector<double> centres_;
  int rule_count_ = 0, central_rule_ = 0;
  double sigma_lower_ = 0, sigma_upper_ = 0;
  // Scratch, sized once.
  Eigen::VectorXd lower_, upper_, left_basis_, right_basis_;
  mutable std::vector<double> membership_lower_, membership_upper_;  // per input × set (Fire's scratch)
  KarnikMendelScratch centroid_scratch_;
};

}  // namespace wmrlab

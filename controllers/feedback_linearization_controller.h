#pragma once
// C5 `fl`, `adaptive-fl`, `arfl-pid` — adaptive-robust feedback linearisation of the look-ahead
// point (paper 002, Shojaei, Shahri, Tabibian 2010, eqs. 16-45; docs/models.md C5).
//
// Output y = [x + L cos φ, y + L sin φ] (eq. 16); with the velocity-level model
// ν̇ = ξ(ν) + Θ Π u + δ of controllers/models/plant_models.h and the maths of
// controllers/models/look_ahead_output.h:
//   u = D̂⁻¹ (η − L̂_f² h)                                        (eq. 18)
//   η = ÿ_r − k_p e − k_v ė − k_a ∫e + v_R,    e = y − y_r       (eq. 24; the PID outer law)
//   ε = E1 = ė + β1 e + β2 ∫e                                     (eq. 26; the filtered error)
//   ϑ̂̇ = Γ1 (Wᵀ E1 − σ1 (ϑ̂ − ϑ0))                                 (eq. 40; σ-modification)
//   α̂̇ = Γ2 (Yᵀ ‖E1‖ − σ2 (α̂ − α0)),  ρ̂ = Y α̂,  Y = [1, ‖ν‖, ‖ν‖²]  (eqs. 39-40)
//   v_R = −E1 ρ̂² / (ρ̂ ‖E1‖ + γ)                                  (eq. 45; the robust term)
// The error then obeys ë + k_v ė + k_p e + k_a ∫e = W ϑ̃ + T δ + v_R (eq. 25), whose transfer
// function to E1 is H(s) = (s² + β1 s + β2) / (s³ + k_v s² + k_p s + k_a) (eq. 27).
// The three controllers (paper 002's Fig. 3 comparison):
//   fl           the PID law with the fixed nominal ϑ0: no adaptation, no v_R
//   adaptive-fl  adapts ϑ̂ (eq. 40's first law) with a PD outer law (k_a = β2 = 0, no ∫e), no v_R
//   arfl-pid     the whole of Theorem 1: PID, adaptation, adaptive bound ρ̂ and v_R
//
// Gain rules, checked when the controller is resolved and built (ValidationError naming the
// field, the values and the rule):
//   fl:          k_p, k_v > 0, k_a ≥ 0 and k_p k_v > k_a (s³ + k_v s² + k_p s + k_a Hurwitz)
//   adaptive-fl: H(s) = (s + β1)/(s² + k_v s + k_p) is SPR  ⇔  0 < β1 < k_v
//   arfl-pid:    H(s) above is SPR ⇔ k_p k_v > k_a (Hurwitz), 0 < β1 < k_v, β2 > 0, k_a > 0, and the
//                polynomial Re[N(jω) D(−jω)] = (k_v − β1) ω⁴ + (β1 k_p − β2 k_v − k_a) ω² + β2 k_a
//                positive for all ω: β1 k_p − β2 k_v − k_a ≥ 0, or its discriminant
//                (β1 k_p − β2 k_v − k_a)² < 4 (k_v − β1) β2 k_a. Paper 002's eq. 29 is the special
//                case β1 = k_p/k_v, β2 = k_a/k_v, where this reads k_p < k_v², k_p k_v > k_a and
//                k_p² ≥ 2 k_a k_v; its gains k_p = 1, k_v = 2, k_a = 0.2, β1 = 0.5, β2 = 0.1 pass.
// Safeguard not in the paper: the input-gain estimates θ̂1, θ̂2 are projected onto
// θ̂_i ≥ min_gain_fraction · θ0_i so that D̂ stays invertible (a projection only removes
// components of the update that point out of the set, so the Lyapunov argument is kept), and α̂ ≥ 0.
// Discretisation: ∫e by the rectangle rule and ϑ̂, α̂ by explicit Euler at the control period;
// the regressor W of an update uses the input ū applied over the interval just ended.
//
// Inputs: the observed pose and velocity ν = observation.velocity (paper 002's Assumption 1:
// all states measured; a ValidationError at construction if the plant does not measure it) and
// the reference's position, velocity and acceleration as y_r, ẏ_r, ÿ_r (the reference is the
// path of the look-ahead point).
// Output: velcmd: [v1_ref, v2_ref] (m/s, rad/s); diffdrive: [τ_R, τ_L] (N·m) or, with motors,
// the armature voltages [u_R, u_L] (V) — paper 002's theory section.
// Parameters (defaults: paper 002's experiment):
//   look_ahead L [m] > 0 (0.2; the paper gives none), kp [1/s²] (1), kv [1/s] (2), ka [1/s³] (0.2),
//   beta1 [1/s] (0.5), beta2 [1/s²] (0.1), period [s] (0.01),
//   nominal ϑ0 = [θ1, θ2, p1, p2, p3, p4] (empty: the plant's own values — velcmd at t = 0, diffdrive
//     from its model; give a guess to model "no knowledge of the parameters"),
//   adaptation_gain Γ1 (6, diagonal), sigma1, min_gain_fraction; bound_gain Γ2 (3, diagonal),
//   sigma2, bound_initial α0 (3), gamma [m²/s³] (tunable: the gains Γ, σ, γ;
//   γ adds to ρ̂ ‖E1‖ in v_R, (m/s²)(m/s)).
// Diagnostics: look_ahead_x, look_ahead_y (the point y, for the canvas), look_ahead_error_x,
// look_ahead_error_y, look_ahead_error (e = y − y_r and ‖e‖), eta_x, eta_y; with an integral
// integral_x, integral_y; adaptive: filtered_error_x, filtered_error_y, theta1_hat, theta2_hat,
// p1_hat .. p4_hat; arfl-pid: alpha1_hat .. alpha3_hat, rho_hat, robust_x, robust_y.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "controllers/models/plant_models.h"
#include "controllers/controller_catalog.h"
#include "controllers/schema_tuned_controller.h"

namespace wmrlab {

class FeedbackLinearizationController final : public SchemaTunedController {
 public:
  enum class Variant { kPlain, kAdaptive, kAdaptiveRobustPid };

  // `params` as Resolve returned them. Throws ValidationError for a plant it cannot drive and for
  // gains that break the rules above.
  FeedbackLinearizationController(Variant variant, const nlohmann::json& params, const ControllerContext& context);

  static const ParameterSchema& Schema(Variant variant);
  static nlohmann::json Resolve(Variant variant, const nlohmann::json& params, const std::string& pointer,
                                ValidationIssues& issues);
  // The gain rules alone, on resolved parameters (issues at pointer/<field>).
  static void CheckGains(Variant variant, const nlohmann::json& resolved, const std::string& pointer,
                         ValidationIssues& issues);
  static const char* Name(Variant variant);

  std::string type() const override { return Name(variant_); }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override;

  void Reset(const Observation& first, const ReferencePoint& reference) override;
  void Compute(const ControllerInput& in, ControllerOutput& out) override;

  const VelocityParameters& estimate() const { return estimate_; }
  const VelocityParameters& nominal() const { return nominal_; }

 private:
  bool adapts() const { return variant_ != Variant::kPlain; }
  bool integrates() const { return variant_ != Variant::kAdaptive; }
  bool robust() const { return variant_ == Variant::kAdaptiveRobustPid; }
  void ReadTunables() override;

  Variant variant_;
  Eigen::Matrix2d mixing_inverse_;  // Π⁻¹
  std::string input_unit_;          // the plant's input unit, for the units of θ̂1, θ̂2
  double period_ = 0.01;
  double step_ = 0.01;  // integration interval of ∫e and the adaptive laws
  double look_ahead_ = 0.2;
  double kp_ = 1, kv_ = 2, ka_ = 0, beta1_ = 0, beta2_ = 0;
  VelocityParameters nominal_ = VelocityParameters::Zero();
  VelocityParameters adaptation_gain_ = VelocityParameters::Zero();
  double sigma1_ = 0, min_gain_fraction_ = 0.1;
  Eigen::Vector3d bound_gain_ = Eigen::Vector3d::Zero(), bound_initial_ = Eigen::Vector3d::Zero();
  double sigma2_ = 0, gamma_ = 0.01;

  // Memory restored by Reset.
  VelocityParameters estimate_ = VelocityParameters::Zero();
  Eigen::Vector3d bound_estimate_ = Eigen::Vector3d::Zero();
  Eigen::Vector2d integral_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d last_mixed_input_ = Eigen::Vector2d::Zero();
  bool first_tick_ = true;
};

// `fl`, `adaptive-fl` and `arfl-pid` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry FlEntry();
ControllerCatalog::Entry AdaptiveFlEntry();
ControllerCatalog::Entry ArflPidEntry();

}  // namespace wmrlab

#pragma once
// C6 `smc` — joint-space sliding-mode control of the wheeled mobile manipulator (paper 003,
// eqs. 15-17 without the impedance term; docs/models.md C6).
//
// Sliding surface (eq. 15) on q = [θ_R, θ_L, θ_1, θ_2] with e = q_r − q:
//   s = Λ_1 ė + Λ_2 e,   Λ_1, Λ_2 diagonal positive.
// Law (eq. 17, τ = B̃⁻¹(τ_q + τ_s) with B̃ = I for this plant):
//   q̇_s = q̇_r + Λ e,  q̈_s = q̈_r + Λ ė,  Λ = Λ_1⁻¹ Λ_2
//   τ = M̃(q) q̈_s + C̃(q, q̇) q̇_s + G̃(q) + ℜ sgn(s)
// With V = ½ σᵀ M̃ σ, σ = Λ_1⁻¹ s = ė + Λ e (the paper's eq. 18) and the skew-symmetry of
// dM̃/dt − 2C̃, V̇ = −Σ ℜ_i |σ_i| + σᵀ τ̃_d ≤ 0 whenever ℜ_i exceeds the disturbance on coordinate i.
// The paper prints τ_q = M̃(Λ_1 + Λ_2) ẍ_d + C(ẋ_d + Λ_2 e) + G; that garbled line is read as the
// standard equivalent control above (the one its Lyapunov argument needs).
// Boundary layer: with boundary_layer φ > 0, sgn(s) becomes sat(s/φ) (no chattering, error within
// the layer); φ = 0 is the paper's sign law.
//
// Inputs: the wmm's measured q, q̇ (Observation::extra), its pose, the end-effector reference.
// Output: τ (N·m). Parameters: lambda1 [-] and lambda2 [1/s] (4 each, tunable), gain ℜ [N·m]
// (4, paper: diag(150, 150, 50, 50), tunable), boundary_layer [rad/s] ≥ 0 (tunable),
// joint1_target [rad], model_scale (> 0: the controller's M̃, C̃, G̃ are the plant's times this),
// period [s]. Diagnostics: the reference diagnostics and s_r, s_l, s_1, s_2.

#include <string>
#include <vector>

#include "controllers/controller_catalog.h"
#include "controllers/schema_tuned_controller.h"
#include "controllers/models/wmm_joint_reference.h"
#include "sim/wmm_model.h"

namespace wmrlab {

struct SlidingModeGains {
  Vector4 lambda1 = Vector4::Ones();
  Vector4 lambda2 = Vector4::Constant(10.0);
  Vector4 gain = Vector4(150.0, 150.0, 50.0, 50.0);
  double boundary_layer = 0.0;
};

// τ of the law above for the target (q_o, q̇_o, q̈_o) and the state (q, q̇) with the model terms
// at that state (scaled by model_scale); writes s.
Vector4 SlidingModeTorque(const WmmTerms& terms, double model_scale, const SlidingModeGains& gains, const Vector4& q_target,
                          const Vector4& rate_target, const Vector4& acceleration_target, const Vector4& q,
                          const Vector4& rate, Vector4& surface);

// The schema entries shared by smc and dcic.
void AddSlidingModeParameters(ParameterSchema& schema, double default_boundary_layer);
SlidingModeGains ReadSlidingModeGains(const nlohmann::json& params);
// The diagnostics of the sliding surface s = Λ1 ė + Λ2 e shared by smc and dcic: s_r, s_l, s_1,
// s_2 in rad/s (e in rad, Λ1 dimensionless, Λ2 in 1/s).
void AppendSlidingSurface(std::vector<ChannelSpec>& channels);

// `smc` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry WmmSlidingModeEntry();

}  // namespace wmrlab

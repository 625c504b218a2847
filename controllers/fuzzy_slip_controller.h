#pragma once
// C7 `fuzzy-t1`, `fuzzy-it2` — adaptive fuzzy two-loop control of a differential drive under
// wheel slip and disturbances (paper 004, eqs. 5-13; docs/models.md C7). The two controllers are this
// one class with a type-1 or an interval type-2 fuzzy approximator on the same rule base
// (controllers/numerics/fuzzy_system.h), so that they differ in nothing else.
//
// Outer loop (position, paper 004 eqs. 5-13). The axle midpoint M tracks the reference point C:
//   e_p = R(θ)ᵀ (p_C − p_M),   ė_p = R(θ)ᵀ ṗ_C + h u + d_p,   u = [φ̇_R, φ̇_L] (wheel speeds)
//   h = [[(e_p2/b − 1) r/2, −(e_p2/b + 1) r/2], [−e_p1 r/(2b), e_p1 r/(2b)]],  det h = −e_p1 r²/(2b)
//   d_p = [(ċ_R − ċ_L) e_p2/(2b) − (ċ_R + ċ_L)/2,  −(ċ_R − ċ_L) e_p1/(2b) − η̇]  (slip: unknown)
//   u = −h⁻¹ R(θ)ᵀ ṗ_C  +  ξ_p(e_p)ᵀ φ_p  −  h⁻¹ (Λ1 e_p + Λ2 ∫e_p)          (eqs. 8, 12)
//   φ̇_p,i = −γ_p ξ_p,i (hᵀ e_p)_i − σ φ_p,i                                   (eq. 13)
// which gives ė_p = −Λ1 e_p − Λ2 ∫e_p + h (ξᵀφ_p) + d_p, and with
// V = ½ e_pᵀe_p + ½ Λ2 ‖∫e_p‖² + Σ φ̃ᵢᵀφ̃ᵢ / (2γ_p) the cross term eᵀ h ξᵀφ̃ is cancelled by the
// adaptive law (the σ-modification σ ≥ 0 is ours, 0 recovers the paper's law; it keeps the
// weights bounded while the slip, which is not a function of e_p, keeps changing).
// The switch near the singularity (eq. 11): h is singular at e_p1 = 0. The paper switches to
// another law inside |e_p1| < λ; its printed form is garbled in our copy, so we state ours:
// inside the band h (in the feedforward, the feedback and the adaptive law alike) is evaluated
// with e_p1 = +λ. Row 1 of h does not depend on e_p1, so ė_p1 = −Λ1 e_p1 − … still holds there;
// row 2 becomes (e_p1/λ)× the commanded one: the turn rate ω = (q2 + …)/λ then steers the
// heading so that the lateral error decays (a look-ahead of λ in effect). `band` chooses where:
//   forward (default): e_p1 < λ, so a target just behind never makes the robot reverse;
//   symmetric: |e_p1| < λ, the paper's band; beyond −λ the law drives backwards towards the
//     target, and after an overshoot it turns the robot round (measured in the preset's
//     description). Using sgn(e_p1)·λ inside the band flips the sign of the heading loop at
//     every crossing of e_p1 = 0 (we tried it: forwards-backwards flips), so we do not.
// The diagnostic `singular_band` is 1 while the band is in force. The wheel-speed command is
// clamped to ±wheel_speed_limit.
//
// Inner loop (wheel velocity). Wheel speeds w = X ν (encoders; X = [[1, b], [1, −b]]/r):
//   ẇ = g τ − X M̂⁻¹ Ĉ(ν) ν + d_v,   g = X M̂⁻¹ B̄   (from P2: M̄ ν̇ + C̄ ν = B̄ (τ − τ_d))
//   e_v = w_d − w,   ė_v = ẇ_d + X M̂⁻¹ Ĉ ν − g τ − d_v,   so h_v = −g and
//   τ = g⁻¹ (ẇ_d + X M̂⁻¹ Ĉ(ν) ν)  +  ξ_v(e_v)ᵀ φ_v  −  h_v⁻¹ (Λ1v e_v + Λ2v ∫e_v)
//   φ̇_v,i = −γ_v ξ_v,i (h_vᵀ e_v)_i − σ φ_v,i
// (the same structure as the outer loop: feedforward, fuzzy compensation of the unknown τ_d,
// friction and model error, PI-like feedback). ẇ_d is the backward difference of w_d through a
// first-order filter (rate_filter_time_constant): the outer law has no closed-form derivative.
// The paper's dynamic model (its eq. 3) also has slip accelerations acting on the body; P2 has
// slip in its kinematics only (docs/models.md), so the inner loop sees τ_d and the model error.
//
// Fuzzy approximators: inputs e_p (scaled by position_input_range) and e_v (scaled by
// velocity_input_range), sets_per_input Gaussian sets each (sets² rules), width relative to
// the set spacing; for fuzzy-it2 the width is uncertain in [σ(1 − fou), σ(1 + fou)] and
// the output is type-reduced by the exact Karnik-Mendel centroid. One weight vector per output
// channel (right, left), all weights start at 0.
//
// Inputs: observed pose and [v, ω] (diffdrive with measure_velocity; ValidationError otherwise),
// the reference's position and velocity ẋ_r, ẏ_r (its heading is not used: the paper tracks a
// point). Output: [τ_R, τ_L] (N·m), or armature voltages (V) when the plant has DC motors.
// Parameters (units): lambda_1, lambda_2 [1/s, 1/s²] outer PI gains; lambda_band λ [m];
// velocity_lambda_1, velocity_lambda_2 [1/s, 1/s²]; gamma_position, gamma_velocity adaptation
// gains; leakage σ [1/s]; position_input_range [m], velocity_input_range [rad/s];
// sets_per_input, width, footprint (fuzzy-it2 only); wheel_speed_limit [rad/s];
// rate_filter_time_constant [s]; model_scale; period [s]; true_disturbances (diagnostics only).
// Diagnostics: e_p1, e_p2, singular_band, wheel_speed_ref_right/left, wheel_speed_right/left,
//   wheel_speed_error_right/left, v_d, omega_d, fuzzy_position_right/left (rad/s),
//   fuzzy_velocity_right/left (N·m), weight_norm_position_right/left, weight_norm_velocity_right/left,
//   weight_centre_position_right/left, weight_centre_velocity_right/left (the weight of the
//   zero-error rule), and with true_disturbances: slip_right, slip_left, slip_lateral (m/s),
//   tau_d_true_right, tau_d_true_left (N·m).

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `fuzzy-t1` and `fuzzy-it2` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry FuzzyT1Entry();
ControllerCatalog::Entry FuzzyIt2Entry();

}  // namespace wmrlab

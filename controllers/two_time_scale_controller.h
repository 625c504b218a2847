#pragma once
// C4 `two-time-scale` — backstepping with a fast disturbance estimator (paper 000, section A,
// eqs. 15-16; paper 001, eqs. 9-10; docs/models.md C4).
//
// Kinematic virtual velocity (Kanayama's law, the outer loop of paper 000's Fig. 1):
//   ν_d = [v_d, ω_d] = [v_r cos θ_e + k1 x_e,  ω_r + k2 v_r y_e + k3 sin θ_e]
// and its time derivative along the measured motion (x_e, y_e, θ_e as in sim/types.h):
//   ẋ_e = ω y_e − v + v_r cos θ_e,  ẏ_e = −ω x_e + v_r sin θ_e,  θ̇_e = ω_r − ω
//   v̇_d = v̇_r cos θ_e − v_r sin θ_e θ̇_e + k1 ẋ_e,   ω̇_d = ω̇_r + k2 (v̇_r y_e + v_r ẏ_e) + k3 cos θ_e θ̇_e
// Inner loop: computed torque τ = B̄⁻¹(M̂ u + Ĉ(ν) ν) turns the plant into z = ν, ż = u + Δ, with
// Δ = −M̄⁻¹ B̄ τ_d + (model error, friction) the lumped disturbance. Then (eq. 15)
//   u = u* + l,   u* = [v̇_d + x_e − Q2 ṽ,  ω̇_d + sin θ_e − Q3 ω̃],   [ṽ, ω̃] = ν − ν_d
// which, with V = ½(x_e² + y_e²) + (1 − cos θ_e)/k2 + ½ṽ² + ω̃²/(2 k2), gives
//   V̇ = −k1 x_e² − (k3/k2) sin² θ_e − Q2 ṽ² − (Q3/k2) ω̃² + ṽ (Δ1 + l1) + ω̃ (Δ2 + l2)/k2.
// (Paper 000 prints e1 cos θ + e2 sin θ = x_e and e3 in u*, and extra −v̇_r, −ω̇_r terms from
// its own choice of virtual velocity; with Kanayama's ν_d and this V the cross terms are x_e
// and sin θ_e, and ν̇_d already carries v̇_r, ω̇_r.)
// Fast estimator (eq. 16), the second time scale ε:
//   l = (ẑ − z)/ε,   dẑ/dt = −(ẑ − z)/ε + u        (ż_d of the paper is 0 here: z = ν itself)
// so w = ẑ − z obeys ẇ = −w/ε − Δ and l → −Δ within a few ε: the estimate of Δ is −l, and of
// the wheel torque disturbance τ̂_d = B̄⁻¹ M̂ l (from Δ = −M̄⁻¹ B̄ τ_d).
// Discretisation: explicit Euler at the control period h. With the zero-order hold this is
// exact for a constant Δ (w_{k+1} = (1 − h/ε) w_k − h Δ), and stable only for ε > h/2, which is
// checked. Optional low-pass filter on l (paper 000's Fig. 5 "using filter" against Fig. 4 "no
// filter"): l_f ← l + (l_f − l) e^{−h/T_f}, and u = u* + l_f. The estimator always integrates
// the u actually applied, so the filter does not change what l converges to; it only keeps the
// 1/ε-amplified measurement noise of z out of the torque.
//
// Inputs: observed pose and velocity ν (diffdrive with measure_velocity; ValidationError
// otherwise), the reference's pose, v_r, ω_r, v̇_r, ω̇_r.
// Output: [τ_R, τ_L] (N·m), or armature voltages (V) when the plant has DC motors.
// Parameters:
//   k1 [1/s], k2 [1/m²], k3 [1/s] > 0 (2, 4, 4: the linearised lateral mode s² + k3 s + k2 v_r²
//     critically damped at v_r = 1 m/s, paper 000's sine reference), tunable
//   q2, q3 [1/s] > 0 (5, 5), tunable
//   epsilon [s] > 0 (0.02), the fast time scale
//   filter_time_constant [s] ≥ 0 (0 = no filter), tunable
//   period [s] (0 = every integration step)
//   model_scale > 0: M̂ = model_scale M̄, Ĉ = model_scale C̄ (1)
//   true_disturbance {"type", "params"} (optional): a disturbance spec of the scenario's catalog,
//     evaluated at the observation time ONLY for the diagnostic channels tau_d_true_right/left,
//     so a chart can put the estimate next to the truth; the law never reads it. Give the same
//     spec as the scenario's disturbance (the presets do, and their test checks it).
// Diagnostics: v_d, omega_d, v_d_rate, omega_d_rate, v_error, omega_error (ν − ν_d),
//   l_v, l_omega (raw l), l_applied_v, l_applied_omega (filtered when the filter is on),
//   disturbance_estimate_v, disturbance_estimate_omega (Δ̂ = −l_applied, m/s², rad/s²),
//   tau_d_estimate_right, tau_d_estimate_left (B̄⁻¹ M̂ l_applied, N·m),
//   and with true_disturbance: tau_d_true_right, tau_d_true_left (N·m).

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `two-time-scale` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry TwoTimeScaleEntry();

}  // namespace wmrlab

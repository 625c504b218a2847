#pragma once
// `computed-torque` — inner velocity-tracking loop for the dynamic differential drive (the
// dynamic half of paper 000's cascade, Fig. 1; docs/models.md P2 for the model):
//   e = ν_d − ν,   z = ∫ e dt   (rectangle rule at the control period)
//   τ = B̄⁻¹ ( M̂ (ν̇_d + K_p e + K_i z) + Ĉ(ν) ν + F̂(ν) )
// With an exact model (M̂ = M̄, Ĉ = C̄, F̂ = F) and no disturbance the velocity error obeys
// ë + K_p ė + K_i e = 0 per channel; a slowly varying torque disturbance τ_d is rejected by the
// integral term (e → M̄⁻¹ B̄ τ_d filtered by s / (s² + K_p s + K_i)).
// Nominal model: the plant's DiffDriveModel, with M̂ = model_scale · M̄ and Ĉ = model_scale · C̄
// (a mass/inertia error scales both, since C̄ = m_c d [..]); F̂ = F when friction_compensation,
// else 0. With DC motors (plant param motors = true) the output is the armature voltage that
// produces τ at the measured velocity: u_a = (τ + k2 X ν) / k1 (inverse of τ = k1 u_a − k2 X ν,
// nominal motor constants, not scaled). No anti-windup: the plant's torque/voltage limit clips
// the command after this law.
//
// Inputs: the measured velocity ν = observation.velocity (a ValidationError at construction if
// the plant is not `diffdrive` or does not measure velocity); ν_d = *input.desired and
// ν̇_d = *input.desired_rate (0 when null) inside a cascade; used alone it tracks the
// reference's own velocity: ν_d = [v_r, ω_r], ν̇_d = [v̇_r, ω̇_r] (open loop in the pose).
// Output: [τ_right, τ_left] (N·m), or [u_right, u_left] (V) with motors.
// Parameters:
//   kp [1/s] (2, for [v, ω]), ki [1/s²] (2), tunable; defaults [10, 10], [25, 25]: a double pole
//     at −5 rad/s per channel
//   period [s]  0 = every integration step (default)
//   model_scale [-] > 0  scales the controller's nominal M̄ and C̄ (robustness tests), default 1
//   friction_compensation  include the nominal friction F̂(ν), default true
// Diagnostics: v_error, omega_error (ν_d − ν), v_integral, omega_integral (z).

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `computed-torque` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry ComputedTorqueEntry();

}  // namespace wmrlab

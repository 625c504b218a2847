#pragma once
// C0 `kanayama` — Kanayama's kinematic tracking law (Kanayama et al., 1990; paper 000 uses it as
// the tube MPC's terminal controller, Remark 3; docs/models.md C0):
//   [x_e, y_e, θ_e] = R(θ)ᵀ [x_r − x, y_r − y], wrap(θ_r − θ)      (paper 000 eq. 5)
//   v = v_r cos θ_e + k1 x_e
//   ω = ω_r + k2 v_r y_e + k3 sin θ_e
// then optionally clipped to |v| ≤ max_speed, |ω| ≤ max_turn_rate (0 = no limit).
// The linearised error has the lateral mode s² + k3 s + k2 v_r² (and x_e decays at k1), so the
// defaults k1 = 1, k2 = 4, k3 = 2 are critically damped at v_r = 0.5 m/s.
//
// Inputs: the observed pose and the ReferencePoint (pose, v_r, ω_r); it ignores
// ControllerInput::desired.
// Output: command [v (m/s), ω (rad/s)] — the input of the `unicycle` plant, or the desired
// velocity of a cascade's inner loop. Its catalog entry declares the plants it drives (unicycle,
// velcmd), so the catalog refuses the torque-driven `diffdrive` (use it as a cascade's outer there).
// Parameters:
//   k1 [1/s], k2 [1/m²], k3 [1/s]  > 0, tunable
//   period [s]  control period, default 0.01 (0 = every integration step)
//   max_speed [m/s], max_turn_rate [rad/s]  ≥ 0, tunable, 0 = no saturation
// Diagnostics: x_e, y_e, theta_e as this controller measured them (from the observation, so
// with sensor noise), named kanayama_x_e, kanayama_y_e, kanayama_theta_e.

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `kanayama` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry KanayamaEntry();

}  // namespace wmrlab

#pragma once
// C6 `pid` — joint-space PID for the wheeled mobile manipulator (paper 003, section IV: the
// baseline with k_p = 100, k_i = 20, k_d = 15; docs/models.md C6).
//
//   e = q_r − q,  ė = q̇_r − q̇,   τ = k_p e + k_i ∫e dt + k_d ė  (+ G̃(q) with gravity_compensation)
// on q = [θ_R, θ_L, θ_1, θ_2], the same gains on every coordinate (the paper gives one set).
// q_r, q̇_r come from the inverse kinematics of the end-effector reference
// (controllers/models/wmm_joint_reference.h). The integral is the rectangle rule at the control step.
//
// Inputs: Observation::extra of the wmm (measured q, q̇, noisy when the plant says so), the
// reference's end-effector extra. Output: τ = [τ_R, τ_L, τ_1, τ_2] (N·m).
// Parameters: kp [N·m/rad], ki [N·m/(rad·s)], kd [N·m·s/rad] ≥ 0, tunable; joint1_target [rad];
//   gravity_compensation (false: the paper's plain PID); period [s] (0 = every step).
// Diagnostics: the joint and platform references and the joint errors
//   (controllers/models/wmm_plant_model.h).

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `pid` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry WmmPidEntry();

}  // namespace wmrlab

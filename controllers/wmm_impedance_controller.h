#pragma once
// C6 `dcic` — dual closed-loop impedance control of the wheeled mobile manipulator (paper 003,
// section III, Fig. 2, eqs. 13-17; docs/models.md C6).
//
// Outer loop, impedance (eq. 13), per end-effector direction i in the world frame:
//   M_i Δẍ + C_i Δẋ + K_i Δx = F_d − F_f,   F_f = −F̂  (F̂: estimated force ON the end effector,
//   so F_f is the force the robot applies to the environment, the paper's feedback force)
// integrated at the control step (semi-implicit Euler) in the directions marked compliant
// (default x only: the wall's normal; the others keep Δx = 0). The corrected end-effector
// target x_o = x_d + Δx is mapped to the arm joints through the damped least-squares inverse of
// the arm's columns J_a of the end-effector Jacobian: [θ_1, θ_2]_o = [θ_1, θ_2]_r + J_a⁺Δx (and
// likewise for rates and accelerations; q_r from controllers/models/wmm_joint_reference.h). Only the arm
// complies: a lasting wheel-angle offset would turn the nonholonomic platform and drift it. The paper's impedance torque τ_i = −M̃_i Λ_1 Δẍ − C̄_i Δẋ
// (eq. 17) is this correction's share of the inner law's M̃ q̈_s + C̃ q̇_s.
// Inner loop, sliding mode fed by the EKF (eq. 14, controllers/models/wmm_state_estimator.h): the law
// of controllers/wmm_sliding_mode_controller.h on (q_o, q̇_o, q̈_o) with the estimated q̂, q̂̇
// in place of the raw measurements, plus, with force_feedforward, −J_eᵀ F̂ (the estimated
// external force compensated). The paper says the EKF "eliminates chattering" while keeping
// R sgn(s); a sign law switches at full R whatever filters s, so the default here is a
// boundary layer (sat(s/φ), φ = 30 rad/s, stable at 1 kHz for the lightest joint); φ = 0 gives
// the sign law.
//
// Inputs: the wmm's observation (q, q̇, accelerometer, force sensor: Observation::extra), the
// end-effector reference. Output: τ (N·m).
// Parameters: the sliding-mode ones (lambda1, lambda2, gain, boundary_layer, joint1_target,
//   model_scale, period); impedance_mass [kg], impedance_damping [N·s/m], impedance_stiffness
//   [N/m] (3 each, tunable), desired_force [N] (3, tunable), compliant [0/1] (3);
//   force_feedforward (true); the EKF's noise stds (encoder_std, rate_std, acceleration_std,
//   force_std) and process stds (process_acceleration_std, process_force_std).
// Diagnostics: the reference diagnostics, s (4), the estimates est_theta_1, est_theta_2,
//   est_theta_r_dot .. est_theta_2_dot, est_force_x/y/z, the feedback force feedback_force_x/y/z
//   (F_f), the impedance correction impedance_dx/dy/dz and the inner loop's end-effector error
//   inner_error_x/y/z = x_o − x̂ (the paper's e = x_o − x of eq. 15, against the corrected target).

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `dcic` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry WmmImpedanceEntry();

}  // namespace wmrlab

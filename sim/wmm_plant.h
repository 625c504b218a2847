#pragma once
// P4 `wmm`: wheeled mobile manipulator (paper 003; docs/models.md P4). The rigid-body model is
// sim/wmm_model.h; this file adds the state, the contact environment and the sensors.
//
// State (17): [x, y, φ, θ_R, θ_L, θ_1, θ_2, θ̇_R, θ̇_L, θ̇_1, θ̇_2, a_s (3), F_s (3)]
//   pose of the axle midpoint (m, m, rad), wheel and joint angles (rad) and rates (rad/s), and the
//   states of the two sensors (first-order lags of time constant T_s): the end effector's
//   accelerometer a_s (m/s², world frame) and its force sensor F_s (N, force ON the end effector).
// Input (4): τ = [τ_R, τ_L, τ_1, τ_2] (N·m), optionally saturated at max_torque.
//
//   (M̃ + M_m j_xᵀ j_x) q̈ = τ − C̃ q̇ − G̃ − F_v q̇ + J_eᵀ F − M_m j_xᵀ (J̇_e q̇)_x,
//   ȧ_s = (p̈_e − a_s)/T_s,   Ḟ_s = (F_total − F_s)/T_s,   p̈_e = J_e q̈ + J̇_e q̇,
// with F_v a viscous friction on each free coordinate and j_x the first row of J_e.
//
// Contact environment (paper 003 eq. 20): a wall at x = x_w whose normal points to −x. While the
// end effector is past it (δ = p_e,x − x_w ≥ 0) and the wall's spring-damper pushes
// (K_m δ + B_m ṗ_e,x > 0), the wall acts on the end effector with
//   F_x = −(M_m p̈_e,x + B_m ṗ_e,x + K_m δ),  F_y = F_z = 0
// (the wall's mass M_m moves with the end effector: it enters the inertia above) and the
// scenario's end-effector force disturbance (PlantDisturbance::force: the paper's
// [5 sin(0.2πt), 4 cos(0.8πt), 3 cos(0.2πt)] as three sine disturbances with target "force",
// plus optional gaussian ones) does not act; otherwise F = that disturbance.
// The paper prints eq. 20 as [M_m ẍ, B_m ẋ, K_m x]: we read it as this one-sided
// mass-damper-spring wall and give it no tangential friction. M_m, B_m, K_m are not in the paper.
//
// Sensors (Observation): pose [x, y, φ] with the scenario's sensor noise, and in `extra`
//   [q (4), q̇ (4), p_e (3), ṗ_e (3), a (3), F (3)]   (kObservation* below)
// with encoder_noise_std on q, rate_noise_std on q̇, acceleration_noise_std on a = a_s and
// force_noise_std on F = F_s; p_e and ṗ_e are the forward kinematics of the noisy pose, q and q̇.
// Noise comes from the scenario's sensor noise stream (seeded by the run's seed).
//
// Pose() (the simulator's planar tracking error) is the end effector's horizontal position
// with the platform heading; the state channels x, y, theta stay the axle midpoint's.
// Tracking (Plant::Tracking): errors ee_x_e, ee_y_e, ee_z_e (reference − actual end-effector
// position, world frame, m; paper 003's per-direction errors, given the error metrics), then the
// reference ee_x_ref, ee_y_ref, ee_z_ref (m). Outputs (Plant::Outputs, summarised under the run's
// "outputs" metrics): ee_x, ee_y, ee_z (m), wall_force (N, the wall's F_x while in contact: −(K_m δ + B_m ṗ_x)
// ≤ 0 plus the wall mass's −M_m p̈_x, read from the accelerometer state), penetration (m, ≥ 0), force_x, force_y, force_z (the
// force sensor's state F_s, N). The end-effector reference is the reference's
// `extra` [p_e,r (3), ṗ_e,r (3), p̈_e,r (3)] (sim/involute_helix_reference.h); without one
// the errors and references read 0.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/catalog.h"
#include "sim/plant.h"
#include "sim/wmm_model.h"

namespace wmrlab {

struct WmmParams {
  WmmGeometry geometry;
  Vector4 viscous_friction = Vector4::Zero();  // N·m·s/rad on θ_R, θ_L, θ_1, θ_2
  Vector4 max_torque = Vector4::Zero();        // N·m; 0 = no saturation
  double wall_x = 2.0;                         // x_w [m]
  double wall_mass = 0.1;                      // M_m [kg]
  double wall_damping = 20.0;                  // B_m [N s/m]
  double wall_stiffness = 500.0;               // K_m [N/m]
  double sensor_time_constant = 0.002;         // T_s [s]
  double encoder_noise_std = 0, rate_noise_std = 0, acceleration_noise_std = 0, force_noise_std = 0;
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();
  Vector4 initial_q = Vector4::Zero();     // [θ_R, θ_L, θ_1, θ_2]
  Vector4 initial_rates = Vector4::Zero();
};

// Layout of Observation::extra.
inline constexpr int kObservationQ = 0, kObservationRates = 4, kObservationEe = 8, kObservationEeVelocity = 11,
                     kObservationAcceleration = 14, kObservationForce = 17, kObservationSize = 20;
// Layout of the reference's extra that the plant reads.
inline constexpr int kReferenceEe = 0, kReferenceEeVelocity = 3, kReferenceEeAcceleration = 6, kReferenceEeSize = 9;

// The physical end-effector force at one instant: the wall's while in contact, else `disturbance`.
struct WmmContact {
  bool in_contact = false;
  double penetration = 0;  // δ ≥ 0
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  // without the wall's inertial part
};

class WmmPlant final : public DeclaredPlant {
 public:
  WmmPlant(WmmParams params, nlohmann::json resolved_params);
  PlantPorts ports() const override { return {kJointTorques, {kPoseSignal, kJointStateSignal, kEndEffectorSensors}}; }
  Eigen::VectorXd InitialState() const override;
  void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u, const PlantDisturbance& disturbance,
                  Eigen::VectorXd& dx) const override;
  void SaturateInput(Eigen::VectorXd& u) const override;
  void Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
               Observation& out) const override;
  bool WithinBounds(const Eigen::VectorXd& x) const override;
  double KineticEnergy(const Eigen::VectorXd& x) const override;
  // [p_e,x, p_e,y, φ]: the end effector's horizontal position with the platform heading, so the
  // simulator's x_e, y_e and position_error are the end effector's horizontal tracking error
  // (in the platform frame) against the involute-helix reference's planar path.
  Eigen::Vector3d Pose(const Eigen::VectorXd& x) const override;
  void Tracking(double t, const Eigen::VectorXd& x, const ReferencePoint& reference, std::span<double> out) const override;
  void Outputs(double t, const Eigen::VectorXd& x, std::span<double> out) const override;

  const WmmModel& model() const { return model_; }
  const WmmParams& params() const { return params_; }
  // The wall (or the disturbance) at end-effector position p and velocity ṗ.
  WmmContact Contact(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
                     const Eigen::Vector3d& disturbance) const;
  // q̈ and p̈_e at state x under torque τ and end-effector force disturbance (no allocation).
  void Accelerations(const Eigen::VectorXd& x, const Vector4& torque, const Eigen::Vector3d& disturbance, Vector4& qddot,
                     Eigen::Vector3d& ee_acceleration, Eigen::Vector3d& ee_force) const;

 private:
  WmmParams params_;
  WmmModel model_;
};

// The geometry and inertias from the plant's resolved parameters (the schema's names), for the
// plant and for the controllers' models of it.
WmmGeometry ReadWmmGeometry(const nlohmann::json& params);

// P4 `wmm` in the plant catalog (sim/plant_catalog.cc).
PlantCatalog::Entry WmmPlantEntry();

}  // namespace wmrlab

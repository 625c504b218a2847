#pragma once
// P2 `diffdrive`: dynamic differential-drive robot (papers 000, 001, 002, 004; docs/models.md P2).
//
// Generalized coordinates q = [x, y, θ] of the axle midpoint, body velocities ν = [v, ω]:
//   q̇ = S(q) ν (+ slip),   S = [[cos θ, 0], [sin θ, 0], [0, 1]]
//   M̄ ν̇ + C̄(ν) ν + F(ν) = B̄ (τ − τ_d(t))
//   m = m_c + 2 m_w,   I = I_c + m_c d² + 2 m_w b² + 2 I_m
//   M̄ = diag(m + 2 I_w / r²,  I + 2 I_w b² / r²)
//   C̄(ν) ν = [−m_c d ω²,  m_c d ω v]          (skew in ν: kinetic energy ½ νᵀ M̄ ν is conserved
//                                               with τ = 0, F = 0)
//   B̄ = (1/r) [[1, 1], [b, −b]],   τ = [τ_right, τ_left]
//   F(ν) = F_v ν + F_c tanh(ν / 1e-3)  (viscous plus Coulomb; tanh so the ODE stays Lipschitz)
// Optional DC motors (paper 002, inductance neglected): τ = k1 u_a − k2 X ν with
//   k1 = n K_τ / R_a,  k2 = n K_b k1,  X = [[1/r, b/r], [1/r, −b/r]] (wheel speeds from ν),
// and the input is then the armature voltage u_a, saturated at voltage_limit.
// Wheel slip (paper 004), exogenous: ẋ = ϑ cos θ − η̇ sin θ, ẏ = ϑ sin θ + η̇ cos θ,
//   θ̇ = ω + (ċ_R − ċ_L)/(2b), ϑ = v + (ċ_R + ċ_L)/2, from PlantDisturbance::slip.
// Defaults are paper 000's platform: r = 0.098 m, b = 0.2 m, d = 0.3 m, m_c = 22 kg, m_w = 2 kg,
// I_w = 0.02 kg·m², I_m = 0.005 kg·m²; the paper gives no I_c: 0.75 kg·m² is a uniform 22 kg box
// of 0.5 m × 0.4 m (m (a² + b²) / 12 = 22 · 0.41 / 12).

#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/catalog.h"
#include "sim/plant.h"
#include "sim/pose_velocity_plant.h"

namespace wmrlab {

struct DiffDriveModel {
  double m_c = 22.0;   // platform mass, kg
  double m_w = 2.0;    // mass of each wheel with its rotor, kg
  double I_c = 0.75;   // platform inertia about its centre of mass, kg·m²
  double I_w = 0.02;   // wheel inertia about its axle, kg·m²
  double I_m = 0.005;  // wheel inertia about a diameter, kg·m²
  double r = 0.098;    // wheel radius, m
  double b = 0.2;      // half track, m
  double d = 0.3;      // centre of mass ahead of the axle, m
  Eigen::Vector2d viscous_friction = Eigen::Vector2d::Zero();  // on [v, ω]: N·s/m, N·m·s/rad
  Eigen::Vector2d coulomb_friction = Eigen::Vector2d::Zero();  // on [v, ω]: N, N·m
  bool motors = false;
  double gear_ratio = 20.0;          // n
  double torque_constant = 0.05;     // K_τ, N·m/A
  double back_emf = 0.05;            // K_b, V·s/rad
  double armature_resistance = 1.0;  // R_a, Ω

  double TotalMass() const { return m_c + 2.0 * m_w; }
  double TotalInertia() const { return I_c + m_c * d * d + 2.0 * m_w * b * b + 2.0 * I_m; }
  // Diagonal of M̄.
  Eigen::Vector2d Inertia() const {
    return {TotalMass() + 2.0 * I_w / (r * r), TotalInertia() + 2.0 * I_w * b * b / (r * r)};
  }
  // C̄(ν) ν.
  Eigen::Vector2d CoriolisTimesVelocity(const Eigen::Vector2d& nu) const {
    return {-m_c * d * nu[1] * nu[1], m_c * d * nu[1] * nu[0]};
  }
  Eigen::Matrix2d InputMatrix() const {  // B̄
    Eigen::Matrix2d B;
    B << 1.0 / r, 1.0 / r, b / r, -b / r;
    return B;
  }
  Eigen::Vector2d Friction(const Eigen::Vector2d& nu) const;
  // Wheel angular speeds [φ̇_R, φ̇_L] = X ν.
  Eigen::Vector2d WheelSpeeds(const Eigen::Vector2d& nu) const {
    return {(nu[0] + b * nu[1]) / r, (nu[0] - b * nu[1]) / r};
  }
  double MotorGain() const { return gear_ratio * torque_constant / armature_resistance; }  // k1
  double BackEmfGain() const { return gear_ratio * back_emf * MotorGain(); }               // k2
  // Wheel torques from armature voltages: τ = k1 u_a − k2 X ν.
  Eigen::Vector2d MotorTorque(const Eigen::Vector2d& voltage, const Eigen::Vector2d& nu) const {
    return MotorGain() * voltage - BackEmfGain() * WheelSpeeds(nu);
  }
  // Voltages that produce torques τ at velocity ν (inverse of MotorTorque).
  Eigen::Vector2d VoltageFor(const Eigen::Vector2d& torque, const Eigen::Vector2d& nu) const {
    return (torque + BackEmfGain() * WheelSpeeds(nu)) / MotorGain();
  }
  // ν̇ for wheel torques τ (already net of τ_d).
  Eigen::Vector2d Acceleration(const Eigen::Vector2d& nu, const Eigen::Vector2d& torque) const {
    const Eigen::Vector2d force = InputMatrix() * torque - CoriolisTimesVelocity(nu) - Friction(nu);
    return force.cwiseQuotient(Inertia());
  }
};

struct DiffDriveParams {
  DiffDriveModel model;
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();
  Eigen::Vector2d initial_velocity = Eigen::Vector2d::Zero();
  double torque_limit = 0.0;   // N·m per wheel, 0 = none
  double voltage_limit = 24.0; // V per motor (with motors), 0 = none
  bool measure_velocity = true;
};

class DiffDrivePlant final : public PoseVelocityPlant {
 public:
  DiffDrivePlant(DiffDriveParams params, nlohmann::json resolved_params);
  Eigen::VectorXd InitialState() const override;
  void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u, const PlantDisturbance& disturbance,
                  Eigen::VectorXd& dx) const override;
  void SaturateInput(Eigen::VectorXd& u) const override;
  double KineticEnergy(const Eigen::VectorXd& x) const override;

  const DiffDriveModel& model() const { return params_.model; }
  const DiffDriveParams& params() const { return params_; }

 private:
  DiffDriveParams params_;
  // Derivative() is the innermost loop (four calls per RK4 step): constants of the model are
  // computed once here instead of on every call.
  Eigen::Vector2d inverse_inertia_;
  double inverse_radius_ = 0, half_track_over_radius_ = 0, coriolis_coefficient_ = 0;
  bool has_friction_ = false;
};

// The model from the plant's resolved parameters (the schema's names), for the plant and for the
// controllers' nominal models of it.
DiffDriveModel ReadDiffDriveModel(const nlohmann::json& params);

// P2 `diffdrive` in the plant catalog (sim/plant_catalog.cc).
PlantCatalog::Entry DiffDrivePlantEntry();

}  // namespace wmrlab

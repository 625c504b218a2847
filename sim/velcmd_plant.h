#pragma once
// P3 `velcmd`: a velocity-commanded dynamic robot (paper 002, section IV, eq. 56, after De La
// Cruz and Carelli; docs/models.md P3). Robots such as the robuLAB 10 or a Pioneer take velocity
// references [v1_ref, v2_ref], not torques; their internal velocity servos make the body
// velocities follow the references with a first-order-like lag whose constants the user does
// not know:
//   ẋ = v1 cos φ,  ẏ = v1 sin φ,  φ̇ = v2
//   v̇1 =  p1 v2² − p2 v1 + θ1 v1_ref + δ1(t, v)
//   v̇2 = −p3 v1 v2 − p4 v2 + θ2 v2_ref + δ2(t, v)
// State [x, y, φ, v1, v2] (m, m, rad, m/s, rad/s); input [v1_ref (m/s), v2_ref (rad/s)].
// Defaults (docs/models.md; an assumption, the paper gives no numbers): θ1 = θ2 = 4, p1 = −0.002,
// p2 = 4.0, p3 = 0.01, p4 = 4.3, i.e. a small robot with a ~0.25 s velocity response, unity
// static gain in v1 and 0.93 in v2.
//
// Payload changes (the paper loads and unloads the robot while it moves): `payload_steps` rows
// [t, θ1, θ2, p2, p4] replace those four constants from time t on (rows in increasing t). A
// heavier robot answers its references more slowly: smaller θ and p.
//
// Bounded unstructured terms δ (friction, unmodelled dynamics), all bounded by construction:
//   δ_i = A_i sin(w_i t) − f_i tanh(v_i / 1e-3) + d_i(t)
// with amplitudes A (`unstructured_amplitude`), frequencies w (`unstructured_frequency`), a
// Coulomb-like friction f (`coulomb_friction`, smoothed so the ODE stays Lipschitz), and d(t)
// the scenario's disturbances: on this plant PlantDisturbance::torque is read as [δ1, δ2] in
// m/s² and rad/s² (so the disturbance catalog's sine/step/gaussian signals apply unchanged;
// target "torque"). PlantDisturbance::pose_rate adds to [ẋ, ẏ, φ̇] as on the unicycle.
//
// Input saturation: |v1_ref| ≤ max_command[0], |v2_ref| ≤ max_command[1] (0 = none).
// Sensors: the pose, and [v1, v2] when measure_velocity (paper 002's Assumption 1: all states
// measured), with SensorNoise.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/catalog.h"
#include "sim/plant.h"
#include "sim/pose_velocity_plant.h"

namespace wmrlab {

// The constants of the velocity dynamics that a payload change replaces.
struct VelcmdDynamics {
  double theta1 = 4.0;  // 1/s: input gain of v1
  double theta2 = 4.0;  // 1/s: input gain of v2
  double p1 = -0.002;   // m/rad²: centripetal coupling v2² -> v̇1
  double p2 = 4.0;      // 1/s: damping of v1
  double p3 = 0.01;     // 1/m: Coriolis coupling v1 v2 -> v̇2
  double p4 = 4.3;      // 1/s: damping of v2
};

struct PayloadStep {
  double time = 0;  // s
  double theta1 = 0, theta2 = 0, p2 = 0, p4 = 0;
};

struct VelcmdParams {
  VelcmdDynamics dynamics;              // in force from t = 0
  std::vector<PayloadStep> payload_steps;  // increasing time
  Eigen::Vector2d unstructured_amplitude = Eigen::Vector2d::Zero();  // m/s², rad/s²
  Eigen::Vector2d unstructured_frequency = Eigen::Vector2d::Zero();  // rad/s
  Eigen::Vector2d coulomb_friction = Eigen::Vector2d::Zero();        // m/s², rad/s²
  Eigen::Vector2d max_command = Eigen::Vector2d::Zero();             // m/s, rad/s; 0 = none
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();
  Eigen::Vector2d initial_velocity = Eigen::Vector2d::Zero();
  bool measure_velocity = true;
};

class VelcmdPlant final : public PoseVelocityPlant {
 public:
  VelcmdPlant(VelcmdParams params, nlohmann::json resolved_params);
  // State channels {"x", "y", "theta", "v", "omega"}: the same names as diffdrive so charts,
  // the canvas and the observer-versus-truth comparisons read both plants alike (theta is φ,
  // v and omega are v1 and v2).
  Eigen::VectorXd InitialState() const override;
  void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u, const PlantDisturbance& disturbance,
                  Eigen::VectorXd& dx) const override;
  void SaturateInput(Eigen::VectorXd& u) const override;

  // The constants in force at time t (the last payload step at or before t). No allocation.
  const VelcmdDynamics& DynamicsAt(double t) const;
  // The bounded unstructured term built into the plant (without the scenario's disturbances).
  Eigen::Vector2d Unstructured(double t, const Eigen::Vector2d& velocity) const;
  const VelcmdParams& params() const { return params_; }

 private:
  VelcmdParams params_;
  std::vector<VelcmdDynamics> step_dynamics_;  // dynamics after each payload step
};

// P3 `velcmd` in the plant catalog (sim/plant_catalog.cc).
PlantCatalog::Entry VelcmdPlantEntry();

}  // namespace wmrlab

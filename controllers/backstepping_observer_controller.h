#pragma once
// C3 `backstepping-observer` — robust output-feedback tracking for the dynamic differential
// drive (paper 000, section 3.2, eqs. 11-14; docs/models.md C3). The paper gives the Lyapunov
// function and its derivative, not every law; the completed derivation, what it proves and how
// the test checks it are in controllers/backstepping_observer_derivation.md. In short:
//
// Kinematic law from V0 = Γ1 + Γ3 − 2 (eq. 11) and φ̄ = φ_e + arcsin(k y_e/Γ1) (eq. 12):
//   v_d = v_r cos φ_e + k1 x_e/Γ1,   ω_d = [ω_r + N(v_d) + k2 φ̄/Γ3 + Γ3 Ξ] / a
// Observer (only the pose is measured): p̂̇ = v̂ h + l_p p̃, θ̂̇ = ω̂ + l_θ θ̃,
//   ν̂̇ = M̂⁻¹(f + ĉ q(ν̂) − d̂) + [λ_v hᵀp̃, λ_ω θ̃]
// Backstepped force law and adaptation (ẑ = ν̂ − ν_d, φ = ν̇_d at ν̂):
//   f = B̄τ = M̂ φ + ĉ ω̂ J ν_d + c_ν − K ẑ + d̂,   ϑ̂̇ = Proj_box(−Γ Yᵀ ẑ),  ϑ = [m̄, Ī, m_c d, δ_v, δ_ω]
// Stated bound (where the matrix P of the derivation is positive definite):
//   V̇ ≤ −W0 − ½ XᵀPX + ½ bᵀP⁻¹b + β,  X = (ν − ν_d, ν̃, p̃ in the body frame, θ̃).
//
// Inputs: the observed pose only (with noise); never observation.velocity — a plant whose
// velocity channels are NaN changes nothing. The reference's pose, v_r, ω_r, v̇_r, ω̇_r (v_r ≥ 0).
// Output: wheel torques [τ_R, τ_L] (N·m). Plant: diffdrive without motors (the law is written for
// torque input; a ValidationError otherwise); its parameters give the nominal model.
// Parameters:
//   k (0, 1) [-] (0.9), k1 [m/s] (1), k2 [rad/s] (2): kinematic law, tunable
//   gain_v [N·s/m] (100), gain_omega [N·m·s/rad] (10): K = diag, tunable
//   position_gain l_p [1/s] (14), heading_gain l_θ [1/s] (14), velocity_gain λ_v [1/s²] (100),
//   turn_rate_gain λ_ω [1/s²] (100): observer
//   adaptation_gain Γ [5] (diagonal, SI; 10, 1, 1, 500, 50), tunable
//   initial_estimate_scale [3] (1, 1, 1): ϑ̂(0) for m̄, Ī, m_c d = these times the plant's values
//   estimate_bounds [2] (0.2, 5): the box of m̂, Î, ĉ as fractions of the plant's values
//   disturbance_bound [2] [N, N·m] (200, 50): the box |d̂_v|, |d̂_ω|
//   period [s] (0 = every integration step)
//   true_disturbance {"type", "params"} (optional, diagnostics only, as for two-time-scale)
// Diagnostics: v_d, omega_d, v_hat, omega_hat, x_hat, y_hat, theta_hat, mass_hat, inertia_hat,
//   coriolis_hat, disturbance_force_hat, disturbance_torque_hat, tau_d_estimate_right/left
//   (B̄⁻¹ d̂), phi_bar, lyapunov_kinematic (V0), projection_active (1 when a bound clipped an
//   estimate this tick); with true_disturbance: tau_d_true_right/left. The estimates are those
//   used for this tick's command (before the update for the next interval).

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "controllers/models/disturbance_truth.h"
#include "controllers/controller_catalog.h"
#include "controllers/schema_tuned_controller.h"
#include "sim/diffdrive_plant.h"

namespace wmrlab {

struct BacksteppingKinematicGains {
  double k = 0.9;   // modification of the heading error, 0 < k < 1
  double k1 = 1.0;  // m/s
  double k2 = 2.0;  // rad/s
};

// The kinematic half of the design at one instant (see the derivation, section 1).
struct BacksteppingKinematics {
  Eigen::Vector2d desired = Eigen::Vector2d::Zero();  // ν_d
  Eigen::Vector2d drift = Eigen::Vector2d::Zero();    // α_d: ν̇_d = α_d + G_d ν
  Eigen::Matrix2d gain = Eigen::Matrix2d::Zero();     // G_d
  Eigen::Vector2d coupling = Eigen::Vector2d::Zero(); // c_ν: V̇0 = −W0 − c_νᵀ(ν − ν_d)
  double w0 = 0;       // W0
  double v0 = 0;       // V0
  double phi_bar = 0;  // φ̄
};

// From the error e = [x_e, y_e, φ_e] and the reference's v_r, ω_r, v̇_r, ω̇_r. No allocation.
BacksteppingKinematics EvaluateBacksteppingKinematics(const Eigen::Vector3d& error, const ReferencePoint& reference,
                                                      const BacksteppingKinematicGains& gains);

class BacksteppingObserverController final : public SchemaTunedController {
 public:
  BacksteppingObserverController(const nlohmann::json& params, const ControllerContext& context);

  static const ParameterSchema& Schema();
  static nlohmann::json Resolve(const nlohmann::json& params, const std::string& pointer, ValidationIssues& issues);

  std::string type() const override { return "backstepping-observer"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override;

  void Reset(const Observation& first, const ReferencePoint& reference) override;
  void Compute(const ControllerInput& in, ControllerOutput& out) override;

  using Parameters = Eigen::Matrix<double, 5, 1>;  // [m̄, Ī, m_c d, δ_v, δ_ω]
  const Parameters& nominal() const { return nominal_; }
  const Parameters& lower_bounds() const { return lower_; }
  const Parameters& upper_bounds() const { return upper_; }
  const Parameters& adaptation_gain() const { return adaptation_gain_; }

 private:
  void ReadTunables() override;

  DiffDriveModel model_;
  Eigen::Matrix2d input_matrix_, input_matrix_inverse_;  // B̄, B̄⁻¹
  double period_ = 0, step_ = 1e-3;
  BacksteppingKinematicGains kinematic_;
  Eigen::Vector2d feedback_ = Eigen::Vector2d(100.0, 10.0);  // K
  double position_gain_ = 14, heading_gain_ = 14, velocity_gain_ = 100, turn_rate_gain_ = 100;
  Parameters adaptation_gain_ = Parameters::Zero();
  Parameters nominal_ = Parameters::Zero(), initial_ = Parameters::Zero();
  Parameters lower_ = Parameters::Zero(), upper_ = Parameters::Zero();
  DisturbanceTruth true_disturbance_;  // diagnostics only

  // Memory restored by Reset.
  Eigen::Vector2d position_estimate_ = Eigen::Vector2d::Zero();  // p̂
  double heading_estimate_ = 0;                                  // θ̂
  Eigen::Vector2d velocity_estimate_ = Eigen::Vector2d::Zero();  // ν̂
  Parameters estimate_ = Parameters::Zero();                     // ϑ̂
};

// `backstepping-observer` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry BacksteppingObserverEntry();

}  // namespace wmrlab

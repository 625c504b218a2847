#pragma once
// The extended Kalman filter of paper 003's inner loop (eq. 14) for the wmm: it fuses the
// encoders (position), the rate sensors (velocity), the end-effector accelerometer
// (acceleration) and the force sensor (force) through the manipulator's dynamics.
//
// State s = [q (4), q̇ (4), F (3)]: free coordinates, their rates and the external force on the
// end effector (world frame, N), modelled as a random walk. With the torque τ held over the
// control step h and q̈(s, τ) = M̃⁻¹(τ − C̃ q̇ − G̃ + J_eᵀ F) (sim/wmm_model.h, at the measured heading):
//   process      q⁺ = q + h q̇ + ½h² q̈,   q̇⁺ = q̇ + h q̈,   F⁺ = F
//   measurement  y = [q, q̇, J_e q̈ + J̇_e q̇, F]  (+ noise)
// Jacobians: ∂q̈/∂(θ_1, θ_2, q̇) by forward differences of the model (q̈ does not depend on the
// wheel angles), ∂q̈/∂F = M̃⁻¹ J_eᵀ exactly; the measurement Jacobian reuses them at the
// predicted state. Process noise: white q̈ of std process_acceleration_std (rad/s²) through
// [½h² I, h I], and a force random walk of process_force_std (N/√s). Measurement noise: the
// four stds given (the sensors' datasheet figures, which a preset sets to the plant's).
// Each tick: predict with the torque applied since the last tick, then update with the new
// observation. Not modelled: the sensors' lag (sim/wmm_plant.h T_s) and the wall's mass.

#include <Eigen/Core>

#include "controllers/numerics/extended_kalman_filter.h"
#include "sim/types.h"
#include "sim/wmm_model.h"

namespace wmrlab {

struct WmmEstimatorNoise {
  double encoder_std = 1e-3;            // rad
  double rate_std = 0.02;               // rad/s
  double acceleration_std = 0.1;        // m/s²
  double force_std = 0.2;               // N
  double process_acceleration_std = 5;  // rad/s²
  double process_force_std = 100;       // N/√s
};

class WmmStateEstimator {
 public:
  static constexpr int kStates = 11, kMeasurements = 14;

  WmmStateEstimator() = default;
  WmmStateEstimator(const WmmModel& model, double step, const WmmEstimatorNoise& noise);

  // Starts at the first observation (measured q, q̇, F; covariance from the sensor noise).
  void Reset(const Observation& first);
  // Predict with `applied_torque` (held since the last tick), update with `observation`.
  // Returns false when the update was refused (see ExtendedKalmanFilter::Update).
  bool Step(const Observation& observation, const Vector4& applied_torque);

  Vector4 q() const { return filter_.state().segment<4>(0); }
  Vector4 rate() const { return filter_.state().segment<4>(4); }
  Eigen::Vector3d force() const { return filter_.state().segment<3>(8); }
  const ExtendedKalmanFilter& filter() const { return filter_; }

 private:
  // q̈ and the end effector's acceleration at state s, heading φ and torque τ.
  void Accelerations(const Eigen::VectorXd& s, double heading, const Vector4& torque, Vector4& qddot,
                     Eigen::Vector3d& ee_acceleration, WmmTerms& terms) const;

  WmmModel model_;
  double step_ = 1e-3;
  WmmEstimatorNoise noise_;
  ExtendedKalmanFilter filter_;
  Eigen::MatrixXd transition_, measurement_jacobian_, process_noise_, measurement_noise_, dynamics_jacobian_;
  Eigen::VectorXd predicted_, predicted_measurement_, measurement_, probe_;
};

}  // namespace wmrlab

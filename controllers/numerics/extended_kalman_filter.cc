#include "controllers/numerics/extended_kalman_filter.h"

namespace wmrlab {

ExtendedKalmanFilter::ExtendedKalmanFilter(int state_size, int measurement_size)
    : x_(Eigen::VectorXd::Zero(state_size)),
      p_(Eigen::MatrixXd::Identity(state_size, state_size)),
      fp_(state_size, state_size),
      pht_(state_size, measurement_size),
      s_(measurement_size, measurement_size),
      gain_t_(measurement_size, state_size),
      gain_(state_size, measurement_size),
      ikh_(state_size, state_size),
      temp_(state_size, state_size),
      kr_(state_size, measurement_size),
      innovation_(Eigen::VectorXd::Zero(measurement_size)),
      llt_(measurement_size) {
  // Eigen's LLT leaves its status member uninitialised until a first compute(), and copying or
  // moving the filter copies that member (undefined behaviour, UBSan reports it): factor I once.
  llt_.compute(Eigen::MatrixXd::Identity(measurement_size, measurement_size));
}

void ExtendedKalmanFilter::Reset(const Eigen::VectorXd& state, const Eigen::MatrixXd& covariance) {
  x_ = state;
  p_ = covariance;
}

void ExtendedKalmanFilter::Predict(const Eigen::VectorXd& predicted_state, const Eigen::MatrixXd& transition_jacobian,
                                   const Eigen::MatrixXd& process_noise) {
  x_ = predicted_state;
  fp_.noalias() = transition_jacobian * p_;
  p_.noalias() = fp_ * transition_jacobian.transpose();
  p_ += process_noise;
}

bool ExtendedKalmanFilter::Update(const Eigen::VectorXd& measurement, const Eigen::VectorXd& predicted_measurement,
                                  const Eigen::MatrixXd& measurement_jacobian,
                                  const Eigen::MatrixXd& measurement_noise) {
  const Eigen::MatrixXd& h = measurement_jacobian;
  pht_.noalias() = p_ * h.transpose();
  s_.noalias() = h * pht_;
  s_ += measurement_noise;
  llt_.compute(s_);
  if (llt_.info() != Eigen::Success) return false;
  gain_t_ = pht_.transpose();
  llt_.solveInPlace(gain_t_);  // S⁻¹ (P Hᵀ)ᵀ = Kᵀ (S symmetric)
  gain_ = gain_t_.transpose();
  innovation_ = measurement - predicted_measurement;
  x_.noalias() += gain_ * innovation_;
  ikh_.setIdentity();
  ikh_.noalias() -= gain_ * h;
  temp_.noalias() = ikh_ * p_;
  p_.noalias() = temp_ * ikh_.transpose();
  kr_.noalias() = gain_ * measurement_noise;
  p_.noalias() += kr_ * gain_.transpose();
  return true;
}

}  // namespace wmrlab

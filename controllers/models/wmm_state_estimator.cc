#include "controllers/models/wmm_state_estimator.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "sim/wmm_plant.h"

namespace wmrlab {

namespace {
constexpr int kQ = 0, kRate = 4, kForce = 8;
constexpr double kDifferenceStep = 1e-6;
}  // namespace

WmmStateEstimator::WmmStateEstimator(const WmmModel& model, double step, const WmmEstimatorNoise& noise)
    : model_(model),
      step_(step),
      noise_(noise),
      filter_(kStates, kMeasurements),
      transition_(Eigen::MatrixXd::Identity(kStates, kStates)),
      measurement_jacobian_(Eigen::MatrixXd::Zero(kMeasurements, kStates)),
      process_noise_(Eigen::MatrixXd::Zero(kStates, kStates)),
      measurement_noise_(Eigen::MatrixXd::Zero(kMeasurements, kMeasurements)),
      dynamics_jacobian_(Eigen::MatrixXd::Zero(7, kStates)),
      predicted_(kStates),
      predicted_measurement_(kMeasurements),
      measurement_(kMeasurements),
      probe_(kStates) {
  const double h = step_, qa = noise_.process_acceleration_std * noise_.process_acceleration_std;
  for (int i = 0; i < 4; ++i) {
    process_noise_(kQ + i, kQ + i) = 0.25 * h * h * h * h * qa;
    process_noise_(kQ + i, kRate + i) = process_noise_(kRate + i, kQ + i) = 0.5 * h * h * h * qa;
    process_noise_(kRate + i, kRate + i) = h * h * qa;
  }
  for (int i = 0; i < 3; ++i)
    process_noise_(kForce + i, kForce + i) = h * noise_.process_force_std * noise_.process_force_std;
  auto square = [](double x) { return x * x; };
  for (int i = 0; i < 4; ++i) {
    measurement_noise_(i, i) = square(noise_.encoder_std);
    measurement_noise_(4 + i, 4 + i) = square(noise_.rate_std);
  }
  for (int i = 0; i < 3; ++i) {
    measurement_noise_(8 + i, 8 + i) = square(noise_.acceleration_std);
    measurement_noise_(11 + i, 11 + i) = square(noise_.force_std);
  }
  // Constant parts of H: y_q = q, y_q̇ = q̇, y_F = F.
  for (int i = 0; i < 4; ++i) {
    measurement_jacobian_(i, kQ + i) = 1.0;
    measurement_jacobian_(4 + i, kRate + i) = 1.0;
  }
  for (int i = 0; i < 3; ++i) measurement_jacobian_(11 + i, kForce + i) = 1.0;
}

void WmmStateEstimator::Reset(const Observation& first) {
  Eigen::VectorXd s = Eigen::VectorXd::Zero(kStates);
  if (first.extra.size() >= kObservationSize) {
    s.segment<4>(kQ) = first.extra.segment<4>(kObservationQ);
    s.segment<4>(kRate) = first.extra.segment<4>(kObservationRates);
    s.segment<3>(kForce) = first.extra.segment<3>(kObservationForce);
  }
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(kStates, kStates);
  for (int i = 0; i < 8; ++i) p(i, i) = measurement_noise_(i, i);
  for (int i = 0; i < 3; ++i) p(kForce + i, kForce + i) = measurement_noise_(11 + i, 11 + i);
  filter_.Reset(s, p);
}

void WmmStateEstimator::Accelerations(const Eigen::VectorXd& s, double heading, const Vector4& torque, Vector4& qddot,
                                      Eigen::Vector3d& ee_acceleration, WmmTerms& terms) const {
  const Vector4 rate = s.segment<4>(kRate);
  model_.Evaluate(Eigen::Vector3d(0.0, 0.0, heading), s[kQ + 2], s[kQ + 3], rate, terms);
  const Vector4 force = torque - terms.coriolis * rate - terms.gravity +
                        terms.ee_jacobian.transpose() * Eigen::Vector3d(s.segment<3>(kForce));
  qddot = terms.mass.llt().solve(force);
  ee_acceleration = terms.ee_jacobian * qddot + terms.ee_bias;
}

bool WmmStateEstimator::Step(const Observation& observation, const Vector4& applied_torque) {
  const double heading = observation.pose.z(), h = step_;
  const Eigen::VectorXd& s = filter_.state();

  // Model and its Jacobian at the last estimate.
  Vector4 qddot, probe_qddot;
  Eigen::Vector3d acceleration, probe_acceleration;
  WmmTerms terms, probe_terms;
  Accelerations(s, heading, applied_torque, qddot, acceleration, terms);
  dynamics_jacobian_.setZero();
  probe_ = s;
  for (const int j : {kQ + 2, kQ + 3, kRate, kRate + 1, kRate + 2, kRate + 3}) {
    const double delta = kDifferenceStep * std::max(1.0, std::abs(s[j]));
    probe_[j] = s[j] + delta;
    Accelerations(probe_, heading, applied_torque, probe_qddot, probe_acceleration, probe_terms);
    dynamics_jacobian_.block<4, 1>(0, j) = (probe_qddot - qddot) / delta;
    dynamics_jacobian_.block<3, 1>(4, j) = (probe_acceleration - acceleration) / delta;
    probe_[j] = s[j];
  }
  const Eigen::Matrix<double, 4, 3> force_gain = terms.mass.llt().solve(terms.ee_jacobian.transpose());
  dynamics_jacobian_.block<4, 3>(0, kForce) = force_gain;
  dynamics_jacobian_.block<3, 3>(4, kForce) = terms.ee_jacobian * force_gain;

  predicted_ = s;
  predicted_.segment<4>(kQ) += h * s.segment<4>(kRate) + 0.5 * h * h * qddot;
  predicted_.segment<4>(kRate) += h * qddot;
  transition_.setIdentity();
  for (int i = 0; i < 4; ++i) transition_(kQ + i, kRate + i) += h;
  transition_.block(kQ, 0, 4, kStates) += 0.5 * h * h * dynamics_jacobian_.topRows(4);
  transition_.block(kRate, 0, 4, kStates) += h * dynamics_jacobian_.topRows(4);
  filter_.Predict(predicted_, transition_, process_noise_);

  // Measurement prediction at the predicted state (the accelerometer reads the acceleration
  // the held torque produces now).
  Accelerations(filter_.state(), heading, applied_torque, probe_qddot, probe_acceleration, probe_terms);
  predicted_measurement_.segment<8>(0) = filter_.state().segment<8>(0);
  predicted_measurement_.segment<3>(8) = probe_acceleration;
  predicted_measurement_.segment<3>(11) = filter_.state().segment<3>(kForce);
  measurement_jacobian_.block(8, 0, 3, kStates) = dynamics_jacobian_.bottomRows(3);
  measurement_.segment<8>(0) = observation.extra.segment<8>(kObservationQ);
  measurement_.segment<3>(8) = observation.extra.segment<3>(kObservationAcceleration);
  measurement_.segment<3>(11) = observation.extra.segment<3>(kObservationForce);
  return filter_.Update(measurement_, predicted_measurement_, measurement_jacobian_, measurement_noise_);
}

}  // namespace wmrlab

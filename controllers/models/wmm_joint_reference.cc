#include "controllers/models/wmm_joint_reference.h"

#include <algorithm>
#include <cmath>

#include "sim/wmm_plant.h"

namespace wmrlab {

void WmmJointReference::Reset(double heading, double right_wheel, double left_wheel) {
  heading_ = heading;
  right_ = right_wheel;
  left_ = left_wheel;
  current_ = JointReference{};
}

const JointReference& WmmJointReference::Update(const ReferencePoint& reference) {
  JointReference& out = current_;
  if (reference.extra.size() < kReferenceEeSize) {
    out.valid = false;
    return out;
  }
  out.valid = true;
  out.ee = reference.extra.segment<3>(kReferenceEe);
  out.ee_rate = reference.extra.segment<3>(kReferenceEeVelocity);
  out.ee_acceleration = reference.extra.segment<3>(kReferenceEeAcceleration);
  const double l2 = g_.link2_length, r = g_.wheel_radius, b = g_.half_track;

  // Joint 2 from the height (kept inside the reachable band).
  const double sine2 = std::clamp((out.ee.z() - g_.base_height - g_.link1_length) / l2, -0.99, 0.99);
  const double theta2 = std::asin(sine2), cosine2 = std::cos(theta2);
  const double theta2_rate = out.ee_rate.z() / (l2 * cosine2);
  const double theta2_acc = (out.ee_acceleration.z() + l2 * sine2 * theta2_rate * theta2_rate) / (l2 * cosine2);
  const double reach = l2 * cosine2, reach_rate = -l2 * sine2 * theta2_rate;
  const double reach_acc = -l2 * (cosine2 * theta2_rate * theta2_rate + sine2 * theta2_acc);
  const Eigen::Vector2d direction(std::cos(joint1_target_), std::sin(joint1_target_));
  const Eigen::Vector2d w = Eigen::Vector2d(g_.arm_offset, 0.0) + reach * direction;
  const Eigen::Vector2d w_rate = reach_rate * direction, w_acc = reach_acc * direction;

  // Platform heading's zero dynamics.
  const double c = std::cos(heading_), s = std::sin(heading_);
  Eigen::Matrix2d rotation_t;  // R(φ)ᵀ
  rotation_t << c, s, -s, c;
  const Eigen::Vector2d body_velocity = rotation_t * out.ee_rate.head<2>();
  const Eigen::Vector2d gvec = body_velocity - w_rate;
  const double heading_rate = gvec.y() / w.x();
  const double speed = gvec.x() + heading_rate * w.y();
  const Eigen::Vector2d turned(-body_velocity.y(), body_velocity.x());  // J Rᵀ ṗ_h
  const Eigen::Vector2d gvec_rate = rotation_t * out.ee_acceleration.head<2>() - heading_rate * turned - w_acc;
  const double heading_acc = (gvec_rate.y() * w.x() - gvec.y() * w_rate.x()) / (w.x() * w.x());
  const double speed_rate = gvec_rate.x() + heading_acc * w.y() + heading_rate * w_rate.y();

  const double right_rate = (speed + b * heading_rate) / r, left_rate = (speed - b * heading_rate) / r;
  const double right_acc = (speed_rate + b * heading_acc) / r, left_acc = (speed_rate - b * heading_acc) / r;
  out.q << right_, left_, joint1_target_, theta2;
  out.rate << right_rate, left_rate, 0.0, theta2_rate;
  out.acceleration << right_acc, left_acc, 0.0, theta2_acc;
  const Eigen::Vector2d axle = out.ee.head<2>() - rotation_t.transpose() * w;
  out.platform_pose = Eigen::Vector3d(axle.x(), axle.y(), heading_);

  // Advance to the next tick.
  const double h = step_, half_h2 = 0.5 * step_ * step_;
  heading_ += h * heading_rate + half_h2 * heading_acc;
  right_ += h * right_rate + half_h2 * right_acc;
  left_ += h * left_rate + half_h2 * left_acc;
  return out;
}

}  // namespace wmrlab

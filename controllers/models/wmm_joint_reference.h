#pragma once
// Inverse kinematics of the wmm (sim/wmm_model.h) for an end-effector reference: the joint-space
// reference q_r = [θ_R, θ_L, θ_1, θ_2] with q̇_r and q̈_r that paper 003's controllers track
// ("the motion relations of each degree of freedom ... solved by the inverse kinematics").
//
// Redundancy (4 free coordinates, 3 end-effector coordinates, a nonholonomic platform) is
// resolved so: joint 1 is held at θ_1* (parameter joint1_target; 0 = arm straight ahead), joint 2
// gives the height, and the platform carries the horizontal motion.
//   θ_2 = asin((z_r − h_0 − l_1)/l_2),  θ̇_2 = ż_r/(l_2 cos θ_2),  θ̈_2 = (z̈_r + l_2 sin θ_2 θ̇_2²)/(l_2 cos θ_2)
// With ρ = l_2 cos θ_2 the end effector sits at the body-frame point w = [d + ρ cos θ_1*, ρ sin θ_1*]
// ahead of the axle midpoint: p_h = [x, y] + R(φ) w. Differentiating, with g = R(φ)ᵀ ṗ_h − ẇ,
//   φ̇ = g_y / w_x,   v = g_x + φ̇ w_y          (w_x > 0 since d > 0 and |θ_1*| < 90°)
// the heading's zero dynamics of a point ahead of the axle (stable while moving forward: φ
// turns toward the path like a towed trailer). φ is integrated from the platform's heading at
// the start; the wheels' reference angles integrate θ̇_R,L = (v ± b φ̇)/r from the measured
// wheel angles at the start. Second derivatives follow from ġ = Rᵀ p̈_h − φ̇ J Rᵀ ṗ_h − ẅ:
//   φ̈ = (ġ_y w_x − g_y ẇ_x)/w_x²,   v̇ = ġ_x + φ̈ w_y + φ̇ ẇ_y.
// Integration: second-order Taylor steps over the control step h (X ← X + h Ẋ + h²/2 Ẍ).
// The platform reference pose [x, y, φ]_r = [p_h − R(φ) w, φ] is reported for the canvas.
// Limits: the joint-space reference is consistent with the robot only when the end effector's
// reference starts where the robot puts it with θ_1 = θ_1* (the presets do); a different start
// leaves a platform offset that joint-space tracking never removes.

#include <Eigen/Core>

#include "sim/types.h"
#include "sim/wmm_model.h"

namespace wmrlab {

struct JointReference {
  Vector4 q = Vector4::Zero(), rate = Vector4::Zero(), acceleration = Vector4::Zero();
  Eigen::Vector3d platform_pose = Eigen::Vector3d::Zero();
  Eigen::Vector3d ee = Eigen::Vector3d::Zero(), ee_rate = Eigen::Vector3d::Zero(),
                  ee_acceleration = Eigen::Vector3d::Zero();
  bool valid = false;  // false when the reference carries no end-effector target
};

class WmmJointReference {
 public:
  WmmJointReference() = default;
  WmmJointReference(const WmmGeometry& geometry, double joint1_target, double step)
      : g_(geometry), joint1_target_(joint1_target), step_(step) {}

  // Starts from the platform heading and the wheel angles of the first observation.
  void Reset(double heading, double right_wheel, double left_wheel);
  // The reference at this tick; advances the integrated states to the next tick.
  const JointReference& Update(const ReferencePoint& reference);
  const JointReference& current() const { return current_; }

 private:
  WmmGeometry g_;
  double joint1_target_ = 0, step_ = 1e-3;
  double heading_ = 0, right_ = 0, left_ = 0;  // integrated φ_r, θ_R,r, θ_L,r
  JointReference current_;
};

}  // namespace wmrlab

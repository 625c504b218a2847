#pragma once
// Plain data passed between the loop, plants, references and controllers. Units are SI; angles
// in radians, heading from the world x axis, counter-clockwise positive.

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace wmrlab {

// What the reference trajectory asks for at one instant, with its feedforward terms.
struct ReferencePoint {
  double t = 0.0;                                          // s
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();          // x_r, y_r [m], θ_r [rad]
  double v = 0.0;                                          // v_r, forward speed [m/s]
  double omega = 0.0;                                      // ω_r, turn rate [rad/s]
  double dv = 0.0;                                         // v̇_r [m/s²]
  double domega = 0.0;                                     // ω̇_r [rad/s²]
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();      // ẋ_r, ẏ_r [m/s]
  Eigen::Vector2d acceleration = Eigen::Vector2d::Zero();  // ẍ_r, ÿ_r [m/s²]
  // Plant-specific reference values beyond the planar pose, e.g. a manipulator's end-effector
  // and joint references (sim/involute_helix_reference.h says what each entry is). Empty for
  // planar references. Inline storage (at most kMaxReferenceExtra values): no heap allocation
  // when a reference point is made or copied on the hot path.
  static constexpr int kMaxReferenceExtra = 32;
  Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxReferenceExtra, 1> extra;
};

// What the sensors report. Only `pose` is guaranteed; `velocity` is filled by plants whose
// sensors measure body velocities (empty otherwise, so an output-feedback controller cannot
// read it by accident); `extra` holds plant-specific channels (e.g. every robot of a group).
struct Observation {
  double t = 0.0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();  // x [m], y [m], θ [rad]
  Eigen::VectorXd velocity;                        // e.g. [v, ω] for diffdrive
  Eigen::VectorXd extra;
};

// Disturbances acting on a plant at one instant; each plant reads the fields it has.
struct PlantDisturbance {
  Eigen::Vector2d torque = Eigen::Vector2d::Zero();     // τ_d on [right, left] wheels [N·m]
  Eigen::Vector3d pose_rate = Eigen::Vector3d::Zero();  // additive [ẋ, ẏ, θ̇] (kinematic plants) [m/s, rad/s]
  Eigen::Vector3d slip = Eigen::Vector3d::Zero();       // ċ_R, ċ_L longitudinal, η̇ lateral [m/s]
  Eigen::Vector3d force = Eigen::Vector3d::Zero();      // external force on a manipulator's end effector, world [x, y, z] [N]
  void Clear() {
    torque.setZero();
    pose_rate.setZero();
    slip.setZero();
    force.setZero();
  }
};

inline double WrapAngle(double angle) {
  // Maps to (−π, π]. remainder() is exact and branch-light.
  double wrapped = std::remainder(angle, 2.0 * M_PI);
  if (wrapped <= -M_PI) wrapped += 2.0 * M_PI;
  return wrapped;
}

// Tracking error in the robot frame (paper 000 eq. 5):
// [x_e, y_e]ᵀ = R(θ)ᵀ [x_r − x, y_r − y]ᵀ,  θ_e = wrap(θ_r − θ).
inline Eigen::Vector3d TrackingError(const Eigen::Vector3d& pose, const Eigen::Vector3d& reference) {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const double dx = reference.x() - pose.x(), dy = reference.y() - pose.y();
  return {c * dx + s * dy, -s * dx + c * dy, WrapAngle(reference.z() - pose.z())};
}

}  // namespace wmrlab

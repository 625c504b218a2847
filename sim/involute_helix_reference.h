#pragma once
// `involute-helix`: the end-effector trajectory of paper 003's Fig. 3, an involute of a circle
// in the horizontal plane rising along the z axis (a helix about z whose radius grows).
//
//   f(u) = [cos u + u sin u,  sin u − u cos u]            (involute of the unit circle)
//   p_h(t) = p_0 + a R(ψ_0 − u_0) (f(u(t)) − f(u_0)),   z(t) = z_0 + ż s(t),   u(t) = u_0 + ω s(t)
//   s(t) = t − τ (1 − e^{−t/τ})                           (a start from rest: ṡ(0) = 0, ṡ → 1)
// with start point [x_0, y_0, z_0], start heading ψ_0 (the path's tangent at u_0 is ψ_0 since
// f'(u) = u [cos u, sin u]), base-circle radius a, start parameter u_0 > 0, rate ω and rise
// rate ż; ramp time τ (0 = no ramp, s = t). The speed a u ω ṡ grows with u.
//
// ReferencePoint: pose = [x, y, heading] of the end effector's horizontal path (heading
// ψ_0 − u_0 + u, continuous), v_r, ω_r, v̇_r, ω̇_r of that planar path, and
//   extra = [p_e (3), ṗ_e (3), p̈_e (3)]    (world frame; sim/wmm_plant.h reads it).
// The platform and joint references are the controllers' inverse kinematics
// (controllers/models/wmm_joint_reference.h): the reference knows nothing of the robot.

#include <Eigen/Core>

#include "sim/catalog.h"
#include "sim/reference.h"

namespace wmrlab {

struct InvoluteHelixParams {
  Eigen::Vector3d start = Eigen::Vector3d(0.255, 0.0, 0.31);  // m
  double start_heading = 0.0;  // ψ_0 [rad]
  double base_radius = 0.2;    // a [m]
  double start_angle = 2.0;    // u_0 [rad]
  double rate = 0.45;          // ω [rad/s]
  double rise_rate = 0.002;    // ż [m/s]
  double ramp_time = 1.0;      // τ [s]
};

class InvoluteHelixReference final : public Reference {
 public:
  explicit InvoluteHelixReference(const InvoluteHelixParams& params) : p_(params) {}
  std::string type() const override { return "involute-helix"; }
  ReferencePoint At(double t) const override;

 private:
  InvoluteHelixParams p_;
};

// `involute-helix` in the reference catalog (sim/reference_catalog.cc).
ReferenceCatalog::Entry InvoluteHelixReferenceEntry();

}  // namespace wmrlab

#pragma once
// The look-ahead output of a differential-drive robot and its input-output linearisation
// (paper 002, eqs. 16-23), shared by the fl, adaptive-fl and arfl-pid controllers.
//
//   y = h(q) = [x + L cos φ,  y + L sin φ]         (a point L ahead of the axle midpoint)
//   ẏ = T(φ) ν,   T(φ) = [[cos φ, −L sin φ], [sin φ, L cos φ]]     (det T = L > 0)
//   ÿ = Ṫ ν + T ν̇ = Ṫ ν + T ξ(ν) + T Θ ū + T δ
// With the velocity-level model of controllers/models/plant_models.h this is paper 002's eq. 17:
//   L_f² h = Ṫ ν + T ξ(ν),   D = L_g L_f h = T Θ Π (the decoupling matrix),   L_ξ L_f h = T δ.
// The certainty-equivalence law u = D̂⁻¹(η − L̂_f² h) (eq. 18) is computed as
//   a = T⁻¹(η − Ṫ ν) − ξ̂(ν)   (the body acceleration that gives ÿ = η)
//   ū = Θ̂⁻¹ a,   u = Π⁻¹ ū
// and then, writing Θ ū = Θ̂ ū + (Θ − Θ̂) ū, the output obeys (eq. 23)
//   ÿ = η + W ϑ̃ + T δ,   W = T R(ū, ν),   ϑ̃ = ϑ − ϑ̂
// with R the velocity-level regressor (VelocityRegressorOf).

#include <cmath>

#include <Eigen/Core>
#include <Eigen/LU>

#include "controllers/models/plant_models.h"

namespace wmrlab {

struct LookAheadState {
  Eigen::Vector2d point;           // y [m]
  Eigen::Vector2d velocity;        // ẏ = T ν [m/s]
  Eigen::Matrix2d jacobian;        // T(φ)
  Eigen::Vector2d jacobian_rate;   // Ṫ ν [m/s²]
};

inline LookAheadState EvaluateLookAhead(const Eigen::Vector3d& pose, const Eigen::Vector2d& nu, double look_ahead) {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  LookAheadState out;
  out.point = {pose.x() + look_ahead * c, pose.y() + look_ahead * s};
  out.jacobian << c, -look_ahead * s, s, look_ahead * c;
  out.velocity = out.jacobian * nu;
  // Ṫ = φ̇ [[−sin φ, −L cos φ], [cos φ, −L sin φ]] with φ̇ = ω.
  out.jacobian_rate = {nu[1] * (-s * nu[0] - look_ahead * c * nu[1]), nu[1] * (c * nu[0] - look_ahead * s * nu[1])};
  return out;
}

// The mixed input ū = Θ̂⁻¹ (T⁻¹(η − Ṫ ν) − ξ̂(ν)) for the desired output acceleration η.
inline Eigen::Vector2d LinearizingMixedInput(const LookAheadState& state, const Eigen::Vector2d& nu,
                                             const VelocityParameters& estimate, const Eigen::Vector2d& eta) {
  const Eigen::Vector2d acceleration =
      state.jacobian.inverse() * (eta - state.jacobian_rate) - VelocityDrift(estimate, nu);
  return {acceleration[0] / estimate[0], acceleration[1] / estimate[1]};
}

}  // namespace wmrlab

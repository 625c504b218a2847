#pragma once
// Kanayama's kinematic tracking law (Kanayama et al., 1990), shared by the `kanayama`
// controller (C0) and by the tube MPC, which uses it as its terminal controller, first guess
// and fallback (paper 000, Remark 3):
//   v = v_r cos θ_e + k1 x_e
//   ω = ω_r + k2 v_r y_e + k3 sin θ_e
// with the robot-frame error [x_e, y_e, θ_e] of sim/types.h. Gains k1 [1/s], k2 [1/m²],
// k3 [1/s], all > 0, give a locally exponentially stable error for v_r > 0.

#include <cmath>

#include <Eigen/Core>

namespace wmrlab {

struct KanayamaGains {
  double k1 = 1.0;  // 1/s
  double k2 = 1.0;  // 1/m²
  double k3 = 1.0;  // 1/s
};

inline Eigen::Vector2d KanayamaLaw(const Eigen::Vector3d& error, double v_r, double omega_r,
                                   const KanayamaGains& gains) {
  return {v_r * std::cos(error.z()) + gains.k1 * error.x(),
          omega_r + gains.k2 * v_r * error.y() + gains.k3 * std::sin(error.z())};
}

}  // namespace wmrlab

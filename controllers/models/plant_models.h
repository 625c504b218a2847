#pragma once
// What model-based controllers read about the plant they drive, from the plant's resolved
// parameters (Plant::parameters(), the same JSON the run stores), so that a plant wrapped for a
// test (e.g. one whose velocity sensors are poisoned) is read like the plant itself.
//
// The velocity-level form shared by the velocity-commanded robot P3 and the dynamic
// differential drive P2 (torque or DC-motor voltage input):
//   ν̇ = ξ(ν) + Θ ū + δ,   ū = Π u,   ν = [v, ω]
//   ξ(ν) = [p1 ω² − p2 v,  −p3 v ω − p4 ω],   Θ = diag(θ1, θ2)
// with the parameter vector ϑ = [θ1, θ2, p1, p2, p3, p4] and a fixed, known input mixing Π.
//   velcmd (paper 002 eq. 56):  Π = I, ϑ = the plant's constants at t = 0.
//   diffdrive, from M̄ ν̇ + C̄(ν)ν + F_v ν = B̄ τ (Coulomb friction, τ_d: part of δ):
//     Π = [[1, 1], [1, −1]] (ū = [u_R + u_L, u_R − u_L]),  m̄ = M̄₁₁, Ī = M̄₂₂
//     torques:  θ1 = 1/(r m̄),   θ2 = b/(r Ī),   p2 = F_v,1/m̄,  p4 = F_v,2/Ī
//     motors (τ = k1 u_a − k2 X ν, B̄ X = diag(2, 2b²)/r²):
//               θ1 = k1/(r m̄),  θ2 = k1 b/(r Ī),  p2 = (2 k2/r² + F_v,1)/m̄,  p4 = (2 k2 b²/r² + F_v,2)/Ī
//     both:     p1 = m_c d/m̄,  p3 = m_c d/Ī
// (derivation: m̄ v̇ = (τ_R + τ_L)/r + m_c d ω² − F_v,1 v, Ī ω̇ = b(τ_R − τ_L)/r − m_c d ω v − F_v,2 ω).

#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/diffdrive_plant.h"
#include "sim/group_plant.h"
#include "sim/plant.h"

namespace wmrlab {

using VelocityParameters = Eigen::Matrix<double, 6, 1>;  // [θ1, θ2, p1, p2, p3, p4]
using VelocityRegressor = Eigen::Matrix<double, 2, 6>;

struct VelocityLevelModel {
  Eigen::Matrix2d mixing = Eigen::Matrix2d::Identity();  // Π
  VelocityParameters parameters = VelocityParameters::Zero();
};

// The readers below are for controllers that declared the plant types they drive (ControllerNeeds,
// controllers/controller_catalog.h), so the catalog has checked the type before the controller is
// built; another plant is a programming error (std::invalid_argument).
//
// The DiffDriveModel of a plant of type "diffdrive", read from its parameters.
DiffDriveModel DiffDriveModelOf(const Plant& plant);
// The velocity-level model of a velcmd or diffdrive plant.
VelocityLevelModel VelocityLevelModelOf(const Plant& plant);
// Robot k's place in the formation of a plant of type "group" (link 0 is the lead's, leader -1).
std::vector<FormationLink> FormationLinksOf(const Plant& plant);
// The velocity-level parameters of a diffdrive model (see above).
VelocityParameters VelocityParametersOf(const DiffDriveModel& model);

// ξ(ν) for parameters ϑ.
inline Eigen::Vector2d VelocityDrift(const VelocityParameters& p, const Eigen::Vector2d& nu) {
  return {p[2] * nu[1] * nu[1] - p[3] * nu[0], -p[4] * nu[0] * nu[1] - p[5] * nu[1]};
}

// R with ξ(ν) + Θ ū = R(ū, ν) ϑ (linear in the parameters).
inline VelocityRegressor VelocityRegressorOf(const Eigen::Vector2d& mixed_input, const Eigen::Vector2d& nu) {
  VelocityRegressor r = VelocityRegressor::Zero();
  r(0, 0) = mixed_input[0];
  r(1, 1) = mixed_input[1];
  r(0, 2) = nu[1] * nu[1];
  r(0, 3) = -nu[0];
  r(1, 4) = -nu[0] * nu[1];
  r(1, 5) = -nu[1];
  return r;
}

}  // namespace wmrlab

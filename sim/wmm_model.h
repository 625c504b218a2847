#pragma once
// The rigid-body model of P4 `wmm` (paper 003, section II; docs/models.md P4): a differential-drive
// platform carrying a two-link arm, shared by the plant (sim/wmm_plant.h) and the model-based
// controllers (controllers/wmm_*).
//
// Geometry. The platform's pose [x, y, φ] is that of the axle midpoint (as for P2), heading φ.
// The arm's base o_0 sits d ahead of the axle midpoint at height h_0. Joint 1 turns about the
// vertical axis through o_0 (link 1, length l_1, is that vertical column); joint 2 at the top of
// link 1 turns about a horizontal axis, so link 2 (length l_2) points at azimuth ψ = φ + θ_1 and
// elevation θ_2. End effector:
//   p_e = [x, y, 0] + d t̂ + [0, 0, h_0 + l_1] + l_2 [cos θ_2 cos ψ, cos θ_2 sin ψ, sin θ_2],
//   t̂ = [cos φ, sin φ, 0].
// The paper's point C with A = [−sin φ, cos φ, −d] (eq. 1) is the same constraint written for a
// point d from the axle; we put the pose at the axle, so A = [−sin φ, cos φ, 0].
//
// Coordinates. Unconstrained P = [x, y, φ, θ_R, θ_L, θ_1, θ_2] (wheel angles included so the wheel
// spin is in the kinetic energy); free coordinates q = [θ_R, θ_L, θ_1, θ_2] (paper's q_g) with
//   Ṗ = S(φ) q̇:  ẋ = (r/2)(θ̇_R + θ̇_L) cos φ,  ẏ = (r/2)(θ̇_R + θ̇_L) sin φ,  φ̇ = r(θ̇_R − θ̇_L)/(2b)
// (no lateral slip of the axle, eq. 2), the other rows identity.
//
// Dynamics (eqs. 8-12). M(P) = Σ_bodies m J_vᵀ J_v + J_ωᵀ I J_ω from each body's translational
// Jacobian J_v = ∂p_com/∂P and its angular-velocity Jacobian J_ω: platform (COM at the axle
// midpoint, yaw inertia I_p), two wheels (centres ∓b n̂, spin inertia I_w, inertia about a
// diameter I_m), link 1 (COM on the joint axis, yaw inertia I_1), link 2 (slender rod, COM at
// l_2/2, inertia I_2⊥ about axes across it and I_2∥ about its axis), and each actuator's
// reflected rotor inertia on its own coordinate. C(P, Ṗ) from M's
// Christoffel symbols C_ij = Σ_k ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) Ṗ_k, with ∂M/∂P taken by
// Eigen's forward AutoDiff (M depends on φ, θ_1, θ_2 only). Gravity G = ∂V/∂P, V = g m_2 z_2.
// Eliminating the constraint force (multiply by Sᵀ, eq. 12):
//   M̃ = Sᵀ M S,   C̃ = Sᵀ(M Ṡ + C S),   G̃ = Sᵀ G,   B̃ = Sᵀ B = I₄
// (the wheel torques act on θ_R, θ_L and the joint torques on θ_1, θ_2, so B̃ is the identity).
// A force F on the end effector enters as J_eᵀ F with J_e = ∂p_e/∂P · S (ṗ_e = J_e q̇).
// M̃ is symmetric positive definite, dM̃/dt − 2C̃ is skew-symmetric (both halves, SᵀMṠ − ṠᵀMS and
// Sᵀ(Ṁ − 2C)S, are), and without input, friction and gravity ½ q̇ᵀ M̃ q̇ is conserved: tests show all
// three numerically.
//
// Parameters: paper 003's Table I where it gives them; the rest are our assumptions (see the
// plant's parameter descriptions).

#include <Eigen/Core>

namespace wmrlab {

struct WmmGeometry {
  double platform_mass = 5.0;         // m_p [kg] (Table I)
  double wheel_mass = 0.58;           // m_w, each wheel [kg] (Table I)
  double link1_mass = 0.5;            // m_1 [kg] (Table I)
  double link2_mass = 0.45;           // m_2 [kg] (Table I)
  double link1_length = 0.11;         // l_1 [m] (Table I)
  double link2_length = 0.11;         // l_2 [m] (not in the paper: taken equal to l_1)
  double arm_offset = 0.145;          // d, axle midpoint to arm base [m] (Table I)
  double half_track = 0.2;            // b, half the wheel distance 2l = 0.4 m [m] (Table I)
  double wheel_radius = 0.075;        // r [m] (Table I)
  double base_height = 0.2;           // h_0, arm base above the ground [m] (assumed)
  double platform_inertia = 0.1;      // I_p about the vertical [kg m²] (assumed: 0.4 x 0.3 m box)
  double wheel_spin_inertia = 0.0016;     // I_w [kg m²] (assumed: uniform disc, ½ m r²)
  double wheel_diameter_inertia = 0.0008; // I_m [kg m²] (assumed: ¼ m r²)
  double link1_inertia = 1e-4;        // I_1 about its axis [kg m²] (assumed: 2 cm radius cylinder)
  double link2_inertia = 4.5e-4;      // I_2⊥ about its COM, across the rod [kg m²] (assumed: m l²/12)
  double link2_axial_inertia = 2e-5;  // I_2∥ about the rod's axis [kg m²] (assumed)
  double gravity = 9.81;              // g [m/s²]
  // Reflected rotor inertia of each actuator (J_rotor n² through its gearbox) on θ_R, θ_L, θ_1,
  // θ_2 [kg m²] (assumed: a 1e-6 kg m² rotor behind a 100:1 gear). It dominates the small links'
  // inertia, as in real geared arms, and sets how fast the paper's gains may be sampled.
  double actuator_inertia[4] = {0.01, 0.01, 0.01, 0.01};
};

using Vector4 = Eigen::Matrix<double, 4, 1>;
using Matrix4 = Eigen::Matrix<double, 4, 4>;
using Matrix34 = Eigen::Matrix<double, 3, 4>;
using Matrix7 = Eigen::Matrix<double, 7, 7>;
using Matrix74 = Eigen::Matrix<double, 7, 4>;

// Everything the equations of motion need at one configuration and velocity.
struct WmmTerms {
  Matrix4 mass = Matrix4::Zero();          // M̃(q)
  Matrix4 coriolis = Matrix4::Zero();      // C̃(q, q̇)
  Vector4 gravity = Vector4::Zero();       // G̃(q)
  Matrix34 ee_jacobian = Matrix34::Zero(); // J_e: ṗ_e = J_e q̇
  Eigen::Vector3d ee_bias = Eigen::Vector3d::Zero();  // J̇_e q̇ (p̈_e = J_e q̈ + J̇_e q̇)
  Eigen::Vector3d ee_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d ee_velocity = Eigen::Vector3d::Zero();
};

class WmmModel {
 public:
  WmmModel() = default;
  explicit WmmModel(const WmmGeometry& geometry) : g_(geometry) {}
  const WmmGeometry& geometry() const { return g_; }

  // The terms at platform pose [x, y, φ], joints [θ_1, θ_2] and free velocities q̇. No allocation.
  void Evaluate(const Eigen::Vector3d& pose, double theta1, double theta2, const Vector4& qdot, WmmTerms& out) const;

  // The unconstrained M(P) and C(P, Ṗ) (7x7) and S(φ), for tests of the reduction.
  void Unconstrained(double phi, double theta1, double theta2, const Eigen::Matrix<double, 7, 1>& pdot, Matrix7& mass,
                     Matrix7& coriolis) const;
  Matrix74 ConstraintBasis(double phi) const;  // S(φ)

  Eigen::Vector3d EndEffector(const Eigen::Vector3d& pose, double theta1, double theta2) const;
  // ṗ_e = J_e q̇ without the dynamics (cheaper than Evaluate: no derivatives of M).
  Eigen::Vector3d EndEffectorVelocity(const Eigen::Vector3d& pose, double theta1, double theta2, const Vector4& qdot) const;
  // Platform velocities [v, φ̇] of wheel rates [θ̇_R, θ̇_L].
  Eigen::Vector2d PlatformVelocity(double right_rate, double left_rate) const {
    const double r = g_.wheel_radius, b = g_.half_track;
    return {0.5 * r * (right_rate + left_rate), 0.5 * r * (right_rate - left_rate) / b};
  }

 private:
  WmmGeometry g_;
};

}  // namespace wmrlab

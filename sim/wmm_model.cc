#include "sim/wmm_model.h"

#include <cmath>

#include <unsupported/Eigen/AutoDiff>

namespace wmrlab {

namespace {

// Indices into P = [x, y, φ, θ_R, θ_L, θ_1, θ_2].
constexpr int kX = 0, kY = 1, kPhi = 2, kRight = 3, kLeft = 4, kJoint1 = 5, kJoint2 = 6;
// The coordinates M(P) depends on, in the order of the AutoDiff derivative vector.
constexpr int kConfiguration[3] = {kPhi, kJoint1, kJoint2};

using Ad = Eigen::AutoDiffScalar<Eigen::Vector3d>;
template <typename T>
using Jacobian = Eigen::Matrix<T, 3, 7>;

// The coordinates a body's translational Jacobian can depend on (its other columns are zero):
// x, y, φ, θ_1, θ_2. Skipping the wheel-angle columns and using symmetry keeps AutoDiff cheap.
constexpr int kMoving[5] = {kX, kY, kPhi, kJoint1, kJoint2};

// m J_vᵀ J_v added to M.
template <typename T>
void AddTranslational(double mass, const Jacobian<T>& jv, Eigen::Matrix<T, 7, 7>& m) {
  for (int a = 0; a < 5; ++a)
    for (int b = a; b < 5; ++b) {
      const int i = kMoving[a], j = kMoving[b];
      const T value = mass * (jv(0, i) * jv(0, j) + jv(1, i) * jv(1, j) + jv(2, i) * jv(2, j));
      m(i, j) += value;
      if (i != j) m(j, i) += value;
    }
}

// I ω_axis² with ω_axis the sum of the rates of `first` and (if ≥ 0) `second`: adds I w wᵀ to M.
template <typename T>
void AddRotational(const T& inertia, int first, int second, Eigen::Matrix<T, 7, 7>& m) {
  m(first, first) += inertia;
  if (second < 0) return;
  m(second, second) += inertia;
  m(first, second) += inertia;
  m(second, first) += inertia;
}

// ∂p/∂P of the point `along` metres along link 2 (its COM at l_2/2, the end effector at l_2).
template <typename T>
Jacobian<T> Link2PointJacobian(const WmmGeometry& g, const T& phi, const T& theta1, const T& theta2, double along) {
  using std::cos;
  using std::sin;
  const T psi = phi + theta1;
  const T c2 = cos(theta2), s2 = sin(theta2), cpsi = cos(psi), spsi = sin(psi);
  Jacobian<T> j = Jacobian<T>::Zero();
  j(0, kX) = T(1.0);
  j(1, kY) = T(1.0);
  j(0, kPhi) = -g.arm_offset * sin(phi) - along * c2 * spsi;
  j(1, kPhi) = g.arm_offset * cos(phi) + along * c2 * cpsi;
  j(0, kJoint1) = -along * c2 * spsi;
  j(1, kJoint1) = along * c2 * cpsi;
  j(0, kJoint2) = -along * s2 * cpsi;
  j(1, kJoint2) = -along * s2 * spsi;
  j(2, kJoint2) = along * c2;
  return j;
}

// ∂p/∂P of a point fixed on the platform, `forward` ahead of the axle midpoint and `left` to its left.
template <typename T>
Jacobian<T> PlatformPointJacobian(const T& phi, double forward, double left) {
  using std::cos;
  using std::sin;
  Jacobian<T> j = Jacobian<T>::Zero();
  j(0, kX) = T(1.0);
  j(1, kY) = T(1.0);
  j(0, kPhi) = -forward * sin(phi) - left * cos(phi);
  j(1, kPhi) = forward * cos(phi) - left * sin(phi);
  return j;
}

// M(P) from the bodies' Jacobians (see the header), and the end effector's ∂p_e/∂P.
template <typename T>
void MassMatrixAndEeJacobian(const WmmGeometry& g, const T& phi, const T& theta1, const T& theta2,
                             Eigen::Matrix<T, 7, 7>& m, Jacobian<T>& ee) {
  using std::cos;
  using std::sin;
  m.setZero();
  AddTranslational(g.platform_mass, PlatformPointJacobian(phi, 0.0, 0.0), m);
  AddTranslational(g.wheel_mass, PlatformPointJacobian(phi, 0.0, -g.half_track), m);  // right wheel
  AddTranslational(g.wheel_mass, PlatformPointJacobian(phi, 0.0, g.half_track), m);   // left wheel
  AddTranslational(g.link1_mass, PlatformPointJacobian(phi, g.arm_offset, 0.0), m);
  AddTranslational(g.link2_mass, Link2PointJacobian(g, phi, theta1, theta2, 0.5 * g.link2_length), m);

  // Yaw φ̇ (platform, both wheels about a diameter), wheel spins, arm yaw ψ̇ = φ̇ + θ̇_1.
  AddRotational(T(g.platform_inertia + 2.0 * g.wheel_diameter_inertia), kPhi, -1, m);
  AddRotational(T(g.wheel_spin_inertia), kRight, -1, m);
  AddRotational(T(g.wheel_spin_inertia), kLeft, -1, m);
  AddRotational(T(g.link1_inertia), kPhi, kJoint1, m);
  // Link 2: ψ̇ splits into ψ̇ cos θ_2 across the rod and ψ̇ sin θ_2 along it; θ̇_2 is across it.
  const T c2 = cos(theta2), s2 = sin(theta2);
  const T link2_yaw_inertia = g.link2_inertia * (c2 * c2) + g.link2_axial_inertia * (s2 * s2);
  AddRotational(link2_yaw_inertia, kPhi, kJoint1, m);
  AddRotational(T(g.link2_inertia), kJoint2, -1, m);
  const int actuated[4] = {kRight, kLeft, kJoint1, kJoint2};
  for (int i = 0; i < 4; ++i) AddRotational(T(g.actuator_inertia[i]), actuated[i], -1, m);

  ee = Link2PointJacobian(g, phi, theta1, theta2, g.link2_length);
}


}  // namespace

Matrix74 WmmModel::ConstraintBasis(double phi) const {
  const double r = g_.wheel_radius, b = g_.half_track;
  Matrix74 s = Matrix74::Zero();
  s(kX, 0) = s(kX, 1) = 0.5 * r * std::cos(phi);
  s(kY, 0) = s(kY, 1) = 0.5 * r * std::sin(phi);
  s(kPhi, 0) = 0.5 * r / b;
  s(kPhi, 1) = -0.5 * r / b;
  s(kRight, 0) = 1.0;
  s(kLeft, 1) = 1.0;
  s(kJoint1, 2) = 1.0;
  s(kJoint2, 3) = 1.0;
  return s;
}

Eigen::Vector3d WmmModel::EndEffector(const Eigen::Vector3d& pose, double theta1, double theta2) const {
  const double psi = pose.z() + theta1, reach = g_.link2_length * std::cos(theta2);
  return {pose.x() + g_.arm_offset * std::cos(pose.z()) + reach * std::cos(psi),
          pose.y() + g_.arm_offset * std::sin(pose.z()) + reach * std::sin(psi),
          g_.base_height + g_.link1_length + g_.link2_length * std::sin(theta2)};
}

Eigen::Vector3d WmmModel::EndEffectorVelocity(const Eigen::Vector3d& pose, double theta1, double theta2,
                                              const Vector4& qdot) const {
  const Jacobian<double> ee = Link2PointJacobian(g_, pose.z(), theta1, theta2, g_.link2_length);
  return ee * (ConstraintBasis(pose.z()) * qdot);
}

namespace {

// M(P) and its partial derivatives ∂M/∂P_k (k = φ, θ_1, θ_2), likewise ∂p_e/∂P.
struct Differentiated {
  Matrix7 mass;
  Matrix7 mass_derivative[3];
  Eigen::Matrix<double, 3, 7> ee;
  Eigen::Matrix<double, 3, 7> ee_derivative[3];
};

void Differentiate(const WmmGeometry& g, double phi, double theta1, double theta2, Differentiated& out) {
  const Ad phi_ad(phi, 3, 0), theta1_ad(theta1, 3, 1), theta2_ad(theta2, 3, 2);
  Eigen::Matrix<Ad, 7, 7> m;
  Jacobian<Ad> ee;
  MassMatrixAndEeJacobian(g, phi_ad, theta1_ad, theta2_ad, m, ee);
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j) {
      out.mass(i, j) = m(i, j).value();
      const Eigen::Vector3d& d = m(i, j).derivatives();
      // A constant entry carries an empty derivative vector.
      for (int k = 0; k < 3; ++k) out.mass_derivative[k](i, j) = d.size() == 3 ? d[k] : 0.0;
    }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 7; ++j) {
      out.ee(i, j) = ee(i, j).value();
      const Eigen::Vector3d& d = ee(i, j).derivatives();
      for (int k = 0; k < 3; ++k) out.ee_derivative[k](i, j) = d.size() == 3 ? d[k] : 0.0;
    }
}

// C(P, Ṗ) from the Christoffel symbols of M (only ∂M/∂φ, ∂M/∂θ_1, ∂M/∂θ_2 are non-zero):
//   C_ij = ½ Σ_k ∂_k M_ij Ṗ_k + ½ Σ_k ∂_j M_ik Ṗ_k − ½ Σ_k ∂_i M_jk Ṗ_k.
Matrix7 Christoffel(const Differentiated& d, const Eigen::Matrix<double, 7, 1>& pdot) {
  Matrix7 c = Matrix7::Zero();
  for (int n = 0; n < 3; ++n) {
    const int k = kConfiguration[n];
    const Eigen::Matrix<double, 7, 1> derivative_times_rate = d.mass_derivative[n] * pdot;
    c += 0.5 * pdot[k] * d.mass_derivative[n];
    c.col(k) += 0.5 * derivative_times_rate;
    c.row(k) -= 0.5 * derivative_times_rate.transpose();
  }
  return c;
}

}  // namespace

void WmmModel::Unconstrained(double phi, double theta1, double theta2, const Eigen::Matrix<double, 7, 1>& pdot,
                             Matrix7& mass, Matrix7& coriolis) const {
  Differentiated d;
  Differentiate(g_, phi, theta1, theta2, d);
  mass = d.mass;
  coriolis = Christoffel(d, pdot);
}

void WmmModel::Evaluate(const Eigen::Vector3d& pose, double theta1, double theta2, const Vector4& qdot,
                        WmmTerms& out) const {
  const double phi = pose.z();
  Differentiated d;
  Differentiate(g_, phi, theta1, theta2, d);
  const Matrix74 s = ConstraintBasis(phi);
  const Eigen::Matrix<double, 7, 1> pdot = s * qdot;
  // Ṡ = ∂S/∂φ φ̇: only the x and y rows depend on φ.
  Matrix74 sdot = Matrix74::Zero();
  const double half_r = 0.5 * g_.wheel_radius, phi_rate = pdot[kPhi];
  sdot(kX, 0) = sdot(kX, 1) = -half_r * std::sin(phi) * phi_rate;
  sdot(kY, 0) = sdot(kY, 1) = half_r * std::cos(phi) * phi_rate;

  const Matrix7 c = Christoffel(d, pdot);
  out.mass = s.transpose() * d.mass * s;
  out.mass = 0.5 * (out.mass + out.mass.transpose());  // exact symmetry despite rounding
  out.coriolis = s.transpose() * (d.mass * sdot + c * s);
  out.gravity.setZero();
  out.gravity[3] = g_.gravity * g_.link2_mass * 0.5 * g_.link2_length * std::cos(theta2);

  out.ee_jacobian = d.ee * s;
  Eigen::Matrix<double, 3, 7> ee_rate = Eigen::Matrix<double, 3, 7>::Zero();  // d/dt ∂p_e/∂P
  for (int n = 0; n < 3; ++n) ee_rate += pdot[kConfiguration[n]] * d.ee_derivative[n];
  out.ee_bias = ee_rate * pdot + d.ee * (sdot * qdot);
  out.ee_position = EndEffector(pose, theta1, theta2);
  out.ee_velocity = out.ee_jacobian * qdot;
}

}  // namespace wmrlab

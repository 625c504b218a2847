#include "controllers/backstepping_observer_controller.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <Eigen/LU>
#include <unsupported/Eigen/AutoDiff>

#include "controllers/models/plant_models.h"

namespace wmrlab {

namespace {

// Forward-mode derivatives with respect to (x_e, y_e, φ_e, v_r, ω_r); fixed size, no allocation.
using Derivatives = Eigen::Matrix<double, 5, 1>;
using Dual = Eigen::AutoDiffScalar<Derivatives>;

[[maybe_unused]] double ValueOf(double x) { return x; }
double ValueOf(const Dual& x) { return x.value(); }

// sin x / x and (1 − cos x)/x, smooth through 0 (Taylor series below 1e-3, where the
// truncation error of the quotient would exceed the series' own).
template <typename T>
T Sinc(const T& x) {
  using std::sin;
  if (std::fabs(ValueOf(x)) < 1e-3) return T(1.0) - x * x / 6.0 + x * x * x * x / 120.0;
  return sin(x) / x;
}
template <typename T>
T Cosc(const T& x) {
  using std::cos;
  if (std::fabs(ValueOf(x)) < 1e-3) return x / 2.0 - x * x * x / 24.0;
  return (T(1.0) - cos(x)) / x;
}

// The kinematic law of the derivation, section 1, with its intermediate quantities.
template <typename T>
struct KinematicLaw {
  T v_d, w_d, gamma1, gamma2, gamma3, phi_bar, a;
};

template <typename T>
KinematicLaw<T> Law(const T& xe, const T& ye, const T& phie, const T& vr, const T& wr,
                    const BacksteppingKinematicGains& g) {
  using std::asin;
  using std::cos;
  using std::sin;
  using std::sqrt;
  KinematicLaw<T> law;
  law.gamma1 = sqrt(T(1.0) + xe * xe + ye * ye);
  const T ratio = g.k * ye / law.gamma1;
  law.gamma2 = sqrt(T(1.0) - ratio * ratio);
  law.phi_bar = phie + asin(ratio);
  law.gamma3 = sqrt(T(1.0) + law.phi_bar * law.phi_bar);
  const T xi = vr * ye * law.gamma2 * Sinc(law.phi_bar) / law.gamma1 +
               g.k * vr * ye * ye * Cosc(law.phi_bar) / (law.gamma1 * law.gamma1);
  law.a = T(1.0) + g.k * xe / (law.gamma1 * law.gamma2);
  law.v_d = vr * cos(phie) + g.k1 * xe / law.gamma1;
  const T n = g.k * (vr * sin(phie) * (T(1.0) + xe * xe) + xe * ye * (law.v_d - vr * cos(phie))) /
              (law.gamma1 * law.gamma1 * law.gamma1 * law.gamma2);
  law.w_d = (wr + n + g.k2 * law.phi_bar / law.gamma3 + law.gamma3 * xi) / law.a;
  return law;
}

Dual Seed(double value, int index) { return Dual(value, Derivatives::Unit(index)); }

}  // namespace

BacksteppingKinematics EvaluateBacksteppingKinematics(const Eigen::Vector3d& e, const ReferencePoint& r,
                                                      const BacksteppingKinematicGains& g) {
  const KinematicLaw<Dual> law =
      Law(Seed(e.x(), 0), Seed(e.y(), 1), Seed(e.z(), 2), Seed(r.v, 3), Seed(r.omega, 4), g);
  BacksteppingKinematics out;
  out.desired = {law.v_d.value(), law.w_d.value()};
  // ė = E0 + E1 ν (the error dynamics (E)), so ν̇_d = J_e (E0 + E1 ν) + J_r [v̇_r, ω̇_r].
  Eigen::Matrix<double, 2, 5> jacobian;
  jacobian.row(0) = law.v_d.derivatives().transpose();
  jacobian.row(1) = law.w_d.derivatives().transpose();
  const Eigen::Vector3d e0(r.v * std::cos(e.z()), r.v * std::sin(e.z()), r.omega);
  Eigen::Matrix<double, 3, 2> e1;
  e1 << -1.0, e.y(), 0.0, -e.x(), 0.0, -1.0;
  out.drift = jacobian.leftCols<3>() * e0 + jacobian.rightCols<2>() * Eigen::Vector2d(r.dv, r.domega);
  out.gain = jacobian.leftCols<3>() * e1;

  const double gamma1 = law.gamma1.value(), gamma2 = law.gamma2.value(), gamma3 = law.gamma3.value();
  const double phi_bar = law.phi_bar.value();
  const double n_v = g.k * e.x() * e.y() / (gamma1 * gamma1 * gamma1 * gamma2);
  out.coupling = {e.x() / gamma1 - n_v * phi_bar / gamma3, law.a.value() * phi_bar / gamma3};
  out.w0 = (g.k1 * e.x() * e.x() + g.k * r.v * e.y() * e.y()) / (gamma1 * gamma1) +
           g.k2 * phi_bar * phi_bar / (gamma3 * gamma3);
  out.v0 = gamma1 + gamma3 - 2.0;
  out.phi_bar = phi_bar;
  return out;
}

const ParameterSchema& BacksteppingObserverController::Schema() {
  static const ParameterSchema schema{
      Tunable(Between(Real("k", 0.9, "", "heading modification φ̄ = φ_e + arcsin(k y_e/Γ1), 0 < k < 1"), 0.01, 0.99)),
      Tunable(Positive(Real("k1", 1.0, "m/s", "kinematic gain: v_d = v_r cos φ_e + k1 x_e/Γ1"))),
      Tunable(Positive(Real("k2", 2.0, "rad/s", "kinematic gain on φ̄/Γ3 in ω_d"))),
      Tunable(Positive(Real("gain_v", 100.0, "N s/m", "K on the estimated forward velocity error"))),
      Tunable(Positive(Real("gain_omega", 10.0, "N m s/rad", "K on the estimated turn-rate error"))),
      Positive(Real("position_gain", 14.0, "1/s", "observer l_p: p̂' = v̂ h + l_p (p − p̂)")),
      Positive(Real("heading_gain", 14.0, "1/s", "observer l_θ: θ̂' = ω̂ + l_θ (θ − θ̂)")),
      Positive(Real("velocity_gain", 100.0, "1/s²", "observer λ_v: v̂' = â_v + λ_v hᵀ(p − p̂)")),
      Positive(Real("turn_rate_gain", 100.0, "1/s²", "observer λ_ω: ω̂' = â_ω + λ_ω (θ − θ̂)")),
      Tunable(AtLeast(RealArray("adaptation_gain", {10.0, 1.0, 1.0, 500.0, 50.0}, 5, "SI",
                                "diagonal of Γ for the estimates of [m̄, Ī, m_c d, δ_v, δ_ω]"),
                      0.0)),
      Positive(RealArray("initial_estimate_scale", {1.0, 1.0, 1.0}, 3, "",
                         "initial estimates of [m̄, Ī, m_c d] as multiples of the plant's values")),
      Positive(RealArray("estimate_bounds", {0.2, 5.0}, 2, "",
                         "projection box [lo, hi] of the estimates of m̄, Ī, m_c d as multiples of the plant's values")),
      AtLeast(RealArray("disturbance_bound", {200.0, 50.0}, 2, "N, N m", "projection box |d̂_v|, |d̂_ω|"), 0.0),
      AtLeast(Real("period", 0.0, "s", "control period; 0 = every integration step"), 0.0),
      DisturbanceTruth::Spec(),
  };
  return schema;
}

nlohmann::json BacksteppingObserverController::Resolve(const nlohmann::json& params, const std::string& pointer,
                                                       ValidationIssues& issues) {
  const std::size_t before = issues.size();
  nlohmann::json resolved = Schema().Resolve(params, pointer, issues);
  DisturbanceTruth::Resolve(resolved, pointer, issues);
  if (issues.size() != before) return resolved;
  const auto bounds = ReadRealArray(resolved.at("estimate_bounds"));
  const auto scale = ReadRealArray(resolved.at("initial_estimate_scale"));
  if (!(bounds[0] < bounds[1]))
    issues.Add(pointer + "/estimate_bounds", "must be [lo, hi] with lo < hi", &resolved.at("estimate_bounds"));
  for (std::size_t i = 0; i < 3; ++i)
    if (bounds[0] < bounds[1] && (scale[i] < bounds[0] || scale[i] > bounds[1]))
      issues.Add(pointer + "/initial_estimate_scale/" + std::to_string(i),
                 "must lie within estimate_bounds [" + RenderValue(bounds[0]) + ", " + RenderValue(bounds[1]) + "]",
                 &resolved.at("initial_estimate_scale")[i]);
  // The observer gains must leave room for the analysis constants μ of the derivation
  // (λ > μ² and l > μ for some μ > 0): always true for positive gains, so nothing to check.
  return resolved;
}

BacksteppingObserverController::BacksteppingObserverController(const nlohmann::json& params,
                                                               const ControllerContext& context)
    : SchemaTunedController(Schema(), params), period_(params.at("period").get<double>()) {
  // Its needs (BacksteppingObserverEntry) keep it to a torque-driven diffdrive: its law and proof
  // are written for torque input.
  model_ = DiffDriveModelOf(context.plant);
  input_matrix_ = model_.InputMatrix();
  input_matrix_inverse_ = input_matrix_.inverse();
  step_ = period_ > 0 ? period_ : context.dt;
  position_gain_ = params.at("position_gain").get<double>();
  heading_gain_ = params.at("heading_gain").get<double>();
  velocity_gain_ = params.at("velocity_gain").get<double>();
  turn_rate_gain_ = params.at("turn_rate_gain").get<double>();
  const Eigen::Vector2d inertia = model_.Inertia();
  nominal_ << inertia[0], inertia[1], model_.m_c * model_.d, 0.0, 0.0;
  const auto scale = ReadRealArray(params.at("initial_estimate_scale"));
  const auto bounds = ReadRealArray(params.at("estimate_bounds"));
  const auto disturbance_bound = ReadRealArray(params.at("disturbance_bound"));
  initial_ = nominal_;
  for (int i = 0; i < 3; ++i) {
    initial_[i] = scale[static_cast<std::size_t>(i)] * nominal_[i];
    lower_[i] = std::min(bounds[0] * nominal_[i], bounds[1] * nominal_[i]);  // m_c d may be negative
    upper_[i] = std::max(bounds[0] * nominal_[i], bounds[1] * nominal_[i]);
  }
  for (int i = 0; i < 2; ++i) {
    lower_[3 + i] = -disturbance_bound[static_cast<std::size_t>(i)];
    upper_[3 + i] = disturbance_bound[static_cast<std::size_t>(i)];
  }
  true_disturbance_ = DisturbanceTruth(params.at("true_disturbance"), context.seed);
  ReadTunables();
  estimate_ = initial_;
}

void BacksteppingObserverController::ReadTunables() {
  kinematic_.k = params_.at("k").get<double>();
  kinematic_.k1 = params_.at("k1").get<double>();
  kinematic_.k2 = params_.at("k2").get<double>();
  feedback_ = {params_.at("gain_v").get<double>(), params_.at("gain_omega").get<double>()};
  const auto gain = ReadRealArray(params_.at("adaptation_gain"));
  for (int i = 0; i < 5; ++i) adaptation_gain_[i] = gain[static_cast<std::size_t>(i)];
}

// ϑ = [m̄, Ī, m_c d, δ_v, δ_ω] enters f = M̂ φ + ĉ ω̂ J ν_d + … + d̂ with f = B̄τ = [force (N),
// torque (N·m)], so each unit is f's over what it multiplies: m̄ times v̇ (kg), Ī times ω̇
// (kg·m²), m_c d times ω ω_d (kg·m); d̂ = [δ_v, δ_ω] adds to f directly (N, N·m). V0 = Γ1 + Γ3 − 2 with Γ1 = √(1 + x_e² + y_e²):
// the paper adds 1 to x_e², so it reads the errors as numbers in m and V0 is dimensionless.
std::vector<ChannelSpec> BacksteppingObserverController::diagnostic_channels() const {
  std::vector<ChannelSpec> channels = {
      {"v_d", "m/s", "kinematic law's desired speed ν_d"},
      {"omega_d", "rad/s", "kinematic law's desired turn rate ν_d"},
      {"v_hat", "m/s", "observer's speed estimate ν̂"},
      {"omega_hat", "rad/s", "observer's turn-rate estimate ν̂"},
      {"x_hat", "m", "observer's position estimate p̂"},
      {"y_hat", "m", "observer's position estimate p̂"},
      {"theta_hat", "rad", "observer's heading estimate θ̂"},
      {"mass_hat", "kg", "adaptive estimate of m̄"},
      {"inertia_hat", "kg·m²", "adaptive estimate of Ī"},
      {"coriolis_hat", "kg·m", "adaptive estimate of m_c d"},
      {"disturbance_force_hat", "N", "adaptive estimate δ_v of the force disturbance"},
      {"disturbance_torque_hat", "N·m", "adaptive estimate δ_ω of the torque disturbance"},
      {"tau_d_estimate_right", "N·m", "wheel-torque disturbance estimate B̄⁻¹ d̂"},
      {"tau_d_estimate_left", "N·m", "wheel-torque disturbance estimate B̄⁻¹ d̂"},
      {"phi_bar", "rad", "modified heading error φ̄ = φ_e + arcsin(k y_e/Γ1)"},
      {"lyapunov_kinematic", "1", "V0 = Γ1 + Γ3 − 2 (eq. 11)"},
      {"projection_active", "1", "1 when a bound clipped an estimate this tick, else 0"}};
  true_disturbance_.AppendChannels(channels);
  return channels;
}

void BacksteppingObserverController::Reset(const Observation& first, const ReferencePoint&) {
  // The observer starts on the first measured pose, at rest.
  position_estimate_ = first.pose.head<2>();
  heading_estimate_ = first.pose.z();
  velocity_estimate_.setZero();
  estimate_ = initial_;
}

void BacksteppingObserverController::Compute(const ControllerInput& in, ControllerOutput& out) {
  // Only the measured pose is read: in.observation.velocity is never touched.
  const Eigen::Vector3d& pose = in.observation.pose;
  const Eigen::Vector3d error = TrackingError(pose, in.reference.pose);
  const BacksteppingKinematics kin = EvaluateBacksteppingKinematics(error, in.reference, kinematic_);

  const Eigen::Vector2d& nu_hat = velocity_estimate_;
  const Eigen::Vector2d z_hat = nu_hat - kin.desired;
  const Eigen::Vector2d phi = kin.drift + kin.gain * nu_hat;  // ν̇_d evaluated at ν̂
  const Eigen::Vector2d j_desired(-kin.desired[1], kin.desired[0]);  // J ν_d
  const Eigen::Vector2d mass_hat(estimate_[0], estimate_[1]);
  const double coriolis_hat = estimate_[2];
  const Eigen::Vector2d disturbance_hat(estimate_[3], estimate_[4]);
  const Eigen::Vector2d force = mass_hat.cwiseProduct(phi) + coriolis_hat * nu_hat[1] * j_desired + kin.coupling -
                                feedback_.cwiseProduct(z_hat) + disturbance_hat;
  const Eigen::Vector2d torque = input_matrix_inverse_ * force;
  out.command[0] = torque[0];
  out.command[1] = torque[1];

  // Rates of the observer and the adaptation at this tick (derivation sections 2 and 3).
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const Eigen::Vector2d position_error = pose.head<2>() - position_estimate_;
  const double forward_error = c * position_error[0] + s * position_error[1];  // ξ1 = hᵀ p̃
  const double heading_error = WrapAngle(pose.z() - heading_estimate_);
  const Eigen::Vector2d q_hat(nu_hat[1] * nu_hat[1], -nu_hat[1] * nu_hat[0]);
  const Eigen::Vector2d predicted = (force + coriolis_hat * q_hat - disturbance_hat).cwiseQuotient(mass_hat);  // â
  const Eigen::Vector2d position_rate = nu_hat[0] * Eigen::Vector2d(c, s) + position_gain_ * position_error;
  const double heading_rate = nu_hat[1] + heading_gain_ * heading_error;
  const Eigen::Vector2d velocity_rate = predicted + Eigen::Vector2d(velocity_gain_ * forward_error, turn_rate_gain_ * heading_error);
  Parameters regressor_times_error;  // Yᵀ ẑ
  regressor_times_error << phi[0] * z_hat[0], phi[1] * z_hat[1],
      -nu_hat[1] * kin.desired[1] * z_hat[0] + nu_hat[1] * kin.desired[0] * z_hat[1], z_hat[0], z_hat[1];

  Eigen::Index k = 0;
  for (double value : {kin.desired[0], kin.desired[1], nu_hat[0], nu_hat[1], position_estimate_[0],
                       position_estimate_[1], heading_estimate_, estimate_[0], estimate_[1], estimate_[2],
                       estimate_[3], estimate_[4]})
    out.diagnostics[k++] = value;
  const Eigen::Vector2d torque_estimate = input_matrix_inverse_ * disturbance_hat;  // δ = B̄ τ_d
  out.diagnostics[k++] = torque_estimate[0];
  out.diagnostics[k++] = torque_estimate[1];
  out.diagnostics[k++] = kin.phi_bar;
  out.diagnostics[k++] = kin.v0;

  // Explicit Euler over the coming interval, then the projection onto the box.
  position_estimate_ += step_ * position_rate;
  heading_estimate_ += step_ * heading_rate;
  velocity_estimate_ += step_ * velocity_rate;
  const Parameters unprojected = estimate_ - step_ * adaptation_gain_.cwiseProduct(regressor_times_error);
  estimate_ = unprojected.cwiseMax(lower_).cwiseMin(upper_);
  out.diagnostics[k++] = estimate_ == unprojected ? 0.0 : 1.0;
  true_disturbance_.Write(in.observation.t, out.diagnostics, k);
}

ControllerCatalog::Entry BacksteppingObserverEntry() {
  return ControllerEntry<BacksteppingObserverController>(
      "backstepping-observer", {.plants = {"diffdrive"}, .commands = {kWheelTorques}, .measures = {kPoseSignal}},
      "C3 (paper 000 section 3.2): robust output feedback from the measured pose only. Kinematic law from "
      "V0 = √(1 + x_e² + y_e²) + √(1 + φ̄²) − 2 with φ̄ = φ_e + arcsin(k y_e/Γ1), a velocity observer, a "
      "backstepped torque law and projected adaptive estimates of mass, inertia, the Coriolis coefficient and "
      "the lumped disturbance (derivation in controllers/backstepping_observer_derivation.md). diffdrive, "
      "torque input.");
}

}  // namespace wmrlab

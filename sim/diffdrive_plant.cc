#include "sim/diffdrive_plant.h"

#include <algorithm>
#include <cmath>

#include "sim/catalog.h"

namespace wmrlab {

Eigen::Vector2d DiffDriveModel::Friction(const Eigen::Vector2d& nu) const {
  // Coulomb friction smoothed over 1 mm/s (1 mrad/s): a true sign() would make RK4 chatter
  // around ν = 0 and break the step-size convergence order.
  constexpr double kSmoothing = 1e-3;
  return viscous_friction.cwiseProduct(nu) +
         Eigen::Vector2d(coulomb_friction[0] * std::tanh(nu[0] / kSmoothing),
                         coulomb_friction[1] * std::tanh(nu[1] / kSmoothing));
}

namespace {
// The wheel torques [τ_right, τ_left], or the armature voltages with motors.
DeclaredPlant::Channels DiffDriveChannels(bool motors) {
  const std::string input_unit = motors ? "V" : "N·m";
  return {{{"x", "m"}, {"y", "m"}, {"theta", "rad"}, {"v", "m/s"}, {"omega", "rad/s"}},
          {{"u0", input_unit}, {"u1", input_unit}}};
}
}  // namespace

DiffDrivePlant::DiffDrivePlant(DiffDriveParams params, nlohmann::json resolved_params)
    : PoseVelocityPlant("diffdrive", DiffDriveChannels(params.model.motors), std::move(resolved_params),
                        params.model.motors ? kMotorVoltages : kWheelTorques, params.measure_velocity),
      params_(std::move(params)) {
  const DiffDriveModel& m = params_.model;
  inverse_inertia_ = m.Inertia().cwiseInverse();
  inverse_radius_ = 1.0 / m.r;
  half_track_over_radius_ = m.b / m.r;
  coriolis_coefficient_ = m.m_c * m.d;
  has_friction_ = !m.viscous_friction.isZero() || !m.coulomb_friction.isZero();
}

Eigen::VectorXd DiffDrivePlant::InitialState() const {
  Eigen::VectorXd x(5);
  x << params_.initial_pose, params_.initial_velocity;
  return x;
}

void DiffDrivePlant::Derivative(double, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                                const PlantDisturbance& disturbance, Eigen::VectorXd& dx) const {
  const DiffDriveModel& m = params_.model;
  const Eigen::Vector2d nu(x[3], x[4]);
  const Eigen::Vector2d input(u[0], u[1]);
  const Eigen::Vector2d torque = (m.motors ? m.MotorTorque(input, nu) : input) - disturbance.torque;
  // M̄ ν̇ = B̄ τ − C̄(ν) ν − F(ν), written out: the same as DiffDriveModel::Acceleration (a test
  // holds the two equal) with the constants precomputed.
  double force_v = inverse_radius_ * (torque[0] + torque[1]) + coriolis_coefficient_ * nu[1] * nu[1];
  double force_omega = half_track_over_radius_ * (torque[0] - torque[1]) - coriolis_coefficient_ * nu[1] * nu[0];
  if (has_friction_) {
    const Eigen::Vector2d friction = m.Friction(nu);
    force_v -= friction[0];
    force_omega -= friction[1];
  }
  const Eigen::Vector2d accel(force_v * inverse_inertia_[0], force_omega * inverse_inertia_[1]);

  const double c = std::cos(x[2]), s = std::sin(x[2]);
  const double slip_right = disturbance.slip[0], slip_left = disturbance.slip[1], lateral = disturbance.slip[2];
  const double forward = nu[0] + 0.5 * (slip_right + slip_left);
  dx[0] = forward * c - lateral * s + disturbance.pose_rate[0];
  dx[1] = forward * s + lateral * c + disturbance.pose_rate[1];
  dx[2] = nu[1] + (slip_right - slip_left) / (2.0 * m.b) + disturbance.pose_rate[2];
  dx[3] = accel[0];
  dx[4] = accel[1];
}

void DiffDrivePlant::SaturateInput(Eigen::VectorXd& u) const {
  const double limit = params_.model.motors ? params_.voltage_limit : params_.torque_limit;
  if (limit > 0) {
    u[0] = std::clamp(u[0], -limit, limit);
    u[1] = std::clamp(u[1], -limit, limit);
  }
}

double DiffDrivePlant::KineticEnergy(const Eigen::VectorXd& x) const {
  const Eigen::Vector2d nu(x[3], x[4]);
  return 0.5 * nu.dot(params_.model.Inertia().cwiseProduct(nu));
}

DiffDriveModel ReadDiffDriveModel(const nlohmann::json& p) {
  DiffDriveModel m;
  m.m_c = p.at("m_c").get<double>();
  m.m_w = p.at("m_w").get<double>();
  m.I_c = p.at("I_c").get<double>();
  m.I_w = p.at("I_w").get<double>();
  m.I_m = p.at("I_m").get<double>();
  m.r = p.at("r").get<double>();
  m.b = p.at("b").get<double>();
  m.d = p.at("d").get<double>();
  const auto viscous = ReadRealArray(p.at("viscous_friction"));
  const auto coulomb = ReadRealArray(p.at("coulomb_friction"));
  m.viscous_friction = {viscous[0], viscous[1]};
  m.coulomb_friction = {coulomb[0], coulomb[1]};
  m.motors = p.at("motors").get<bool>();
  m.gear_ratio = p.at("gear_ratio").get<double>();
  m.torque_constant = p.at("torque_constant").get<double>();
  m.back_emf = p.at("back_emf").get<double>();
  m.armature_resistance = p.at("armature_resistance").get<double>();
  return m;
}

PlantCatalog::Entry DiffDrivePlantEntry() {
  PlantCatalog::Entry entry;
  entry.name = "diffdrive";
  entry.description =
      "P2: dynamic differential drive, M nu' + C(nu) nu + F(nu) = B (tau - tau_d), q' = S(q) nu; input wheel "
      "torques [right, left] (or armature voltages with motors). Defaults: paper 000's platform "
      "(r 0.098, b 0.2, d 0.3, 22 kg platform, 2 kg wheels; I_c 0.75 assumed, the paper gives none).";
  entry.schema = ParameterSchema{
      Choice("parameter_set", "paper000", {"paper000"},
             "named platform whose values are the defaults below (paper 000, section 4)"),
      Positive(Real("m_c", 22.0, "kg", "platform mass")),
      AtLeast(Real("m_w", 2.0, "kg", "mass of each wheel with its rotor"), 0.0),
      Positive(Real("I_c", 0.75, "kg m^2", "platform inertia about its centre of mass (assumed: 22 kg box 0.5 x 0.4 m)")),
      AtLeast(Real("I_w", 0.02, "kg m^2", "wheel inertia about its axle"), 0.0),
      AtLeast(Real("I_m", 0.005, "kg m^2", "wheel inertia about a diameter"), 0.0),
      Positive(Real("r", 0.098, "m", "wheel radius")),
      Positive(Real("b", 0.2, "m", "half track (axle midpoint to wheel)")),
      Real("d", 0.3, "m", "centre of mass ahead of the axle"),
      AtLeast(RealArray("viscous_friction", {0.0, 0.0}, 2, "N s/m, N m s/rad", "viscous friction on [v, omega]"), 0.0),
      AtLeast(RealArray("coulomb_friction", {0.0, 0.0}, 2, "N, N m", "Coulomb friction on [v, omega] (smoothed over 1e-3)"),
              0.0),
      AtLeast(Real("torque_limit", 0.0, "N m", "saturation of each wheel torque; 0 = none"), 0.0),
      Boolean("motors", false, "DC motors: the input is armature voltage (paper 002's actuator model)"),
      Positive(Real("gear_ratio", 20.0, "", "motor gear ratio n")),
      Positive(Real("torque_constant", 0.05, "N m/A", "motor torque constant K_tau")),
      AtLeast(Real("back_emf", 0.05, "V s/rad", "motor back-EMF constant K_b"), 0.0),
      Positive(Real("armature_resistance", 1.0, "ohm", "armature resistance R_a")),
      AtLeast(Real("voltage_limit", 24.0, "V", "saturation of each armature voltage; 0 = none"), 0.0),
      RealArray("initial_pose", {0.0, 0.0, 0.0}, 3, "m, m, rad", "start pose [x, y, theta]"),
      RealArray("initial_velocity", {0.0, 0.0}, 2, "m/s, rad/s", "start velocity [v, omega]"),
      Boolean("measure_velocity", true, "the sensors report [v, omega] as well as the pose"),
  };
  entry.make = [](const nlohmann::json& p) -> std::unique_ptr<Plant> {
    DiffDriveParams params;
    params.model = ReadDiffDriveModel(p);
    params.torque_limit = p.at("torque_limit").get<double>();
    params.voltage_limit = p.at("voltage_limit").get<double>();
    const auto pose = ReadRealArray(p.at("initial_pose"));
    const auto velocity = ReadRealArray(p.at("initial_velocity"));
    params.initial_pose = {pose[0], pose[1], pose[2]};
    params.initial_velocity = {velocity[0], velocity[1]};
    params.measure_velocity = p.at("measure_velocity").get<bool>();
    return std::make_unique<DiffDrivePlant>(params, p);
  };
  return entry;
}

}  // namespace wmrlab

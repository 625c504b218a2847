#include "sim/wmm_plant.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "sim/catalog.h"

namespace wmrlab {

namespace {
constexpr int kPose = 0, kQ = 3, kRates = 7, kAccelerometer = 11, kForceSensor = 14;
// Noise indices per observation: 3 pose (SensorNoise), 4 + 4 joint, 3 + 3 sensors.
constexpr std::uint64_t kNoisePerObservation = 17;

DeclaredPlant::Channels WmmChannels() {
  DeclaredPlant::Channels channels;
  channels.state = {{"x", "m"},
                    {"y", "m"},
                    {"theta", "rad"},
                    {"theta_r", "rad"},
                    {"theta_l", "rad"},
                    {"theta_1", "rad"},
                    {"theta_2", "rad"},
                    {"theta_r_dot", "rad/s"},
                    {"theta_l_dot", "rad/s"},
                    {"theta_1_dot", "rad/s"},
                    {"theta_2_dot", "rad/s"},
                    {"accelerometer_x", "m/s²"},
                    {"accelerometer_y", "m/s²"},
                    {"accelerometer_z", "m/s²"},
                    {"force_sensor_x", "N"},
                    {"force_sensor_y", "N"},
                    {"force_sensor_z", "N"}};
  channels.input = {{"u0", "N·m"}, {"u1", "N·m"}, {"u2", "N·m"}, {"u3", "N·m"}};
  channels.tracking_error = {{"ee_x_e", "m"}, {"ee_y_e", "m"}, {"ee_z_e", "m"}};
  channels.tracking_reference = {{"ee_x_ref", "m"}, {"ee_y_ref", "m"}, {"ee_z_ref", "m"}};
  channels.output = {{"ee_x", "m"},
                     {"ee_y", "m"},
                     {"ee_z", "m"},
                     {"wall_force", "N"},
                     {"penetration", "m"},
                     {"force_x", "N"},
                     {"force_y", "N"},
                     {"force_z", "N"}};
  return channels;
}
}  // namespace

WmmPlant::WmmPlant(WmmParams params, nlohmann::json resolved_params)
    : DeclaredPlant("wmm", WmmChannels(), std::move(resolved_params)),
      params_(std::move(params)),
      model_(params_.geometry) {}

Eigen::VectorXd WmmPlant::InitialState() const {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(17);
  x.segment<3>(kPose) = params_.initial_pose;
  x.segment<4>(kQ) = params_.initial_q;
  x.segment<4>(kRates) = params_.initial_rates;
  return x;
}

WmmContact WmmPlant::Contact(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
                             const Eigen::Vector3d& disturbance) const {
  WmmContact contact;
  const double penetration = position.x() - params_.wall_x;
  const double push = params_.wall_stiffness * penetration + params_.wall_damping * velocity.x();
  if (penetration >= 0 && push > 0) {
    contact.in_contact = true;
    contact.penetration = penetration;
    contact.force = Eigen::Vector3d(-push, 0.0, 0.0);
  } else {
    contact.force = disturbance;
  }
  return contact;
}

void WmmPlant::Accelerations(const Eigen::VectorXd& x, const Vector4& torque, const Eigen::Vector3d& disturbance,
                             Vector4& qddot, Eigen::Vector3d& ee_acceleration, Eigen::Vector3d& ee_force) const {
  const Vector4 rates = x.segment<4>(kRates);
  WmmTerms terms;
  model_.Evaluate(x.segment<3>(kPose), x[kQ + 2], x[kQ + 3], rates, terms);
  const WmmContact contact = Contact(terms.ee_position, terms.ee_velocity, disturbance);
  Matrix4 inertia = terms.mass;
  Vector4 force = torque - terms.coriolis * rates - terms.gravity - params_.viscous_friction.cwiseProduct(rates) +
                  terms.ee_jacobian.transpose() * contact.force;
  if (contact.in_contact && params_.wall_mass > 0) {
    // The wall's mass rides with the end effector along x: −M_m p̈_x = −M_m (j_x q̈ + (J̇ q̇)_x).
    const Eigen::Matrix<double, 1, 4> jx = terms.ee_jacobian.row(0);
    inertia += params_.wall_mass * jx.transpose() * jx;
    force -= params_.wall_mass * jx.transpose() * terms.ee_bias.x();
  }
  qddot = inertia.llt().solve(force);
  ee_acceleration = terms.ee_jacobian * qddot + terms.ee_bias;
  ee_force = contact.force;
  if (contact.in_contact) ee_force.x() -= params_.wall_mass * ee_acceleration.x();
}

void WmmPlant::Derivative(double, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                          const PlantDisturbance& disturbance, Eigen::VectorXd& dx) const {
  const Eigen::Vector2d platform = model_.PlatformVelocity(x[kRates], x[kRates + 1]);
  const double phi = x[kPose + 2];
  dx[kPose] = platform[0] * std::cos(phi);
  dx[kPose + 1] = platform[0] * std::sin(phi);
  dx[kPose + 2] = platform[1];
  dx.segment<4>(kQ) = x.segment<4>(kRates);
  Vector4 qddot;
  Eigen::Vector3d acceleration, force;
  Accelerations(x, u.head<4>(), disturbance.force, qddot, acceleration, force);
  dx.segment<4>(kRates) = qddot;
  const double lag = 1.0 / params_.sensor_time_constant;
  dx.segment<3>(kAccelerometer) = lag * (acceleration - x.segment<3>(kAccelerometer));
  dx.segment<3>(kForceSensor) = lag * (force - x.segment<3>(kForceSensor));
}

void WmmPlant::SaturateInput(Eigen::VectorXd& u) const {
  for (int i = 0; i < 4; ++i)
    if (params_.max_torque[i] > 0) u[i] = std::clamp(u[i], -params_.max_torque[i], params_.max_torque[i]);
}

void WmmPlant::Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
                       Observation& out) const {
  out.t = t;
  out.pose = x.segment<3>(kPose);
  out.velocity.resize(0);
  out.extra.resize(kObservationSize);
  out.extra.segment<4>(kObservationQ) = x.segment<4>(kQ);
  out.extra.segment<4>(kObservationRates) = x.segment<4>(kRates);
  out.extra.segment<3>(kObservationAcceleration) = x.segment<3>(kAccelerometer);
  out.extra.segment<3>(kObservationForce) = x.segment<3>(kForceSensor);
  const std::uint64_t base = kNoisePerObservation * index;
  auto gaussian = [&](std::uint64_t k) { return noise.stream.Gaussian(base + k); };
  if (noise.active()) {
    out.pose[0] += noise.position_std * gaussian(0);
    out.pose[1] += noise.position_std * gaussian(1);
    out.pose[2] += noise.heading_std * gaussian(2);
  }
  const WmmParams& p = params_;
  for (int i = 0; i < 4; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    if (p.encoder_noise_std > 0) out.extra[kObservationQ + i] += p.encoder_noise_std * gaussian(3 + k);
    if (p.rate_noise_std > 0) out.extra[kObservationRates + i] += p.rate_noise_std * gaussian(7 + k);
  }
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    if (p.acceleration_noise_std > 0) out.extra[kObservationAcceleration + i] += p.acceleration_noise_std * gaussian(11 + k);
    if (p.force_noise_std > 0) out.extra[kObservationForce + i] += p.force_noise_std * gaussian(14 + k);
  }
  // The end effector as the noisy sensors place it.
  const Vector4 q = out.extra.segment<4>(kObservationQ), rates = out.extra.segment<4>(kObservationRates);
  out.extra.segment<3>(kObservationEe) = model_.EndEffector(out.pose, q[2], q[3]);
  out.extra.segment<3>(kObservationEeVelocity) = model_.EndEffectorVelocity(out.pose, q[2], q[3], rates);
}

bool WmmPlant::WithinBounds(const Eigen::VectorXd& x) const {
  if (!StateFiniteAndBounded(x, 1e4)) return false;
  for (int i = 0; i < 4; ++i)
    if (std::fabs(x[kRates + i]) > 1e4) return false;
  return true;
}

Eigen::Vector3d WmmPlant::Pose(const Eigen::VectorXd& x) const {
  const Eigen::Vector3d ee = model_.EndEffector(x.segment<3>(kPose), x[kQ + 2], x[kQ + 3]);
  return {ee.x(), ee.y(), x[kPose + 2]};
}

double WmmPlant::KineticEnergy(const Eigen::VectorXd& x) const {
  const Vector4 rates = x.segment<4>(kRates);
  WmmTerms terms;
  model_.Evaluate(x.segment<3>(kPose), x[kQ + 2], x[kQ + 3], rates, terms);
  return 0.5 * rates.dot(terms.mass * rates);
}

void WmmPlant::Tracking(double, const Eigen::VectorXd& x, const ReferencePoint& reference, std::span<double> out) const {
  const Eigen::Vector3d ee = model_.EndEffector(x.segment<3>(kPose), x[kQ + 2], x[kQ + 3]);
  const bool has_reference = reference.extra.size() >= kReferenceEeSize;
  const Eigen::Vector3d ee_ref =
      has_reference ? Eigen::Vector3d(reference.extra.segment<3>(kReferenceEe)) : Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) out[static_cast<std::size_t>(i)] = has_reference ? ee_ref[i] - ee[i] : 0.0;
  for (int i = 0; i < 3; ++i) out[static_cast<std::size_t>(3 + i)] = ee_ref[i];
}

void WmmPlant::Outputs(double, const Eigen::VectorXd& x, std::span<double> out) const {
  const Eigen::Vector3d ee = model_.EndEffector(x.segment<3>(kPose), x[kQ + 2], x[kQ + 3]);
  const Eigen::Vector3d ee_velocity = model_.EndEffectorVelocity(x.segment<3>(kPose), x[kQ + 2], x[kQ + 3], x.segment<4>(kRates));
  const WmmContact contact = Contact(ee, ee_velocity, Eigen::Vector3d::Zero());
  std::size_t k = 0;
  for (int i = 0; i < 3; ++i) out[k++] = ee[i];
  out[k++] = contact.in_contact ? contact.force.x() - params_.wall_mass * x[kAccelerometer] : 0.0;
  out[k++] = contact.penetration;
  for (int i = 0; i < 3; ++i) out[k++] = x[kForceSensor + i];
}

namespace {

ParameterSchema WmmSchema() {
  const WmmGeometry g;
  return ParameterSchema{
      Positive(Real("platform_mass", g.platform_mass, "kg", "m_p, platform body (paper 003 Table I)")),
      Positive(Real("wheel_mass", g.wheel_mass, "kg", "m_w, each wheel (Table I)")),
      Positive(Real("link1_mass", g.link1_mass, "kg", "m_1, link 1, the vertical column of joint 1 (Table I)")),
      Positive(Real("link2_mass", g.link2_mass, "kg", "m_2, link 2, turned by joint 2 about a horizontal axis (Table I)")),
      Positive(Real("link1_length", g.link1_length, "m", "l_1, joint 1 base to joint 2 (Table I: 110 mm)")),
      Positive(Real("link2_length", g.link2_length, "m", "l_2, joint 2 to the end effector (not in the paper: taken = l_1)")),
      Positive(Real("arm_offset", g.arm_offset, "m", "d, axle midpoint to the arm base, forward (Table I: 145 mm)")),
      Positive(Real("half_track", g.half_track, "m", "b, half the wheel distance (Table I: 2l = 400 mm)")),
      Positive(Real("wheel_radius", g.wheel_radius, "m", "r (Table I: 75 mm)")),
      AtLeast(Real("base_height", g.base_height, "m", "h_0, arm base above the ground (assumed)"), 0.0),
      Positive(Real("platform_inertia", g.platform_inertia, "kg m^2", "I_p about the vertical (assumed: 0.4 x 0.3 m box of 5 kg)")),
      Positive(Real("wheel_spin_inertia", g.wheel_spin_inertia, "kg m^2", "I_w about the wheel axle (assumed: disc, m r^2 / 2)")),
      AtLeast(Real("wheel_diameter_inertia", g.wheel_diameter_inertia, "kg m^2", "I_m about a wheel diameter (assumed: m r^2 / 4)"), 0.0),
      Positive(Real("link1_inertia", g.link1_inertia, "kg m^2", "I_1 of link 1 about its axis (assumed: 2 cm radius cylinder)")),
      Positive(Real("link2_inertia", g.link2_inertia, "kg m^2", "I_2 of link 2 about its COM across the rod (assumed: m l^2 / 12)")),
      AtLeast(Real("link2_axial_inertia", g.link2_axial_inertia, "kg m^2", "link 2 about its own axis (assumed)"), 0.0),
      AtLeast(RealArray("actuator_inertia", {0.01, 0.01, 0.01, 0.01}, 4, "kg m^2",
                        "reflected rotor inertia J n^2 of the actuators of theta_R, theta_L, theta_1, theta_2 (assumed: "
                        "1e-6 kg m^2 rotors behind 100:1 gears)"),
              0.0),
      AtLeast(Real("gravity", g.gravity, "m/s^2", "g; 0 switches gravity off"), 0.0),
      AtLeast(RealArray("viscous_friction", {0.0, 0.0, 0.0, 0.0}, 4, "N m s/rad", "viscous friction on theta_R, theta_L, theta_1, theta_2"), 0.0),
      AtLeast(RealArray("max_torque", {0.0, 0.0, 0.0, 0.0}, 4, "N m", "saturation of |tau| per input; 0 = none"), 0.0),
      Real("wall_x", 2.0, "m", "x_w, the wall plane x = x_w (paper 003 eq. 20: x >= 2)"),
      AtLeast(Real("wall_mass", 0.1, "kg", "M_m, wall mass riding with the end effector in contact (not in the paper)"), 0.0),
      AtLeast(Real("wall_damping", 20.0, "N s/m", "B_m, wall damping (not in the paper)"), 0.0),
      AtLeast(Real("wall_stiffness", 500.0, "N/m", "K_m, wall stiffness (not in the paper)"), 0.0),
      Positive(Real("sensor_time_constant", 0.002, "s", "T_s, lag of the accelerometer and the force sensor")),
      AtLeast(Real("encoder_noise_std", 0.0, "rad", "noise on the measured wheel and joint angles"), 0.0),
      AtLeast(Real("rate_noise_std", 0.0, "rad/s", "noise on the measured wheel and joint rates"), 0.0),
      AtLeast(Real("acceleration_noise_std", 0.0, "m/s^2", "noise on the end-effector accelerometer"), 0.0),
      AtLeast(Real("force_noise_std", 0.0, "N", "noise on the end-effector force sensor"), 0.0),
      RealArray("initial_pose", {0.0, 0.0, 0.0}, 3, "m, m, rad", "start pose [x, y, phi] of the axle midpoint"),
      RealArray("initial_q", {0.0, 0.0, 0.0, 0.0}, 4, "rad",
                "start [theta_R, theta_L, theta_1, theta_2] (paper 003: q0 = [0, 0, 16, 0], read as 16 degrees)"),
      RealArray("initial_rates", {0.0, 0.0, 0.0, 0.0}, 4, "rad/s", "start rates of the wheels and joints"),
  };
}

}  // namespace

WmmGeometry ReadWmmGeometry(const nlohmann::json& p) {
  WmmGeometry g;
  g.platform_mass = p.at("platform_mass").get<double>();
  g.wheel_mass = p.at("wheel_mass").get<double>();
  g.link1_mass = p.at("link1_mass").get<double>();
  g.link2_mass = p.at("link2_mass").get<double>();
  g.link1_length = p.at("link1_length").get<double>();
  g.link2_length = p.at("link2_length").get<double>();
  g.arm_offset = p.at("arm_offset").get<double>();
  g.half_track = p.at("half_track").get<double>();
  g.wheel_radius = p.at("wheel_radius").get<double>();
  g.base_height = p.at("base_height").get<double>();
  g.platform_inertia = p.at("platform_inertia").get<double>();
  g.wheel_spin_inertia = p.at("wheel_spin_inertia").get<double>();
  g.wheel_diameter_inertia = p.at("wheel_diameter_inertia").get<double>();
  g.link1_inertia = p.at("link1_inertia").get<double>();
  g.link2_inertia = p.at("link2_inertia").get<double>();
  g.link2_axial_inertia = p.at("link2_axial_inertia").get<double>();
  g.gravity = p.at("gravity").get<double>();
  const auto actuator = ReadRealArray(p.at("actuator_inertia"));
  for (int i = 0; i < 4; ++i) g.actuator_inertia[i] = actuator[static_cast<std::size_t>(i)];
  return g;
}

PlantCatalog::Entry WmmPlantEntry() {
  PlantCatalog::Entry entry;
  entry.name = "wmm";
  entry.description =
      "P4: wheeled mobile manipulator (paper 003): differential-drive platform with a 2-link arm (joint 1 about "
      "the vertical, joint 2 about a horizontal axis), free coordinates q = [theta_R, theta_L, theta_1, theta_2], "
      "M~ q'' + C~ q' + G~ = tau + J_e^T F after eliminating the nonholonomic constraint (M~ = S^T M S from the "
      "bodies' Jacobians, C~ from M's Christoffel symbols). Contact environment (eq. 20): a one-sided "
      "mass-damper-spring wall at x = wall_x; elsewhere the scenario's end-effector force disturbances (target "
      "force). Sensors: encoders, rates, an end-effector accelerometer and force sensor with noise. Table I "
      "parameters by default; l_2, h_0 and the inertias are our assumptions.";
  entry.schema = WmmSchema();
  entry.make = [](const nlohmann::json& p) -> std::unique_ptr<Plant> {
    WmmParams params;
    params.geometry = ReadWmmGeometry(p);
    auto read4 = [&](const char* name) {
      const auto v = ReadRealArray(p.at(name));
      return Vector4(v[0], v[1], v[2], v[3]);
    };
    params.viscous_friction = read4("viscous_friction");
    params.max_torque = read4("max_torque");
    params.initial_q = read4("initial_q");
    params.initial_rates = read4("initial_rates");
    const auto pose = ReadRealArray(p.at("initial_pose"));
    params.initial_pose = Eigen::Vector3d(pose[0], pose[1], pose[2]);
    params.wall_x = p.at("wall_x").get<double>();
    params.wall_mass = p.at("wall_mass").get<double>();
    params.wall_damping = p.at("wall_damping").get<double>();
    params.wall_stiffness = p.at("wall_stiffness").get<double>();
    params.sensor_time_constant = p.at("sensor_time_constant").get<double>();
    params.encoder_noise_std = p.at("encoder_noise_std").get<double>();
    params.rate_noise_std = p.at("rate_noise_std").get<double>();
    params.acceleration_noise_std = p.at("acceleration_noise_std").get<double>();
    params.force_noise_std = p.at("force_noise_std").get<double>();
    return std::make_unique<WmmPlant>(std::move(params), p);
  };
  return entry;
}

}  // namespace wmrlab

#include "sim/involute_helix_reference.h"

#include <cmath>
#include <memory>

#include "sim/catalog.h"
#include "sim/parameters.h"
#include "sim/references.h"
#include "sim/wmm_plant.h"

namespace wmrlab {

ReferencePoint InvoluteHelixReference::At(double t) const {
  // Time warp s(t) and its derivatives.
  double s = t, s1 = 1.0, s2 = 0.0, s3 = 0.0;
  if (p_.ramp_time > 0) {
    const double decay = std::exp(-t / p_.ramp_time);
    s = t - p_.ramp_time * (1.0 - decay);
    s1 = 1.0 - decay;
    s2 = decay / p_.ramp_time;
    s3 = -decay / (p_.ramp_time * p_.ramp_time);
  }
  const double u = p_.start_angle + p_.rate * s;
  const double u1 = p_.rate * s1, u2 = p_.rate * s2, u3 = p_.rate * s3;
  const double c = std::cos(u), sn = std::sin(u);
  auto involute = [](double angle) {
    return Eigen::Vector2d(std::cos(angle) + angle * std::sin(angle), std::sin(angle) - angle * std::cos(angle));
  };
  const Eigen::Vector2d f = involute(u) - involute(p_.start_angle);
  const Eigen::Vector2d f1 = u * Eigen::Vector2d(c, sn);
  const Eigen::Vector2d f2 = Eigen::Vector2d(c, sn) + u * Eigen::Vector2d(-sn, c);
  const Eigen::Vector2d f3 = 2.0 * Eigen::Vector2d(-sn, c) - u * Eigen::Vector2d(c, sn);
  const double turn = p_.start_heading - p_.start_angle;
  Eigen::Matrix2d rotation;
  rotation << std::cos(turn), -std::sin(turn), std::sin(turn), std::cos(turn);
  const Eigen::Matrix2d scaled = p_.base_radius * rotation;
  const Eigen::Vector2d position = p_.start.head<2>() + scaled * f;
  const Eigen::Vector2d velocity = scaled * (f1 * u1);
  const Eigen::Vector2d acceleration = scaled * (f2 * u1 * u1 + f1 * u2);
  const Eigen::Vector2d jerk = scaled * (f3 * u1 * u1 * u1 + 3.0 * f2 * u1 * u2 + f1 * u3);
  ReferencePoint point = PlanarReferencePoint(t, position, velocity, acceleration, jerk, turn + u);
  point.extra.resize(kReferenceEeSize);
  point.extra << position.x(), position.y(), p_.start.z() + p_.rise_rate * s, velocity.x(), velocity.y(),
      p_.rise_rate * s1, acceleration.x(), acceleration.y(), p_.rise_rate * s2;
  return point;
}

ReferenceCatalog::Entry InvoluteHelixReferenceEntry() {
  const InvoluteHelixParams d;
  ReferenceCatalog::Entry entry;
  entry.name = "involute-helix";
  entry.description =
      "An involute of a circle rising along z (paper 003 Fig. 3), for an end effector: p_h = p_0 + a R(psi_0 - u_0) "
      "(f(u) - f(u_0)), f(u) = [cos u + u sin u, sin u - u cos u], z = z_0 + rise_rate s, u = u_0 + rate s, with "
      "s(t) = t - ramp (1 - exp(-t/ramp)) so it starts from rest. Reports the 3-D end-effector position, velocity "
      "and acceleration (reference extra) and the planar path's pose and feedforward.";
  entry.schema = ParameterSchema{
      RealArray("start", {d.start.x(), d.start.y(), d.start.z()}, 3, "m", "start point [x_0, y_0, z_0] of the end effector"),
      Real("start_heading", d.start_heading, "rad", "psi_0, tangent heading of the path at the start"),
      Positive(Real("base_radius", d.base_radius, "m", "a, radius of the circle the path is the involute of")),
      Positive(Real("start_angle", d.start_angle, "rad", "u_0 > 0, involute parameter at the start (sets the start curvature 1/(a u_0))")),
      Real("rate", d.rate, "rad/s", "omega, rate of the involute parameter (> 0: counter-clockwise)"),
      Real("rise_rate", d.rise_rate, "m/s", "dz/dt along the helix axis"),
      AtLeast(Real("ramp_time", d.ramp_time, "s", "tau of the start from rest; 0 = full speed at t = 0"), 0.0),
  };
  entry.make = [](const nlohmann::json& p) -> std::unique_ptr<Reference> {
    InvoluteHelixParams params;
    const auto start = ReadRealArray(p.at("start"));
    params.start = Eigen::Vector3d(start[0], start[1], start[2]);
    params.start_heading = p.at("start_heading").get<double>();
    params.base_radius = p.at("base_radius").get<double>();
    params.start_angle = p.at("start_angle").get<double>();
    params.rate = p.at("rate").get<double>();
    params.rise_rate = p.at("rise_rate").get<double>();
    params.ramp_time = p.at("ramp_time").get<double>();
    return std::make_unique<InvoluteHelixReference>(params);
  };
  return entry;
}

}  // namespace wmrlab

#include "sim/unicycle_plant.h"

#include <algorithm>
#include <cmath>

#include "sim/catalog.h"

namespace wmrlab {

UnicyclePlant::UnicyclePlant(UnicycleParams params, nlohmann::json resolved_params)
    : DeclaredPlant("unicycle",
                    {{{"x", "m"}, {"y", "m"}, {"theta", "rad"}}, {{"u0", "m/s"}, {"u1", "rad/s"}}},
                    std::move(resolved_params)),
      params_(std::move(params)) {}

Eigen::VectorXd UnicyclePlant::InitialState() const { return params_.initial_pose; }

void UnicyclePlant::Derivative(double, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                               const PlantDisturbance& disturbance, Eigen::VectorXd& dx) const {
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  const double lateral = disturbance.slip[2];
  dx[0] = u[0] * c - lateral * s + disturbance.pose_rate[0];
  dx[1] = u[0] * s + lateral * c + disturbance.pose_rate[1];
  dx[2] = u[1] + disturbance.pose_rate[2];
}

void UnicyclePlant::SaturateInput(Eigen::VectorXd& u) const {
  if (params_.max_speed > 0) u[0] = std::clamp(u[0], -params_.max_speed, params_.max_speed);
  if (params_.max_turn_rate > 0) u[1] = std::clamp(u[1], -params_.max_turn_rate, params_.max_turn_rate);
}

void UnicyclePlant::Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
                            Observation& out) const {
  out.t = t;
  out.pose = x.head<3>();
  if (noise.active()) {
    out.pose[0] += noise.position_std * noise.stream.Gaussian(3 * index);
    out.pose[1] += noise.position_std * noise.stream.Gaussian(3 * index + 1);
    out.pose[2] += noise.heading_std * noise.stream.Gaussian(3 * index + 2);
  }
  out.velocity.resize(0);
}

PlantCatalog::Entry UnicyclePlantEntry() {
  PlantCatalog::Entry entry;
  entry.name = "unicycle";
  entry.description =
      "P1: kinematic unicycle x' = v cos(theta), y' = v sin(theta), theta' = omega; input [v, omega]. "
      "Used by every paper for the outer (kinematic) loop; paper 000 Algorithm 1 runs on it.";
  entry.schema = ParameterSchema{
      RealArray("initial_pose", {0.0, 0.0, 0.0}, 3, "m, m, rad", "start pose [x, y, theta]"),
      AtLeast(Real("max_speed", 0.0, "m/s", "saturation of |v|; 0 = none"), 0.0),
      AtLeast(Real("max_turn_rate", 0.0, "rad/s", "saturation of |omega|; 0 = none"), 0.0),
  };
  entry.make = [](const nlohmann::json& p) -> std::unique_ptr<Plant> {
    UnicycleParams params;
    const auto pose = ReadRealArray(p.at("initial_pose"));
    params.initial_pose = {pose[0], pose[1], pose[2]};
    params.max_speed = p.at("max_speed").get<double>();
    params.max_turn_rate = p.at("max_turn_rate").get<double>();
    return std::make_unique<UnicyclePlant>(params, p);
  };
  return entry;
}

}  // namespace wmrlab

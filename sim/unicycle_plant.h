#pragma once
// P1 `unicycle`: the kinematic model shared by all five papers.
//   ẋ = v cos θ − η̇ sin θ + d_x,   ẏ = v sin θ + η̇ cos θ + d_y,   θ̇ = ω + d_θ
// State [x, y, θ] (m, m, rad); input [v, ω] (m/s, rad/s), saturated per channel when limits are
// set. d is PlantDisturbance::pose_rate (paper 000 bounds it by 0.0017 per axis); η̇ the lateral
// slip PlantDisturbance::slip[2]. The sensors report the pose only (with SensorNoise).

#include <string>
#include <vector>

#include "sim/catalog.h"
#include "sim/plant.h"

namespace wmrlab {

struct UnicycleParams {
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();
  double max_speed = 0.0;      // m/s, 0 = unlimited
  double max_turn_rate = 0.0;  // rad/s, 0 = unlimited
};

class UnicyclePlant final : public DeclaredPlant {
 public:
  UnicyclePlant(UnicycleParams params, nlohmann::json resolved_params);
  PlantPorts ports() const override { return {kBodyVelocities, {kPoseSignal}}; }
  Eigen::VectorXd InitialState() const override;
  void Derivative(double t, const Eigen::VectorXd& x, const Eigen::VectorXd& u, const PlantDisturbance& disturbance,
                  Eigen::VectorXd& dx) const override;
  void SaturateInput(Eigen::VectorXd& u) const override;
  void Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
               Observation& out) const override;
  const UnicycleParams& params() const { return params_; }

 private:
  UnicycleParams params_;
};

// P1 `unicycle` in the plant catalog (sim/plant_catalog.cc).
PlantCatalog::Entry UnicyclePlantEntry();

}  // namespace wmrlab

#include "sim/pose_velocity_plant.h"

#include <cmath>
#include <utility>

namespace wmrlab {

PoseVelocityPlant::PoseVelocityPlant(std::string type, const Channels& channels, nlohmann::json resolved_params,
                                     const char* command, bool measure_velocity)
    : DeclaredPlant(std::move(type), channels, std::move(resolved_params)),
      command_(command),
      measure_velocity_(measure_velocity) {}

PlantPorts PoseVelocityPlant::ports() const {
  PlantPorts ports{command_, {kPoseSignal}};
  if (measure_velocity_) ports.measured.push_back(kVelocitySignal);
  return ports;
}

void PoseVelocityPlant::Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
                                Observation& out) const {
  ObservePoseAndVelocity(t, x, measure_velocity_, noise, index, out);
}

bool PoseVelocityPlant::WithinBounds(const Eigen::VectorXd& x) const {
  return StateFiniteAndBounded(x, 1e4) && std::fabs(x[3]) < 1e3 && std::fabs(x[4]) < 1e4;
}

}  // namespace wmrlab

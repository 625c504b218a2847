#pragma once
// The part that the dynamic robots whose state starts [x, y, θ, v, ω] (diffdrive, velcmd) have
// alike: their ports (a command, the pose, and [v, ω] when they measure velocity), their
// observation (ObservePoseAndVelocity) and their bound check. Each plant keeps its own dynamics.

#include <cstdint>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/plant.h"

namespace wmrlab {

class PoseVelocityPlant : public DeclaredPlant {
 public:
  PlantPorts ports() const final;  // the command; pose (and velocity)
  void Observe(double t, const Eigen::VectorXd& x, const SensorNoise& noise, std::uint64_t index,
               Observation& out) const final;
  // Beyond 1 km/s or 10⁴ rad/s the models mean nothing: call it diverged.
  bool WithinBounds(const Eigen::VectorXd& x) const final;

 protected:
  // `command` is one of the command kinds of sim/plant.h.
  PoseVelocityPlant(std::string type, const Channels& channels, nlohmann::json resolved_params, const char* command,
                    bool measure_velocity);

 private:
  const char* command_;
  bool measure_velocity_;
};

}  // namespace wmrlab

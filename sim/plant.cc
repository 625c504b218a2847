#include "sim/plant.h"

#include <cmath>
#include <utility>

namespace wmrlab {

bool StateFiniteAndBounded(const Eigen::VectorXd& x, double position_bound) {
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i])) return false;
  return x.size() < 2 || (std::fabs(x[0]) < position_bound && std::fabs(x[1]) < position_bound);
}

void ObservePoseAndVelocity(double t, const Eigen::VectorXd& x, bool measure_velocity, const SensorNoise& noise,
                            std::uint64_t index, Observation& out) {
  out.t = t;
  out.pose = x.head<3>();
  if (measure_velocity) {
    out.velocity.resize(2);
    out.velocity << x[3], x[4];
  } else {
    out.velocity.resize(0);
  }
  if (noise.active()) {
    out.pose[0] += noise.position_std * noise.stream.Gaussian(5 * index);
    out.pose[1] += noise.position_std * noise.stream.Gaussian(5 * index + 1);
    out.pose[2] += noise.heading_std * noise.stream.Gaussian(5 * index + 2);
    if (measure_velocity) {
      out.velocity[0] += noise.velocity_std * noise.stream.Gaussian(5 * index + 3);
      out.velocity[1] += noise.velocity_std * noise.stream.Gaussian(5 * index + 4);
    }
  }
}

namespace {
void Split(const std::vector<ChannelSpec>& channels, std::vector<std::string>& names, std::vector<std::string>& units) {
  for (const auto& channel : channels) {
    names.push_back(channel.name);
    units.push_back(channel.unit);
  }
}
}  // namespace

DeclaredPlant::DeclaredPlant(std::string type, const Channels& channels, nlohmann::json resolved_params)
    : type_(std::move(type)), resolved_params_(std::move(resolved_params)) {
  Split(channels.state, names_.state, units_.state);
  Split(channels.input, names_.input, units_.input);
  Split(channels.tracking_error, names_.tracking_error, units_.tracking_error);
  Split(channels.tracking_reference, names_.tracking_reference, units_.tracking_reference);
  Split(channels.output, names_.output, units_.output);
}

const std::vector<std::string>& Plant::tracking_error_names() const {
  static const std::vector<std::string> none;
  return none;
}

const std::vector<std::string>& Plant::tracking_reference_names() const {
  static const std::vector<std::string> none;
  return none;
}

bool Plant::WithinBounds(const Eigen::VectorXd& x) const { return StateFiniteAndBounded(x, 1e4); }

}  // namespace wmrlab

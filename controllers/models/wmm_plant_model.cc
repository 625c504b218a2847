#include "controllers/models/wmm_plant_model.h"

#include "sim/parameters.h"
#include "sim/wmm_plant.h"

namespace wmrlab {

std::optional<WmmGeometry> WmmGeometryOf(const Plant& plant) {
  if (plant.type() != "wmm") return std::nullopt;
  return ReadWmmGeometry(plant.parameters());
}

WmmGeometry RequireWmm(const ControllerContext& context, const std::string& controller) {
  const auto geometry = WmmGeometryOf(context.plant);
  if (!geometry) {
    const nlohmann::json type = context.plant.type();
    throw ValidationError("/plant/type", "must be wmm for controller " + controller + " (paper 003's manipulator)", &type);
  }
  return *geometry;
}

bool ReadJointState(const Observation& observation, Vector4& q, Vector4& rate) {
  if (observation.extra.size() < kObservationSize) return false;
  q = observation.extra.segment<4>(kObservationQ);
  rate = observation.extra.segment<4>(kObservationRates);
  return true;
}

const std::vector<std::string>& WmmReferenceDiagnosticNames() {
  static const std::vector<std::string> names = {
      "theta_r_ref", "theta_l_ref", "theta_1_ref", "theta_2_ref", "platform_x_ref", "platform_y_ref",
      "platform_theta_ref", "theta_r_error", "theta_l_error", "theta_1_error", "theta_2_error"};
  return names;
}

Eigen::Index WriteReferenceDiagnostics(const JointReference& reference, const Vector4& q, Eigen::VectorXd& out) {
  Eigen::Index k = 0;
  for (int i = 0; i < 4; ++i) out[k++] = reference.q[i];
  for (int i = 0; i < 3; ++i) out[k++] = reference.platform_pose[i];
  for (int i = 0; i < 4; ++i) out[k++] = reference.q[i] - q[i];
  return k;
}

}  // namespace wmrlab

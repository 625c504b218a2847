#include "controllers/models/wmm_plant_model.h"

#include <stdexcept>

#include "sim/parameters.h"
#include "sim/wmm_plant.h"

namespace wmrlab {

WmmGeometry WmmGeometryOf(const Plant& plant) {
  if (plant.type() != "wmm")
    throw std::invalid_argument("WmmGeometryOf: the plant is " + plant.type() +
                                " (the controller's ControllerNeeds should have excluded it)");
  return ReadWmmGeometry(plant.parameters());
}

bool ReadJointState(const Observation& observation, Vector4& q, Vector4& rate) {
  if (observation.extra.size() < kObservationSize) return false;
  q = observation.extra.segment<4>(kObservationQ);
  rate = observation.extra.segment<4>(kObservationRates);
  return true;
}

void ResetJointReference(const Observation& first, WmmJointReference& reference) {
  Vector4 q = Vector4::Zero(), rate = Vector4::Zero();
  ReadJointState(first, q, rate);
  reference.Reset(first.pose.z(), q[0], q[1]);
}

const JointReference* StartWmmTick(const char* controller, const ControllerInput& in, WmmJointReference& reference,
                                   Vector4& q, Vector4& rate, ControllerOutput& out) {
  if (!ReadJointState(in.observation, q, rate)) {
    out.failed = true;
    out.failure_message = std::string(controller) + ": the observation carries no joint state (plant wmm required)";
    return nullptr;
  }
  const JointReference& r = reference.Update(in.reference);
  if (!r.valid) {
    out.failed = true;
    out.failure_message = std::string(controller) + ": the reference has no end-effector target (use involute-helix)";
    return nullptr;
  }
  return &r;
}

const std::vector<ChannelSpec>& WmmReferenceDiagnostics() {
  static const std::vector<ChannelSpec> channels = {
      {"theta_r_ref", "rad", "right wheel angle of the joint reference q_r"},
      {"theta_l_ref", "rad", "left wheel angle of the joint reference q_r"},
      {"theta_1_ref", "rad", "arm joint 1 angle of the joint reference q_r"},
      {"theta_2_ref", "rad", "arm joint 2 angle of the joint reference q_r"},
      {"platform_x_ref", "m", "platform reference position x"},
      {"platform_y_ref", "m", "platform reference position y"},
      {"platform_theta_ref", "rad", "platform reference heading"},
      {"theta_r_error", "rad", "q_r − q, right wheel"},
      {"theta_l_error", "rad", "q_r − q, left wheel"},
      {"theta_1_error", "rad", "q_r − q, arm joint 1"},
      {"theta_2_error", "rad", "q_r − q, arm joint 2"}};
  return channels;
}

Eigen::Index WriteReferenceDiagnostics(const JointReference& reference, const Vector4& q, Eigen::VectorXd& out) {
  Eigen::Index k = 0;
  for (int i = 0; i < 4; ++i) out[k++] = reference.q[i];
  for (int i = 0; i < 3; ++i) out[k++] = reference.platform_pose[i];
  for (int i = 0; i < 4; ++i) out[k++] = reference.q[i] - q[i];
  return k;
}

}  // namespace wmrlab

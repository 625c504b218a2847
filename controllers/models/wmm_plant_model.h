#pragma once
// What paper 003's controllers (pid, smc, dcic) share: the wmm's model read from the plant's
// resolved parameters (like controllers/models/plant_models.h for diffdrive), the joint state read from
// an observation, and the reference diagnostics they all record.

#include <algorithm>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "controllers/controller_catalog.h"
#include "controllers/models/wmm_joint_reference.h"
#include "sim/plant.h"
#include "sim/wmm_model.h"

namespace wmrlab {

// The geometry of a plant of type "wmm", read from its parameters. The wmm controllers declare
// the plant type (ControllerNeeds), so the catalog has checked it; another plant is a
// programming error (std::invalid_argument).
WmmGeometry WmmGeometryOf(const Plant& plant);

// q and q̇ from Observation::extra (sim/wmm_plant.h); false when the observation has none.
bool ReadJointState(const Observation& observation, Vector4& q, Vector4& rate);

// What every wmm controller does at Reset: restart the joint reference from the first
// observation's heading and wheel angles.
void ResetJointReference(const Observation& first, WmmJointReference& reference);

// What every wmm controller does first in Compute: read q, q̇ and this tick's joint reference.
// Null, with out.failed and a message naming `controller`, when the observation has no joint
// state or the reference no end-effector target.
const JointReference* StartWmmTick(const char* controller, const ControllerInput& in, WmmJointReference& reference,
                                   Vector4& q, Vector4& rate, ControllerOutput& out);

// Diagnostics every wmm controller records first: the joint reference, the platform reference
// pose and the joint errors q_r − q (with their units: wheel and arm angles in rad, the
// platform position in m).
const std::vector<ChannelSpec>& WmmReferenceDiagnostics();
// Writes them at out[0..]; returns the next index.
Eigen::Index WriteReferenceDiagnostics(const JointReference& reference, const Vector4& q, Eigen::VectorXd& out);

// Elementwise sign(s) (boundary_layer = 0) or saturation sat(s/φ) (φ > 0).
inline Vector4 SwitchingFunction(const Vector4& s, double boundary_layer) {
  Vector4 out;
  for (int i = 0; i < 4; ++i) {
    if (boundary_layer > 0) {
      out[i] = std::clamp(s[i] / boundary_layer, -1.0, 1.0);
    } else {
      out[i] = s[i] > 0 ? 1.0 : (s[i] < 0 ? -1.0 : 0.0);
    }
  }
  return out;
}

}  // namespace wmrlab

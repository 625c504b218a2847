#include "controllers/models/plant_models.h"

#include <string>

#include "sim/parameters.h"

namespace wmrlab {

std::optional<DiffDriveModel> DiffDriveModelOf(const Plant& plant) {
  if (plant.type() != "diffdrive") return std::nullopt;
  return ReadDiffDriveModel(plant.parameters());
}

VelocityParameters VelocityParametersOf(const DiffDriveModel& model) {
  const Eigen::Vector2d inertia = model.Inertia();
  const double mass = inertia[0], rotational = inertia[1];
  const double r = model.r, b = model.b;
  const double input_gain = model.motors ? model.MotorGain() : 1.0;
  const double back_emf = model.motors ? model.BackEmfGain() : 0.0;
  VelocityParameters p;
  p[0] = input_gain / (r * mass);
  p[1] = input_gain * b / (r * rotational);
  p[2] = model.m_c * model.d / mass;
  p[3] = (2.0 * back_emf / (r * r) + model.viscous_friction[0]) / mass;
  p[4] = model.m_c * model.d / rotational;
  p[5] = (2.0 * back_emf * b * b / (r * r) + model.viscous_friction[1]) / rotational;
  return p;
}

std::optional<VelocityLevelModel> VelocityLevelModelOf(const Plant& plant) {
  VelocityLevelModel model;
  if (plant.type() == "velcmd") {
    const nlohmann::json& p = plant.parameters();
    int i = 0;
    for (const char* name : {"theta1", "theta2", "p1", "p2", "p3", "p4"}) model.parameters[i++] = p.at(name).get<double>();
    return model;
  }
  if (const auto diffdrive = DiffDriveModelOf(plant)) {
    model.mixing << 1.0, 1.0, 1.0, -1.0;
    model.parameters = VelocityParametersOf(*diffdrive);
    return model;
  }
  return std::nullopt;
}

}  // namespace wmrlab

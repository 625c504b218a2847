#include "controllers/models/plant_models.h"

#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include "sim/parameters.h"

namespace wmrlab {

namespace {

void RequireType(const Plant& plant, std::initializer_list<std::string_view> types, const char* reader) {
  for (std::string_view type : types)
    if (plant.type() == type) return;
  throw std::invalid_argument(std::string(reader) + ": the plant is " + plant.type() +
                              " (the controller's ControllerNeeds should have excluded it)");
}

}  // namespace

DiffDriveModel DiffDriveModelOf(const Plant& plant) {
  RequireType(plant, {"diffdrive"}, "DiffDriveModelOf");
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

VelocityLevelModel VelocityLevelModelOf(const Plant& plant) {
  RequireType(plant, {"velcmd", "diffdrive"}, "VelocityLevelModelOf");
  VelocityLevelModel model;
  if (plant.type() == "velcmd") {
    const nlohmann::json& p = plant.parameters();
    int i = 0;
    for (const char* name : {"theta1", "theta2", "p1", "p2", "p3", "p4"}) model.parameters[i++] = p.at(name).get<double>();
    return model;
  }
  model.mixing << 1.0, 1.0, 1.0, -1.0;
  model.parameters = VelocityParametersOf(DiffDriveModelOf(plant));
  return model;
}

std::vector<FormationLink> FormationLinksOf(const Plant& plant) {
  RequireType(plant, {"group"}, "FormationLinksOf");
  return ReadFormationLinks(plant.parameters());
}

}  // namespace wmrlab

#pragma once
// The built-in reference families behind the catalog entries of sim/references.cc, one factory
// per type, each taking its resolved parameters (the schema's names, every default filled in):
//   closed-form curves (sim/curve_references.cc): unicycle, line, circle, sine, figure-eight
//   paths of lines and arcs (sim/path_references.cc): rectangle, waypoints
// sim/references.h states what every reference reports.

#include <memory>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/reference.h"

namespace wmrlab {

std::unique_ptr<Reference> MakeUnicycleReference(const nlohmann::json& params);
std::unique_ptr<Reference> MakeLineReference(const nlohmann::json& params);
std::unique_ptr<Reference> MakeCircleReference(const nlohmann::json& params);
std::unique_ptr<Reference> MakeSineReference(const nlohmann::json& params);
std::unique_ptr<Reference> MakeFigureEightReference(const nlohmann::json& params);
std::unique_ptr<Reference> MakeRectangleReference(const nlohmann::json& params);
std::unique_ptr<Reference> MakeWaypointsReference(const nlohmann::json& params);

// A resolved [x, y] (m) or [x, y, θ] (m, m, rad) parameter.
Eigen::Vector2d ReadPoint(const nlohmann::json& value);
Eigen::Vector3d ReadPose(const nlohmann::json& value);

}  // namespace wmrlab

#pragma once
// From a scenario's JSON to a ready Simulation, with every check a user can get wrong.
//
// ParseScenario runs sim/scenario.h's validation with the controller registry as the resolver,
// then, when the components themselves are valid, builds the plant and controller once to check
// what only built objects know: that the controller can be made for this plant (a model-based
// law on a kinematic plant is refused with the controller's own message), that its control
// period is not shorter than dt, and that every record.channels name is a channel of the
// simulation's layout. All problems come back together as one ValidationError.
//
// BuildSimulation makes the Simulation a Scenario describes (seeding every noise stream from
// scenario.seed), re-checking the scenario first, so a Scenario assembled in code gets the same
// messages as one parsed from JSON.

#include <memory>

#include <nlohmann/json.hpp>

#include "controllers/controller_catalog.h"
#include "sim/catalog.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace wmrlab {

// The registries a scenario is looked up in; BuiltInCatalogs() gives the production ones.
struct SimulationCatalogs {
  const PlantCatalog& plants;
  const ReferenceCatalog& references;
  const DisturbanceCatalog& disturbances;
  const ControllerCatalog& controllers;
};
SimulationCatalogs BuiltInCatalogs();

// The noise stream number of the sensor noise (disturbances use their list position 0..63).
inline constexpr std::uint64_t kSensorNoiseStream = std::uint64_t{1} << 32;

// Throws ValidationError listing every problem.
Scenario ParseScenario(const nlohmann::json& json);
Scenario ParseScenario(const nlohmann::json& json, const SimulationCatalogs& catalogs);

// Throws ValidationError when the scenario is not valid (see above).
std::unique_ptr<Simulation> BuildSimulation(const Scenario& scenario);
std::unique_ptr<Simulation> BuildSimulation(const Scenario& scenario, const SimulationCatalogs& catalogs);

}  // namespace wmrlab

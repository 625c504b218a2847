#pragma once
// From a scenario's JSON to a ready Simulation, with every check a user can get wrong, in one
// pass: PrepareRun.
//
// PrepareRun runs sim/scenario.h's validation with the controller registry as the resolver,
// then, when the components themselves are valid, builds the plant, reference, controller and
// disturbances once and assembles the Simulation from them (seeding every noise stream from
// scenario.seed). The built objects are checked for what only they know: that the controller
// can be made for this plant (a model-based law on a kinematic plant is refused with the
// controller's own message), that it commands the plant's inputs, that its control period is
// not shorter than dt, and that every record.channels name is a channel of the simulation's
// layout. All problems come back together as one ValidationError; without any, the Simulation
// built for the checks is the one that runs. Every run of the server and of `wmrlab run` is
// prepared here once (tests/server/live/prepare_once_test.cc counts it); a batch validates all
// its members at its start and keeps what it built for the first few, so only its later
// members are built a second time, when their turn comes.
//
// ParseScenario and BuildSimulation are PrepareRun keeping only one half: ParseScenario
// validates (a document that is not run, e.g. a promoted preset), BuildSimulation builds a
// Scenario assembled in code through its canonical JSON, so it gets the same messages as one
// parsed from JSON.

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

// A run ready to start: the validated Scenario (every default filled in), its canonical JSON
// (ToJson(scenario): what the store records and the manifest hashes) and the Simulation built
// from it. Run the simulation once.
struct PreparedRun {
  Scenario scenario;
  nlohmann::json canonical;
  std::unique_ptr<Simulation> simulation;
};

// Throws ValidationError listing every problem.
PreparedRun PrepareRun(const nlohmann::json& json);
PreparedRun PrepareRun(const nlohmann::json& json, const SimulationCatalogs& catalogs);

// PrepareRun(json).scenario. Throws ValidationError listing every problem.
Scenario ParseScenario(const nlohmann::json& json);
Scenario ParseScenario(const nlohmann::json& json, const SimulationCatalogs& catalogs);

// PrepareRun(ToJson(scenario)).simulation. Throws ValidationError when it is not valid.
std::unique_ptr<Simulation> BuildSimulation(const Scenario& scenario);
std::unique_ptr<Simulation> BuildSimulation(const Scenario& scenario, const SimulationCatalogs& catalogs);

}  // namespace wmrlab

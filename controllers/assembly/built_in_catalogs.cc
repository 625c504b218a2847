// The production registries, in a file of their own: code (and tests) that pass their own
// catalogs then link without pulling in every plant, reference and controller module.
#include "controllers/assembly/simulation_builder.h"

namespace wmrlab {

SimulationCatalogs BuiltInCatalogs() { return {Plants(), References(), Disturbances(), Controllers()}; }

PreparedRun PrepareRun(const nlohmann::json& input) { return PrepareRun(input, BuiltInCatalogs()); }

Scenario ParseScenario(const nlohmann::json& input) { return ParseScenario(input, BuiltInCatalogs()); }

std::unique_ptr<Simulation> BuildSimulation(const Scenario& scenario) {
  return BuildSimulation(scenario, BuiltInCatalogs());
}

}  // namespace wmrlab

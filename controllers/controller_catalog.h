#pragma once
// The built-in controllers by name, each with its parameter declaration and what it needs of
// the plant. A controller's .cc defines its entry (e.g. KanayamaEntry() in
// controllers/kanayama_controller.h) and controller_catalog.cc lists it: one line. See
// docs/adding-a-controller.md.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/controller.h"
#include "sim/factory_table.h"
#include "sim/plant.h"

namespace wmrlab {

// What a controller may know at construction: the plant it will drive (its type, and its
// nominal parameters as data, Plant::parameters(), for model-based laws; see
// controllers/models/plant_models.h) and the run's integration step and seed.
struct ControllerContext {
  const Plant& plant;
  double dt = 1e-3;
  std::uint64_t seed = 0;
};

// What a controller needs of the plant it drives, in the words of PlantPorts (sim/plant.h).
// An empty list asks nothing (open-loop plays whatever the plant takes; a cascade checks its
// parts itself).
struct ControllerNeeds {
  std::vector<std::string> plants;    // plant types it drives
  std::vector<std::string> commands;  // command kinds it can output, one of which the plant must take
  std::vector<std::string> measures;  // signals it reads from every Observation
  // {"plants", "commands", "measures"} for the catalog the dashboard reads.
  nlohmann::json ToJson() const;
};

using ControllerCatalog = FactoryTable<Controller, ControllerNeeds, const ControllerContext&>;

const ControllerCatalog& Controllers();

// The one check of a controller's needs against the plant it is built for; issues at `pointer`,
// one per unmet need, all in one form:
//   /controller/type: must fit the scenario's plant (kanayama drives plants unicycle, velcmd; the
//   plant is "wmm"), got "kanayama"
ValidationIssues CheckControllerFits(const ControllerCatalog::Entry& entry, const Plant& plant,
                                     const std::string& pointer = "/controller/type");

// Builds `entry` for context.plant after CheckControllerFits (throws ValidationError with its
// issues): the way every controller is built from the catalog (simulation builder, cascade parts,
// tests), so a constructor may rely on its declared needs.
std::unique_ptr<Controller> MakeController(const ControllerCatalog::Entry& entry, const nlohmann::json& params,
                                           const ControllerContext& context);

// The catalog entry of a controller class T: T::Schema(), T::Resolve when T has one, and
// T(params, context). Controllers with variants (fl, fuzzy) fill the Entry themselves.
template <typename T>
ControllerCatalog::Entry ControllerEntry(std::string name, ControllerNeeds needs, std::string description) {
  ControllerCatalog::Resolve resolve;
  if constexpr (requires { &T::Resolve; }) resolve = &T::Resolve;
  return {std::move(name), std::move(description), T::Schema(), ControllerCatalog::Constructor<T>(),
          std::move(resolve), std::move(needs)};
}

}  // namespace wmrlab

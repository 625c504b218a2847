// The one check of a controller's declared needs against the plant it is built for, and the
// one way a catalog entry is built (controllers/controller_catalog.h).
#include <algorithm>

#include "controllers/controller_catalog.h"

namespace wmrlab {

namespace {

bool Contains(const std::vector<std::string>& list, const std::string& word) {
  return std::find(list.begin(), list.end(), word) != list.end();
}

std::string Joined(const std::vector<std::string>& words) {
  std::string text;
  for (const auto& word : words) text += (text.empty() ? "" : ", ") + word;
  return text.empty() ? "nothing" : text;
}

}  // namespace

nlohmann::json ControllerNeeds::ToJson() const {
  return {{"plants", plants}, {"commands", commands}, {"measures", measures}};
}

ValidationIssues CheckControllerFits(const ControllerCatalog::Entry& entry, const Plant& plant,
                                     const std::string& pointer) {
  const ControllerNeeds& needs = entry.declares;
  const std::string type = plant.type();
  const PlantPorts ports = plant.ports();
  const nlohmann::json got = entry.name;
  ValidationIssues issues;
  auto unmet = [&](const std::string& need, const std::string& plant_has) {
    issues.Add(pointer, "must fit the scenario's plant (" + entry.name + " " + need + "; the plant " + plant_has + ")",
               &got);
  };
  if (!needs.plants.empty() && !Contains(needs.plants, type)) {
    unmet("drives plants " + Joined(needs.plants), "is \"" + type + "\"");
    return issues;  // the other needs are in words of plants it does not drive
  }
  if (!needs.commands.empty() && !Contains(needs.commands, ports.command))
    unmet("commands " + Joined(needs.commands),
          "\"" + type + "\" takes " + (ports.command.empty() ? "an undeclared command" : ports.command));
  std::vector<std::string> missing;
  for (const auto& signal : needs.measures)
    if (!Contains(ports.measured, signal)) missing.push_back(signal);
  if (!missing.empty()) unmet("reads " + Joined(missing), "\"" + type + "\" measures " + Joined(ports.measured));
  return issues;
}

std::unique_ptr<Controller> MakeController(const ControllerCatalog::Entry& entry, const nlohmann::json& params,
                                           const ControllerContext& context) {
  CheckControllerFits(entry, context.plant).ThrowIfAny();
  return entry.make(params, context);
}

}  // namespace wmrlab

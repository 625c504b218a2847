#include "controllers/assembly/simulation_builder.h"

#include <exception>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

namespace wmrlab {

namespace {

using nlohmann::json;

ScenarioCatalog SimSideCatalog(const SimulationCatalogs& catalogs) {
  const ControllerCatalog* controllers = &catalogs.controllers;
  return {catalogs.plants, catalogs.references, catalogs.disturbances,
          [controllers](const json& spec, const std::string& pointer, ValidationIssues& issues) {
            return controllers->ResolveSpec(spec, pointer, issues);
          }};
}

// True when some issue lies at one of `prefixes` or below it.
bool HasIssueUnder(const ValidationIssues& issues, std::initializer_list<std::string_view> prefixes) {
  for (const auto& issue : issues.issues()) {
    const std::string_view pointer = issue.pointer;
    for (std::string_view prefix : prefixes) {
      if (pointer == prefix || (pointer.size() > prefix.size() && pointer.substr(0, prefix.size()) == prefix &&
                                pointer[prefix.size()] == '/'))
        return true;
    }
  }
  return false;
}

// A factory may refuse its parameters with a ValidationError (a cross-field rule, a controller
// that needs a dynamic plant). Its pointers are relative to the component's params (or
// already absolute); re-root them under the component so the user sees where to look.
void RecordFactoryError(const ValidationError& error, const std::string& pointer, ValidationIssues& issues) {
  for (const auto& issue : error.issues()) {
    std::string where = issue.pointer;
    if (where.empty()) {
      where = pointer;
    } else if (where.rfind(pointer, 0) != 0) {
      where = pointer + "/params" + (where[0] == '/' ? "" : "/") + where;
    }
    issues.AddRendered(std::move(where), issue.rule, issue.got);
  }
}

template <typename Make>
auto MakeOrRecord(const std::string& pointer, Make&& make, ValidationIssues& issues) -> decltype(make()) {
  try {
    return make();
  } catch (const ValidationError& error) {
    RecordFactoryError(error, pointer, issues);
  } catch (const std::exception& error) {
    issues.Add(pointer, std::string("could not be built: ") + error.what());
  }
  return nullptr;
}

struct Components {
  std::unique_ptr<Plant> plant;
  std::unique_ptr<Reference> reference;
  std::unique_ptr<Controller> controller;
  std::vector<std::unique_ptr<Disturbance>> disturbances;
  bool complete() const {
    if (!plant || !reference || !controller) return false;
    for (const auto& d : disturbances)
      if (!d) return false;
    return true;
  }
};

// Makes every component of a scenario whose specs already resolved without issues.
Components MakeComponents(const Scenario& scenario, const SimulationCatalogs& catalogs, ValidationIssues& issues) {
  Components parts;
  const auto* plant_entry = catalogs.plants.Find(scenario.plant.type);
  const auto* reference_entry = catalogs.references.Find(scenario.reference.type);
  const auto* controller_entry = catalogs.controllers.Find(scenario.controller.type);
  if (!plant_entry) issues.Add("/plant/type", "must be one of: " + catalogs.plants.Names(), nullptr);
  if (!reference_entry) issues.Add("/reference/type", "must be one of: " + catalogs.references.Names(), nullptr);
  if (!controller_entry) issues.Add("/controller/type", "must be one of: " + catalogs.controllers.Names(), nullptr);
  if (plant_entry)
    parts.plant = MakeOrRecord("/plant", [&] { return plant_entry->make(scenario.plant.params); }, issues);
  if (reference_entry)
    parts.reference =
        MakeOrRecord("/reference", [&] { return reference_entry->make(scenario.reference.params); }, issues);
  if (controller_entry && parts.plant) {
    const ControllerContext context{*parts.plant, scenario.dt, scenario.seed};
    parts.controller = MakeOrRecord(
        "/controller", [&] { return MakeController(*controller_entry, scenario.controller.params, context); }, issues);
  }
  for (std::size_t i = 0; i < scenario.disturbances.size(); ++i) {
    const auto& spec = scenario.disturbances[i];
    const std::string pointer = "/disturbances/" + std::to_string(i);
    const auto* entry = catalogs.disturbances.Find(spec.type);
    if (!entry) {
      issues.Add(pointer + "/type", "must be one of: " + catalogs.disturbances.Names(), nullptr);
      parts.disturbances.emplace_back();
      continue;
    }
    parts.disturbances.push_back(MakeOrRecord(
        pointer, [&] { return entry->make(spec.params, scenario.seed, static_cast<int>(i)); }, issues));
  }
  return parts;
}

void CheckControllerPeriod(const Controller& controller, const Scenario& scenario, ValidationIssues& issues) {
  const double period = controller.period();
  // A period of 0 means "every integration step"; anything shorter than dt cannot be honoured
  // by a loop that only stops every dt.
  if (period == 0.0 || period >= scenario.dt * (1.0 - 1e-12)) return;
  const std::string pointer =
      scenario.controller.params.contains("period") ? "/controller/params/period" : "/controller";
  std::ostringstream rule;
  rule.precision(12);
  rule << "the control period must be >= dt (" << scenario.dt << " s) or 0 (every step)";
  std::ostringstream got;
  got.precision(12);
  got << period << " s";
  issues.AddRendered(pointer, rule.str(), got.str());
}

SensorNoise SensorNoiseOf(const Scenario& scenario) {
  SensorNoise noise;
  noise.position_std = scenario.sensor_noise.position_std;
  noise.heading_std = scenario.sensor_noise.heading_std;
  noise.velocity_std = scenario.sensor_noise.velocity_std;
  noise.stream = NoiseStream(scenario.seed, kSensorNoiseStream);
  return noise;
}

std::unique_ptr<Simulation> Assemble(Components parts, const Scenario& scenario, RunSettings settings,
                                     ValidationIssues& issues) {
  try {
    return std::make_unique<Simulation>(std::move(parts.plant), std::move(parts.reference),
                                        std::move(parts.controller), std::move(parts.disturbances),
                                        SensorNoiseOf(scenario), std::move(settings));
  } catch (const ValidationError& error) {
    for (const auto& issue : error.issues()) issues.AddRendered(issue.pointer, issue.rule, issue.got);
  } catch (const std::exception& error) {
    issues.Add("", std::string("the simulation could not be built: ") + error.what());
  }
  return nullptr;
}

// An external controller's diagnostics (external_<name>) are declared only when it connects
// (controllers/external/external_controller.h), so a requested one cannot be checked here.
bool DeclaredLater(const std::string& name, const Scenario& scenario) {
  return scenario.controller.type == "external" && name.rfind("external_", 0) == 0;
}

// Checks the requested record channels against the layout of `probe` (built with all channels).
void CheckRecordChannels(const Simulation& probe, const Scenario& scenario, ValidationIssues& issues) {
  const ChannelLayout& layout = probe.layout();
  std::string known;
  for (const auto& name : layout.names) known += (known.empty() ? "" : ", ") + name;
  for (std::size_t i = 0; i < scenario.record.channels.size(); ++i) {
    const std::string& name = scenario.record.channels[i];
    if (layout.IndexOf(name) >= 0 || DeclaredLater(name, scenario)) continue;
    const json value = name;
    issues.Add("/record/channels/" + std::to_string(i), "must be a channel of this simulation (" + known + ")", &value);
  }
}

// True when every requested record channel made it into the layout of `simulation` (which
// leaves out a name that is not a channel).
bool RecordsEveryRequestedChannel(const Simulation& simulation, const Scenario& scenario) {
  for (const std::string& name : scenario.record.channels)
    if (simulation.layout().IndexOf(name) < 0 && !DeclaredLater(name, scenario)) return false;
  return true;
}

// Builds the Simulation of a scenario whose components resolved cleanly, with the checks that
// need built objects; null when a check failed (recorded in `issues`).
std::unique_ptr<Simulation> BuildChecked(const Scenario& scenario, const SimulationCatalogs& catalogs, bool dt_valid,
                                         ValidationIssues& issues) {
  Components parts = MakeComponents(scenario, catalogs, issues);
  if (!parts.complete()) return nullptr;
  const bool fits = parts.controller->command_size() == parts.plant->input_size();
  if (!fits) {
    // The loop would refuse to start; say so now, where the user can still fix the scenario.
    issues.AddRendered("/controller/type",
                       "must command the plant's " + std::to_string(parts.plant->input_size()) + " inputs (" +
                           scenario.plant.type + ")",
                       "\"" + scenario.controller.type + "\", which commands " +
                           std::to_string(parts.controller->command_size()));
  }
  if (dt_valid) CheckControllerPeriod(*parts.controller, scenario, issues);
  if (!fits) return nullptr;  // no Simulation can be assembled from the two
  auto simulation = Assemble(std::move(parts), scenario, scenario, issues);
  if (!simulation || RecordsEveryRequestedChannel(*simulation, scenario)) return simulation;
  // Only a refused scenario pays for a second build: the message lists every channel, which
  // only a simulation recording all of them knows.
  ValidationIssues ignored;
  RunSettings probe_settings = scenario;
  probe_settings.record.channels.clear();
  probe_settings.realtime_factor = 0;
  auto probe = Assemble(MakeComponents(scenario, catalogs, ignored), scenario, std::move(probe_settings), ignored);
  if (probe) CheckRecordChannels(*probe, scenario, issues);
  return nullptr;
}

}  // namespace

PreparedRun PrepareRun(const json& input, const SimulationCatalogs& catalogs) {
  PreparedRun run;
  ValidationIssues issues = ParseScenario(input, SimSideCatalog(catalogs), run.scenario);
  // Building needs valid components; the other sections' problems do not stop it, so one pass
  // reports as much as it can.
  if (input.is_object() && !HasIssueUnder(issues, {"/plant", "/reference", "/controller", "/disturbances"}))
    run.simulation = BuildChecked(run.scenario, catalogs, !HasIssueUnder(issues, {"/dt"}), issues);
  issues.ThrowIfAny();
  run.canonical = ToJson(run.scenario);
  return run;
}

Scenario ParseScenario(const json& input, const SimulationCatalogs& catalogs) {
  return PrepareRun(input, catalogs).scenario;
}

std::unique_ptr<Simulation> BuildSimulation(const Scenario& given, const SimulationCatalogs& catalogs) {
  // Resolving the canonical form checks a Scenario assembled in code exactly as a parsed one.
  return PrepareRun(ToJson(given), catalogs).simulation;
}

}  // namespace wmrlab

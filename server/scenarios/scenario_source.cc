#include "server/scenarios/scenario_source.h"

#include "controllers/assembly/simulation_builder.h"
#include "server/storage/research_store.h"
#include "server/scenarios/scenario_overrides.h"
#include "server/scenarios/presets.h"
#include "sim/scenario.h"

namespace wmrlab {

using json = nlohmann::json;

PresetLoader MakePresetLoader(std::shared_ptr<const PresetLibrary> library, ResearchStore* research) {
  return [library, research](const std::string& name) -> std::optional<json> {
    if (!IsValidPresetName(name)) return std::nullopt;
    if (library && library->Contains(name)) {
      try {
        return library->Load(name);
      } catch (const std::exception&) {
        return std::nullopt;
      }
    }
    if (research) return research->PromotedPreset(name);
    return std::nullopt;
  };
}

std::optional<json> CanonicalScenario(const json& scenario, const std::string& at, ValidationIssues& issues) {
  try {
    return ToJson(ParseScenario(scenario));
  } catch (const ValidationError& e) {
    for (const ValidationIssue& issue : e.issues()) issues.AddRendered(at + issue.pointer, issue.rule, issue.got);
    return std::nullopt;
  }
}

std::optional<ResolvedBase> ResolveBase(const json& base, const std::string& at, const PresetLoader& presets,
                                        ValidationIssues& issues) {
  const std::size_t before = issues.size();
  if (!base.is_object()) {
    issues.Add(at, "must be {\"preset\": name, \"overrides\": {...}} or {\"scenario\": {...}}", &base);
    return std::nullopt;
  }
  for (const auto& [key, value] : base.items())
    if (key != "preset" && key != "overrides" && key != "scenario")
      issues.Add(at + "/" + PointerToken(key), "is not a known field (known: preset, overrides, scenario)", &value);
  ResolvedBase resolved;
  json scenario;
  if (base.contains("scenario")) {
    if (base.contains("preset") || base.contains("overrides"))
      issues.Add(at, "give either scenario or preset (with overrides), not both", &base);
    scenario = base["scenario"];
    if (issues.size() != before) return std::nullopt;
    auto canonical = CanonicalScenario(scenario, at + "/scenario", issues);
    if (!canonical) return std::nullopt;
    resolved.scenario = std::move(*canonical);
    return resolved;
  }
  if (!base.contains("preset")) {
    issues.Add(at + "/preset", "is required (or scenario)");
    return std::nullopt;
  }
  const json& name = base["preset"];
  std::optional<json> loaded;
  if (!name.is_string()) issues.Add(at + "/preset", "must be a preset name (GET /api/presets)", &name);
  else if (!presets || !(loaded = presets(name.get<std::string>())))
    issues.Add(at + "/preset", "must name a preset (GET /api/presets lists them)", &name);
  if (!loaded) return std::nullopt;
  scenario = std::move(*loaded);
  resolved.preset = name.get<std::string>();
  if (base.contains("overrides")) {
    const json& overrides = base["overrides"];
    if (!overrides.is_object()) {
      issues.Add(at + "/overrides", "must be an object of JSON pointer -> value", &overrides);
      return std::nullopt;
    }
    ApplyOverrides(scenario, overrides, at + "/overrides", issues);  // server/scenarios/scenario_overrides.h's rules
  }
  if (issues.size() != before) return std::nullopt;
  auto canonical = CanonicalScenario(scenario, at, issues);
  if (!canonical) return std::nullopt;
  resolved.scenario = std::move(*canonical);
  return resolved;
}

}  // namespace wmrlab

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

std::optional<PreparedRun> PrepareScenario(const json& scenario, const std::string& at, ValidationIssues& issues) {
  try {
    return PrepareRun(scenario);
  } catch (const ValidationError& e) {
    for (const ValidationIssue& issue : e.issues()) issues.AddRendered(at + issue.pointer, issue.rule, issue.got);
    return std::nullopt;
  }
}

std::optional<json> CanonicalScenario(const json& scenario, const std::string& at, ValidationIssues& issues) {
  auto prepared = PrepareScenario(scenario, at, issues);
  if (!prepared) return std::nullopt;
  return std::move(prepared->canonical);
}

SourcedScenario ScenarioFromSource(const json& source, const std::string& at, const PresetLoader& presets,
                                   ValidationIssues& issues, BareScenario bare) {
  SourcedScenario sourced;
  sourced.at = at;
  const bool names_source = source.is_object() && (source.contains("preset") || source.contains("scenario"));
  if (bare == BareScenario::kAllowed && !names_source) {
    sourced.scenario = source;  // the scenario itself; its validation reports what is wrong
    sourced.ok = true;
    return sourced;
  }
  const std::size_t before = issues.size();
  if (!source.is_object()) {
    issues.Add(at, "must be {\"preset\": name, \"overrides\": {...}} or {\"scenario\": {...}}", &source);
    return sourced;
  }
  for (const auto& [key, value] : source.items())
    if (key != "preset" && key != "overrides" && key != "scenario")
      issues.Add(at + "/" + PointerToken(key), "is not a known field (known: preset, overrides, scenario)", &value);
  const bool whole = source.contains("scenario");
  if (whole && source.contains("preset"))
    issues.Add(at, "give either scenario or preset, not both", &source);
  if (!whole && !source.contains("preset")) {
    issues.Add(at + "/preset", "is required (or scenario)");
    return sourced;
  }
  std::optional<json> loaded;
  if (whole) {
    loaded = source["scenario"];
  } else if (const json& name = source["preset"]; !name.is_string()) {
    issues.Add(at + "/preset", "must be a preset name (GET /api/presets)", &name);
  } else if (!presets || !(loaded = presets(name.get<std::string>()))) {
    issues.Add(at + "/preset", "must name a preset (GET /api/presets lists them)", &name);
    sourced.unknown_preset = true;
  }
  if (source.contains("overrides") && !source["overrides"].is_object())
    issues.Add(at + "/overrides", "must be an object of JSON pointer -> value, e.g. {\"/controller/params/k1\": 2}",
               &source["overrides"]);
  if (!loaded) return sourced;
  if (source.contains("overrides") && source["overrides"].is_object())
    ApplyOverrides(*loaded, source["overrides"], at + "/overrides", issues);
  if (issues.size() != before) return sourced;
  sourced.scenario = std::move(*loaded);
  if (whole) {
    sourced.at = at + "/scenario";
  } else {
    sourced.preset = source["preset"].get<std::string>();
  }
  sourced.ok = true;
  return sourced;
}

std::optional<ResolvedBase> ResolveBase(const json& base, const std::string& at, const PresetLoader& presets,
                                        ValidationIssues& issues) {
  SourcedScenario sourced = ScenarioFromSource(base, at, presets, issues);
  if (!sourced.ok) return std::nullopt;
  auto prepared = PrepareScenario(sourced.scenario, sourced.at, issues);
  if (!prepared) return std::nullopt;
  ResolvedBase resolved;
  resolved.scenario = prepared->canonical;
  resolved.preset = std::move(sourced.preset);
  resolved.run = std::move(*prepared);
  return resolved;
}

}  // namespace wmrlab

#pragma once
// The base scenario of a batch or tuning: {"preset": name, "overrides": {"/pointer": value}} or
// {"scenario": {...}}, resolved to the canonical scenario (every default filled in, so a
// pointer into it finds every field). Problems are reported under `at` (e.g. /base).

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

// A preset's scenario JSON by name, nullopt when there is none (file presets, then promoted).
using PresetLoader = std::function<std::optional<nlohmann::json>(const std::string& name)>;

class PresetLibrary;
class ResearchStore;

// File presets of `library` (may be null), then the presets promoted into `research` (may be null).
PresetLoader MakePresetLoader(std::shared_ptr<const PresetLibrary> library, ResearchStore* research);

struct ResolvedBase {
  nlohmann::json scenario;  // canonical (ToJson(ParseScenario(...)))
  std::optional<std::string> preset;
};

// nullopt when there were issues (all recorded).
std::optional<ResolvedBase> ResolveBase(const nlohmann::json& base, const std::string& at, const PresetLoader& presets,
                                        ValidationIssues& issues);

// The canonical form of a scenario, or the issues (pointers prefixed with `at`).
std::optional<nlohmann::json> CanonicalScenario(const nlohmann::json& scenario, const std::string& at,
                                                ValidationIssues& issues);

}  // namespace wmrlab

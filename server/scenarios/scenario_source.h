#pragma once
// Where a scenario comes from, under one set of rules for every door that takes one: POST
// /api/runs, a batch's or a tuning's base, and `wmrlab run` (its preset or file with --set
// assignments is the same preset + overrides, read from the command line):
//
//   {"preset": name, "overrides": {"/pointer": value, ...}}
//       a shipped preset (then one promoted into the research store) with each override set
//       under server/scenarios/scenario_overrides.h's rules: nothing is created along a pointer
//       (a missing parent is refused, naming it), an object may gain a key, an array may grow
//       by the one element appended at its size or "-";
//   {"scenario": {...}, "overrides": {...}}
//       a scenario given whole (`wmrlab run`'s file), overrides optional and under the same
//       rules as a preset's;
//   the scenario document itself
//       only where the door allows it (POST /api/runs): a document with neither "preset" nor
//       "scenario" at its top.
//
// Every problem is recorded at once, under `at` (e.g. /base); nothing stops at the first.
// ResolveBase then prepares the scenario (controllers/assembly/simulation_builder.h), so a
// base's problems and its scenario's come back together.

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "sim/validation.h"

namespace wmrlab {

// A preset's scenario JSON by name, nullopt when there is none (file presets, then promoted).
using PresetLoader = std::function<std::optional<nlohmann::json>(const std::string& name)>;

class PresetLibrary;
class ResearchStore;

// File presets of `library` (may be null), then the presets promoted into `research` (may be null).
PresetLoader MakePresetLoader(std::shared_ptr<const PresetLibrary> library, ResearchStore* research);

enum class BareScenario { kRefused, kAllowed };

struct SourcedScenario {
  bool ok = false;           // false: see the issues
  nlohmann::json scenario;  // as the source gives it, not yet validated
  std::optional<std::string> preset;
  std::string at;               // where the scenario's own pointers are reported (at, or at/scenario)
  bool unknown_preset = false;  // "preset" names no preset (POST /api/runs answers 404 for it)
};

// The scenario `source` describes (see above), or !ok with every problem recorded.
SourcedScenario ScenarioFromSource(const nlohmann::json& source, const std::string& at, const PresetLoader& presets,
                                   ValidationIssues& issues, BareScenario bare = BareScenario::kRefused);

struct ResolvedBase {
  nlohmann::json scenario;  // canonical (PrepareRun(...).canonical)
  std::optional<std::string> preset;
  // The base prepared (validated and built once): what its run would record, its controller.
  PreparedRun run;
};

// A batch's or tuning's base: ScenarioFromSource, then prepared. nullopt when there were
// issues (all recorded).
std::optional<ResolvedBase> ResolveBase(const nlohmann::json& base, const std::string& at, const PresetLoader& presets,
                                        ValidationIssues& issues);

// The scenario prepared (controllers/assembly/simulation_builder.h), or the issues (pointers
// prefixed with `at`).
std::optional<PreparedRun> PrepareScenario(const nlohmann::json& scenario, const std::string& at,
                                           ValidationIssues& issues);
// Its canonical form only.
std::optional<nlohmann::json> CanonicalScenario(const nlohmann::json& scenario, const std::string& at,
                                                ValidationIssues& issues);

}  // namespace wmrlab

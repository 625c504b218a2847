// The tuning document (POST /api/tunings, docs/research-api.md): its rules, checked all at
// once (server/research/tuning_spec.h).
#include "server/research/tuning_spec.h"

#include <algorithm>
#include <cmath>

#include "server/common/json_fields.h"
#include "server/live/run_budget.h"
#include "server/scenarios/scenario_overrides.h"

namespace wmrlab {

using json = nlohmann::json;

namespace {

std::optional<double> FiniteField(const json& object, const char* key, const std::string& at, ValidationIssues& issues) {
  if (!object.contains(key)) return std::nullopt;
  const json& value = object[key];
  if (!value.is_number() || !std::isfinite(value.get<double>())) {
    issues.Add(at + "/" + key, "must be a finite number", &value);
    return std::nullopt;
  }
  return value.get<double>();
}

// Calls each(item, its pointer) for every element of `list` (an array) that is an object with
// only `known` fields; any other element is refused as not `shape`.
template <typename Each>
void ForEachObject(const json& list, const std::string& at, const char* shape, std::initializer_list<const char*> known,
                   ValidationIssues& issues, Each&& each) {
  for (std::size_t i = 0; i < list.size(); ++i) {
    const json& item = list[i];
    const std::string item_at = at + "/" + std::to_string(i);
    if (!item.is_object()) {
      issues.Add(item_at, std::string("must be an object ") + shape, &item);
      continue;
    }
    RequireKnownFields(item, item_at, known, issues);
    each(item, item_at);
  }
}

}  // namespace

json GainValue(const TuningGain& gain, double value) {
  if (gain.integer) return json(static_cast<std::int64_t>(std::llround(value)));
  return json(value);
}

const std::vector<std::string>& TuningAlgorithms() {
  static const std::vector<std::string> names = {"bobyqa", "cobyla", "neldermead", "sbplx", "direct", "direct_l", "crs2"};
  return names;
}

json ScenarioWithGains(const json& base, const json& gains) {
  json scenario = base;
  // The pointers were checked at submit to name numbers of the base (ParseTuningSpec); a pointer
  // that does not apply is skipped rather than allowed to create or resize anything.
  for (const auto& [pointer, value] : gains.items()) ApplyPointerOverride(scenario, pointer, value);
  return scenario;
}

TuningSpec ParseTuningSpec(const json& document, const PresetLoader& presets) {
  ValidationIssues issues;
  TuningSpec spec;
  if (!document.is_object()) throw ValidationError("", "a tuning must be a JSON object", &document);
  RequireKnownFields(document, "", {"name", "base", "gains", "objective", "algorithm", "budget", "seed", "penalty"}, issues);
  if (document.contains("name") && CheckName(document["name"], "/name", 200, issues))
    spec.name = document["name"].get<std::string>();
  std::optional<ResolvedBase> base;
  if (!document.contains("base")) issues.Add("/base", "is required: {\"preset\": name} or {\"scenario\": {...}}");
  else base = ResolveBase(document["base"], "/base", presets, issues);
  if (base) {
    spec.base_scenario = base->scenario;
    spec.base_samples = RecordedSamples(base->run);
    spec.preset = base->preset;
  }

  if (!document.contains("gains")) issues.Add("/gains", "is required: [{\"pointer\", \"min\", \"max\"}, ...]");
  else if (!document["gains"].is_array() || document["gains"].empty() || document["gains"].size() > 20)
    issues.Add("/gains", "must be an array of 1 to 20 gains", &document["gains"]);
  else
    ForEachObject(document["gains"], "/gains", "{\"pointer\", \"min\", \"max\", \"initial\"}",
                  {"pointer", "min", "max", "initial"}, issues, [&](const json& item, const std::string& at) {
      TuningGain gain;
      const std::size_t before = issues.size();
      if (!item.contains("pointer") || !item["pointer"].is_string() || item["pointer"].get<std::string>().empty() ||
          item["pointer"].get<std::string>().front() != '/') {
        issues.Add(at + "/pointer", "must be a JSON pointer such as /controller/params/k1",
                   item.contains("pointer") ? &item["pointer"] : nullptr);
      } else {
        gain.pointer = item["pointer"].get<std::string>();
      }
      const auto min = FiniteField(item, "min", at, issues);
      const auto max = FiniteField(item, "max", at, issues);
      if (!item.contains("min")) issues.Add(at + "/min", "is required");
      if (!item.contains("max")) issues.Add(at + "/max", "is required");
      if (min && max && *min >= *max) issues.Add(at + "/max", "must be > min (" + RenderValue(json(*min)) + ")", &item["max"]);
      const auto initial = FiniteField(item, "initial", at, issues);
      if (issues.size() != before || !base) return;
      gain.min = *min;
      gain.max = *max;
      std::string rule;
      const json* target = FindAtPointer(base->scenario, gain.pointer, rule);
      if (!target || !target->is_number()) {
        issues.Add(at + "/pointer", "must name a number of the base scenario" + (target ? std::string() : ": " + rule),
                   &item["pointer"]);
        return;
      }
      gain.integer = target->is_number_integer();
      gain.initial = initial.value_or(target->get<double>());
      if (gain.initial < gain.min || gain.initial > gain.max)
        issues.Add(at + (initial ? "/initial" : "/pointer"),
                   "the initial value " + RenderValue(json(gain.initial)) + " must lie in [min, max]", &item["pointer"]);
      // The declared schema decides what a gain may be: the range's ends must both validate.
      for (const char* end : {"min", "max"}) {
        json scenario = base->scenario;
        ApplyPointerOverride(scenario, gain.pointer, GainValue(gain, end == std::string("min") ? gain.min : gain.max));
        ValidationIssues range;
        CanonicalScenario(scenario, "", range);
        for (const auto& issue : range.issues())
          issues.AddRendered(at + "/" + end, "is outside the parameter's declared range (" + issue.pointer + ": " +
                             issue.rule + ")", issue.got);
      }
      spec.gains.push_back(gain);
    });

  if (!document.contains("objective")) issues.Add("/objective", "is required: {\"terms\": [{\"metric\", \"weight\"}]}");
  else if (!document["objective"].is_object()) issues.Add("/objective", "must be an object", &document["objective"]);
  else {
    const json& objective = document["objective"];
    RequireKnownFields(objective, "/objective", {"terms", "seeds"}, issues);
    if (!objective.contains("terms") || !objective["terms"].is_array() || objective["terms"].empty())
      issues.Add("/objective/terms", "must be a non-empty array of {\"metric\": \"/errors/position/itae\", \"weight\": 1}",
                 objective.contains("terms") ? &objective["terms"] : nullptr);
    else
      ForEachObject(objective["terms"], "/objective/terms", "{\"metric\", \"weight\"}", {"metric", "weight"}, issues,
                    [&](const json& term, const std::string& at) {
        ObjectiveTerm parsed;
        if (!term.contains("metric") || !term["metric"].is_string() || term["metric"].get<std::string>().empty() ||
            term["metric"].get<std::string>().front() != '/')
          issues.Add(at + "/metric", "must be a pointer into the run metrics, e.g. /errors/position/itae",
                     term.contains("metric") ? &term["metric"] : nullptr);
        else parsed.metric = term["metric"].get<std::string>();
        if (auto weight = FiniteField(term, "weight", at, issues)) parsed.weight = *weight;
        spec.terms.push_back(parsed);
      });
    if (objective.contains("seeds")) {
      const json& seeds = objective["seeds"];
      if (!seeds.is_array() || seeds.empty() || seeds.size() > 64)
        issues.Add("/objective/seeds", "must be an array of 1 to 64 seeds", &seeds);
      else
        for (std::size_t i = 0; i < seeds.size(); ++i) {
          if (!IsNonNegativeInteger(seeds[i])) issues.Add("/objective/seeds/" + std::to_string(i), "must be an integer >= 0", &seeds[i]);
          else spec.seeds.push_back(seeds[i].get<std::uint64_t>());
        }
    }
  }
  if (document.contains("algorithm")) {
    const json& algorithm = document["algorithm"];
    const auto& known = TuningAlgorithms();
    if (!algorithm.is_string() || std::find(known.begin(), known.end(), algorithm.get<std::string>()) == known.end()) {
      std::string names;
      for (const auto& name : known) names += (names.empty() ? "" : ", ") + name;
      issues.Add("/algorithm", "must be one of " + names, &algorithm);
    } else {
      spec.algorithm = algorithm.get<std::string>();
    }
  }
  if (document.contains("budget")) {
    const json& budget = document["budget"];
    if (!budget.is_object()) issues.Add("/budget", "must be {\"trials\": n, \"seconds\": s}", &budget);
    else {
      RequireKnownFields(budget, "/budget", {"trials", "seconds"}, issues);
      if (budget.contains("trials")) {
        const json& trials = budget["trials"];
        if (!trials.is_number_integer() || trials.get<std::int64_t>() < 1 || trials.get<std::int64_t>() > 10000)
          issues.Add("/budget/trials", "must be an integer from 1 to 10000", &trials);
        else spec.max_trials = trials.get<int>();
      }
      if (auto seconds = FiniteField(budget, "seconds", "/budget", issues)) {
        if (*seconds <= 0) issues.Add("/budget/seconds", "must be > 0", &budget["seconds"]);
        else spec.max_seconds = *seconds;
      }
    }
  }
  if (document.contains("seed")) {
    if (!IsNonNegativeInteger(document["seed"])) issues.Add("/seed", "must be an integer >= 0", &document["seed"]);
    else spec.seed = document["seed"].get<std::uint64_t>();
  }
  if (auto penalty = FiniteField(document, "penalty", "", issues)) spec.penalty = *penalty;
  issues.ThrowIfAny();
  return spec;
}

}  // namespace wmrlab

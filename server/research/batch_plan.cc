#include "server/research/batch_plan.h"

#include "server/common/json_fields.h"
#include "server/scenarios/scenario_overrides.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace wmrlab {
namespace {

using json = nlohmann::json;


void Issue(ValidationIssues& issues, const std::string& pointer, const std::string& rule, const json& got) {
  issues.Add(pointer, rule, &got);
}

void Missing(ValidationIssues& issues, const std::string& pointer, const std::string& rule) { issues.Add(pointer, rule); }

// A well-formed pointer of bounded length (server/scenarios/scenario_overrides.h); whether it leads
// anywhere is checked against the base scenario by MemberScenario.
bool IsPointer(const json& value, std::string& rule) {
  if (!value.is_string()) {
    rule = "must be a JSON pointer such as /controller/params/k1";
    return false;
  }
  return SplitPointer(value.get<std::string>(), rule).has_value();
}

std::optional<double> Finite(const json& object, const char* key, const std::string& at, ValidationIssues& issues) {
  if (!object.contains(key)) return std::nullopt;
  const json& value = object[key];
  if (!value.is_number() || !std::isfinite(value.get<double>())) {
    Issue(issues, at + "/" + key, "must be a finite number", value);
    return std::nullopt;
  }
  return value.get<double>();
}

std::optional<std::int64_t> Integer(const json& object, const char* key, const std::string& at, std::int64_t lo,
                                    std::int64_t hi, ValidationIssues& issues) {
  if (!object.contains(key)) return std::nullopt;
  const json& value = object[key];
  if (!value.is_number_integer() || value.get<std::int64_t>() < lo || value.get<std::int64_t>() > hi) {
    Issue(issues, at + "/" + key, "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi), value);
    return std::nullopt;
  }
  return value.get<std::int64_t>();
}

BatchParameter ParseParameter(const json& item, const std::string& at, bool needs_range, ValidationIssues& issues) {
  BatchParameter parameter;
  if (!item.is_object()) {
    Issue(issues, at, "must be an object {\"pointer\", \"values\" | \"min\", \"max\"}", item);
    return parameter;
  }
  RequireKnownFields(item, at, {"pointer", "values", "min", "max", "steps", "scale", "integer"}, issues);
  std::string rule;
  if (!item.contains("pointer")) Missing(issues, at + "/pointer", "is required (a JSON pointer into the scenario)");
  else if (!IsPointer(item["pointer"], rule)) Issue(issues, at + "/pointer", rule, item["pointer"]);
  else parameter.pointer = item["pointer"].get<std::string>();
  if (item.contains("integer")) {
    if (!item["integer"].is_boolean()) Issue(issues, at + "/integer", "must be true or false", item["integer"]);
    else parameter.integer = item["integer"].get<bool>();
  }
  if (item.contains("scale")) {
    const json& scale = item["scale"];
    if (scale != "linear" && scale != "log") Issue(issues, at + "/scale", "must be \"linear\" or \"log\"", scale);
    else parameter.log_scale = scale == "log";
  }
  if (item.contains("values")) {
    const json& values = item["values"];
    if (!values.is_array() || values.empty()) Issue(issues, at + "/values", "must be a non-empty array", values);
    else if (needs_range) Issue(issues, at + "/values", "random and lhs sample a range: give min and max instead", values);
    else parameter.values.assign(values.begin(), values.end());
    if (item.contains("min") || item.contains("max"))
      Issue(issues, at, "give either values or min/max, not both", item);
    return parameter;
  }
  const auto min = Finite(item, "min", at, issues);
  const auto max = Finite(item, "max", at, issues);
  if (!item.contains("min")) Missing(issues, at + "/min", "is required without values");
  if (!item.contains("max")) Missing(issues, at + "/max", "is required without values");
  if (min && max) {
    parameter.min = *min;
    parameter.max = *max;
    if (*min > *max) Issue(issues, at + "/max", "must be >= min (" + RenderValue(json(*min)) + ")", item["max"]);
    if (parameter.log_scale && *min <= 0) Issue(issues, at + "/min", "must be > 0 on a log scale", item["min"]);
  }
  if (!needs_range) {
    const auto steps = Integer(item, "steps", at, 1, static_cast<std::int64_t>(kMaxBatchMembers), issues);
    if (!item.contains("steps")) Missing(issues, at + "/steps", "is required for a grid over a range");
    if (steps) parameter.steps = static_cast<int>(*steps);
  } else if (item.contains("steps")) {
    Issue(issues, at + "/steps", "applies to grids only", item["steps"]);
  }
  return parameter;
}

// Maps u in [0, 1] into the parameter's range.
json RangeValue(const BatchParameter& parameter, double u) {
  double value = parameter.log_scale
                     ? std::exp(std::log(parameter.min) + u * (std::log(parameter.max) - std::log(parameter.min)))
                     : parameter.min + u * (parameter.max - parameter.min);
  value = std::clamp(value, parameter.min, parameter.max);  // exp/log rounding at the ends
  if (parameter.integer) return json(static_cast<std::int64_t>(std::llround(value)));
  return json(value);
}

std::vector<json> GridValues(const BatchParameter& parameter) {
  if (!parameter.values.empty()) {
    if (!parameter.integer) return parameter.values;
    std::vector<json> rounded;
    for (const json& value : parameter.values)
      rounded.push_back(value.is_number() ? json(static_cast<std::int64_t>(std::llround(value.get<double>()))) : value);
    return rounded;
  }
  std::vector<json> values;
  for (int i = 0; i < parameter.steps; ++i)
    values.push_back(RangeValue(parameter, parameter.steps == 1 ? 0.0 : static_cast<double>(i) / (parameter.steps - 1)));
  return values;
}

}  // namespace

std::uint64_t PlanRandom::Next() {
  std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double PlanRandom::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

std::uint64_t PlanRandom::Below(std::uint64_t n) {
  // Rejection keeps it unbiased.
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  for (;;) {
    const std::uint64_t value = Next();
    if (value < limit) return value % n;
  }
}

json BatchMember::ToJson() const { return {{"values", values}, {"seed", seed ? json(*seed) : json(nullptr)}}; }

BatchMember BatchMember::FromJson(const json& json_value) {
  BatchMember member;
  if (json_value.contains("values") && json_value["values"].is_object()) member.values = json_value["values"];
  if (json_value.contains("seed") && IsNonNegativeInteger(json_value["seed"]))
    member.seed = json_value["seed"].get<std::uint64_t>();
  return member;
}

BatchSpec ParseBatchSpec(const json& document, ValidationIssues& issues) {
  BatchSpec spec;
  if (!document.is_object()) {
    Issue(issues, "", "a batch must be a JSON object", document);
    return spec;
  }
  RequireKnownFields(document, "",
                   {"name", "base", "mode", "parameters", "samples", "seed", "points", "seeds", "max_parallel"}, issues);
  if (document.contains("name") && CheckName(document["name"], "/name", 200, issues))
    spec.name = document["name"].get<std::string>();
  if (!document.contains("base")) Missing(issues, "/base", "is required: {\"preset\": name} or {\"scenario\": {...}}");
  else if (!document["base"].is_object()) Issue(issues, "/base", "must be an object", document["base"]);
  else spec.base = document["base"];

  if (document.contains("mode")) {
    const json& mode = document["mode"];
    if (mode != "grid" && mode != "random" && mode != "lhs" && mode != "list")
      Issue(issues, "/mode", "must be one of grid, random, lhs, list", mode);
    else spec.mode = mode.get<std::string>();
  }
  const bool sampled = spec.mode == "random" || spec.mode == "lhs";
  if (document.contains("parameters")) {
    const json& parameters = document["parameters"];
    if (!parameters.is_array()) Issue(issues, "/parameters", "must be an array", parameters);
    else if (parameters.size() > kMaxBatchParameters)
      Issue(issues, "/parameters", "must name at most " + std::to_string(kMaxBatchParameters) + " parameters",
            json(parameters.size()));
    else
      for (std::size_t i = 0; i < parameters.size(); ++i)
        spec.parameters.push_back(ParseParameter(parameters[i], "/parameters/" + std::to_string(i), sampled, issues));
  }
  if (spec.mode == "list") {
    if (!spec.parameters.empty()) Issue(issues, "/parameters", "list mode takes points, not parameters", document["parameters"]);
    if (!document.contains("points")) Missing(issues, "/points", "is required in list mode");
    else if (!document["points"].is_array() || document["points"].empty())
      Issue(issues, "/points", "must be a non-empty array of {\"/pointer\": value} objects", document["points"]);
    else
      for (std::size_t i = 0; i < document["points"].size(); ++i) {
        const json& point = document["points"][i];
        const std::string at = "/points/" + std::to_string(i);
        if (!point.is_object()) {
          Issue(issues, at, "must be an object of JSON pointer -> value", point);
          continue;
        }
        if (point.size() > kMaxBatchParameters) {
          Issue(issues, at, "must set at most " + std::to_string(kMaxBatchParameters) + " pointers", json(point.size()));
          continue;
        }
        for (const auto& [pointer, value] : point.items()) {
          std::string rule;
          if (!IsPointer(json(pointer), rule)) Issue(issues, at + "/" + PointerToken(pointer), rule, json(pointer));
        }
        spec.points.push_back(point);
      }
  } else {
    if (document.contains("points")) Issue(issues, "/points", "applies to list mode only", document["points"]);
    if (spec.parameters.empty() && document.contains("parameters"))
      Issue(issues, "/parameters", "must name at least one parameter", document["parameters"]);
    if (!document.contains("parameters") && !document.contains("seeds"))
      Missing(issues, "/parameters", "is required (or seeds, for a Monte Carlo batch of the base alone)");
  }
  if (sampled) {
    const auto samples = Integer(document, "samples", "", 1, static_cast<std::int64_t>(kMaxBatchMembers), issues);
    if (!document.contains("samples")) Missing(issues, "/samples", "is required for random and lhs");
    if (samples) spec.samples = static_cast<int>(*samples);
  } else if (document.contains("samples")) {
    Issue(issues, "/samples", "applies to random and lhs only", document["samples"]);
  }
  if (document.contains("seed")) {
    const json& seed = document["seed"];
    if (!IsNonNegativeInteger(seed)) Issue(issues, "/seed", "must be an integer >= 0", seed);
    else spec.seed = seed.get<std::uint64_t>();
  }
  if (document.contains("seeds")) {
    const json& seeds = document["seeds"];
    if (seeds.is_array()) {
      if (seeds.empty()) Issue(issues, "/seeds", "must not be empty", seeds);
      for (std::size_t i = 0; i < seeds.size(); ++i) {
        if (!IsNonNegativeInteger(seeds[i])) Issue(issues, "/seeds/" + std::to_string(i), "must be an integer >= 0", seeds[i]);
        else spec.seeds.push_back(seeds[i].get<std::uint64_t>());
      }
    } else if (seeds.is_object()) {
      RequireKnownFields(seeds, "/seeds", {"first", "count"}, issues);
      const auto first = Integer(seeds, "first", "/seeds", 0, std::int64_t{1} << 52, issues);
      const auto count = Integer(seeds, "count", "/seeds", 1, static_cast<std::int64_t>(kMaxBatchMembers), issues);
      if (!seeds.contains("count")) Missing(issues, "/seeds/count", "is required");
      if (count)
        for (std::int64_t i = 0; i < *count; ++i) spec.seeds.push_back(static_cast<std::uint64_t>(first.value_or(1) + i));
    } else {
      Issue(issues, "/seeds", "must be an array of seeds or {\"first\", \"count\"}", seeds);
    }
  }
  if (const auto parallel = Integer(document, "max_parallel", "", 1, 256, issues)) spec.max_parallel = static_cast<int>(*parallel);

  // The member count, checked before anything is expanded (a grid of 100 x 100 x 100 is refused
  // here rather than allocated).
  if (issues.empty()) {
    double points = 1;
    if (spec.mode == "grid")
      for (const auto& parameter : spec.parameters)
        points *= static_cast<double>(parameter.values.empty() ? static_cast<std::size_t>(parameter.steps) : parameter.values.size());
    else if (sampled) points = spec.samples;
    else if (spec.mode == "list") points = static_cast<double>(spec.points.size());
    const double members = points * static_cast<double>(std::max<std::size_t>(1, spec.seeds.size()));
    if (members > static_cast<double>(kMaxBatchMembers))
      Issue(issues, spec.seeds.empty() ? "/parameters" : "/seeds",
            "the batch must have at most " + std::to_string(kMaxBatchMembers) + " members", json(members));
    // Each member holds a value per pointer: bound their product too (10 000 LHS samples of 30
    // parameters would otherwise be 300 000 values held and stored for one request).
    std::size_t pointers = spec.parameters.size();
    for (const json& point : spec.points) pointers = std::max(pointers, point.size());
    const double values = members * static_cast<double>(pointers);
    if (members <= static_cast<double>(kMaxBatchMembers) && values > static_cast<double>(kMaxBatchValues))
      Issue(issues, spec.mode == "list" ? "/points" : "/parameters",
            "the batch must set at most " + std::to_string(kMaxBatchValues) + " values in all (members x parameters)",
            json(values));
  }
  return spec;
}

std::vector<BatchMember> ExpandBatch(const BatchSpec& spec) {
  std::vector<json> points;
  if (spec.mode == "list") {
    points = spec.points;
  } else if (spec.mode == "grid") {
    points.push_back(json::object());
    for (const auto& parameter : spec.parameters) {
      std::vector<json> next;
      for (const json& point : points)
        for (const json& value : GridValues(parameter)) {
          json extended = point;
          extended[parameter.pointer] = value;
          next.push_back(std::move(extended));
        }
      points = std::move(next);
    }
  } else {
    PlanRandom random(spec.seed);
    const std::size_t n = static_cast<std::size_t>(spec.samples);
    points.assign(n, json::object());
    for (const auto& parameter : spec.parameters) {
      if (spec.mode == "random") {
        for (std::size_t i = 0; i < n; ++i) points[i][parameter.pointer] = RangeValue(parameter, random.Uniform());
      } else {
        std::vector<std::size_t> strata(n);
        std::iota(strata.begin(), strata.end(), std::size_t{0});
        for (std::size_t i = n; i > 1; --i) std::swap(strata[i - 1], strata[random.Below(i)]);  // Fisher-Yates
        for (std::size_t i = 0; i < n; ++i)
          points[i][parameter.pointer] =
              RangeValue(parameter, (static_cast<double>(strata[i]) + random.Uniform()) / static_cast<double>(n));
      }
    }
  }
  std::vector<BatchMember> members;
  for (const json& point : points) {
    if (spec.seeds.empty()) {
      members.push_back({point, std::nullopt});
      continue;
    }
    for (std::uint64_t seed : spec.seeds) members.push_back({point, seed});
  }
  return members;
}

void CheckPointersInBase(const BatchSpec& spec, const json& base, ValidationIssues& issues) {
  const auto check = [&](const std::string& pointer, const std::string& at) {
    std::string rule;
    if (FindAtPointer(base, pointer, rule)) return;
    const json got(pointer);
    issues.Add(at, "must name a field of the base scenario (as GET /api/presets/{name} shows it): " + rule, &got);
  };
  for (std::size_t i = 0; i < spec.parameters.size(); ++i)
    check(spec.parameters[i].pointer, "/parameters/" + std::to_string(i) + "/pointer");
  for (std::size_t i = 0; i < spec.points.size(); ++i)
    for (const auto& [pointer, value] : spec.points[i].items())
      check(pointer, "/points/" + std::to_string(i) + "/" + PointerToken(pointer));
}

json MemberScenario(const json& base, const BatchMember& member, std::size_t index) {
  json scenario = base;
  const std::string at = "/members/" + std::to_string(index);
  for (const auto& [pointer, value] : member.values.items()) {
    // Only existing fields: the canonical base has every key, so a miss is a typo (and nothing
    // is created or resized: server/scenarios/scenario_overrides.h).
    std::string rule;
    if (!FindAtPointer(scenario, pointer, rule)) {
      const json got(pointer);
      throw ValidationError(at + pointer, "must name a field of the base scenario (as GET /api/presets/{name} shows it): " +
                            rule, &got);
    }
    ApplyPointerOverride(scenario, pointer, value);
  }
  if (member.seed) scenario["seed"] = *member.seed;
  return scenario;
}

}  // namespace wmrlab

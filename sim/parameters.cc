#include "sim/parameters.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

namespace wmrlab {

const char* ToString(ParameterKind kind) {
  switch (kind) {
    case ParameterKind::kReal: return "real";
    case ParameterKind::kInteger: return "integer";
    case ParameterKind::kBoolean: return "boolean";
    case ParameterKind::kChoice: return "choice";
    case ParameterKind::kString: return "string";
    case ParameterKind::kRealArray: return "real_array";
    case ParameterKind::kTable: return "table";
    case ParameterKind::kObject: return "object";
    case ParameterKind::kObjectArray: return "object_array";
  }
  return "unknown";
}

namespace {
// What every declaration sets: its name, kind, default and description.
ParameterSpec Declare(std::string name, ParameterKind kind, nlohmann::json default_value, std::string description,
                      std::string unit = "") {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.kind = kind;
  spec.default_value = std::move(default_value);
  spec.unit = std::move(unit);
  spec.description = std::move(description);
  return spec;
}
}  // namespace

ParameterSpec Real(std::string name, double default_value, std::string unit, std::string description) {
  return Declare(std::move(name), ParameterKind::kReal, default_value, std::move(description), std::move(unit));
}

ParameterSpec Integer(std::string name, long long default_value, std::string description) {
  return Declare(std::move(name), ParameterKind::kInteger, default_value, std::move(description));
}

ParameterSpec Boolean(std::string name, bool default_value, std::string description) {
  return Declare(std::move(name), ParameterKind::kBoolean, default_value, std::move(description));
}

ParameterSpec Choice(std::string name, std::string default_value, std::vector<std::string> choices,
                     std::string description) {
  ParameterSpec spec =
      Declare(std::move(name), ParameterKind::kChoice, std::move(default_value), std::move(description));
  spec.choices = std::move(choices);
  return spec;
}

ParameterSpec RealArray(std::string name, std::vector<double> default_value, int length, std::string unit,
                        std::string description) {
  ParameterSpec spec = Declare(std::move(name), ParameterKind::kRealArray, default_value, std::move(description),
                               std::move(unit));
  spec.length = length;
  return spec;
}

ParameterSpec Table(std::string name, std::string description) {
  return Declare(std::move(name), ParameterKind::kTable, nlohmann::json::array(), std::move(description));
}

ParameterSpec Object(std::string name, std::string description, nlohmann::json default_value) {
  return Declare(std::move(name), ParameterKind::kObject, std::move(default_value), std::move(description));
}

ParameterSpec ObjectArray(std::string name, std::string description, nlohmann::json default_value) {
  ParameterSpec spec = Object(std::move(name), std::move(description), std::move(default_value));
  spec.kind = ParameterKind::kObjectArray;
  return spec;
}

ParameterSpec Positive(ParameterSpec spec) {
  spec.minimum = 0.0;
  spec.exclusive_minimum = true;
  return spec;
}

ParameterSpec AtLeast(ParameterSpec spec, double minimum) {
  spec.minimum = minimum;
  spec.exclusive_minimum = false;
  return spec;
}

ParameterSpec Between(ParameterSpec spec, double lo, double hi) {
  spec.minimum = lo;
  spec.maximum = hi;
  spec.exclusive_minimum = false;
  spec.exclusive_maximum = false;
  return spec;
}

ParameterSpec Tunable(ParameterSpec spec) {
  spec.tunable = true;
  return spec;
}

const ParameterSpec* ParameterSchema::Find(const std::string& name) const {
  for (const auto& spec : specs_)
    if (spec.name == name) return &spec;
  return nullptr;
}

namespace {

std::string FormatNumber(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

// Range rule text, e.g. "must be > 0" or "must be in [0, 1]".
std::string RangeRule(const ParameterSpec& spec) {
  if (spec.minimum && spec.maximum) {
    return "must be in " + std::string(spec.exclusive_minimum ? "(" : "[") + FormatNumber(*spec.minimum) + ", " +
           FormatNumber(*spec.maximum) + (spec.exclusive_maximum ? ")" : "]");
  }
  if (spec.minimum) return std::string("must be ") + (spec.exclusive_minimum ? "> " : ">= ") + FormatNumber(*spec.minimum);
  if (spec.maximum) return std::string("must be ") + (spec.exclusive_maximum ? "< " : "<= ") + FormatNumber(*spec.maximum);
  return {};
}

bool InRange(const ParameterSpec& spec, double value) {
  if (spec.minimum) {
    if (spec.exclusive_minimum ? !(value > *spec.minimum) : !(value >= *spec.minimum)) return false;
  }
  if (spec.maximum) {
    if (spec.exclusive_maximum ? !(value < *spec.maximum) : !(value <= *spec.maximum)) return false;
  }
  return true;
}

// A JSON number that is finite. nlohmann-json never parses NaN/Inf from text, but values built
// in code (or a float that overflowed) may carry them.
bool IsFiniteNumber(const nlohmann::json& value) {
  return value.is_number() && std::isfinite(value.get<double>());
}

bool CheckNumber(const ParameterSpec& spec, const nlohmann::json& value, const std::string& pointer,
                 ValidationIssues& issues) {
  if (!IsFiniteNumber(value)) {
    issues.Add(pointer, "must be a finite number", &value);
    return false;
  }
  if (!InRange(spec, value.get<double>())) {
    issues.Add(pointer, RangeRule(spec), &value);
    return false;
  }
  return true;
}

// Records `rule` for `value` unless `holds`; returns `holds`. The kinds' shape checks.
bool Require(bool holds, const nlohmann::json& value, const std::string& pointer, const std::string& rule,
             ValidationIssues& issues) {
  if (!holds) issues.Add(pointer, rule, &value);
  return holds;
}

// Every element of the array `value` passes `check(element, its pointer)`; all are checked.
template <typename Check>
bool CheckEach(const nlohmann::json& value, const std::string& pointer, Check check) {
  bool ok = true;
  for (std::size_t i = 0; i < value.size(); ++i) ok = check(value[i], pointer + "/" + std::to_string(i)) && ok;
  return ok;
}

}  // namespace

bool CheckParameterValue(const ParameterSpec& spec, const nlohmann::json& value, const std::string& pointer,
                         ValidationIssues& issues) {
  const auto number = [&](const nlohmann::json& element, const std::string& at) {
    return CheckNumber(spec, element, at, issues);
  };
  switch (spec.kind) {
    case ParameterKind::kReal:
      return CheckNumber(spec, value, pointer, issues);
    case ParameterKind::kInteger: {
      // Check the type before converting: 0.01 is not an integer, "3" is not a number.
      bool whole = value.is_number_integer() ||
                   (value.is_number_float() && std::isfinite(value.get<double>()) &&
                    std::floor(value.get<double>()) == value.get<double>() && std::fabs(value.get<double>()) < 9e15);
      return Require(whole, value, pointer, "must be an integer", issues) &&
             Require(InRange(spec, value.get<double>()), value, pointer, RangeRule(spec), issues);
    }
    case ParameterKind::kBoolean:
      return Require(value.is_boolean(), value, pointer, "must be true or false", issues);
    case ParameterKind::kChoice: {
      std::string list;
      for (const auto& choice : spec.choices) list += (list.empty() ? "" : ", ") + choice;
      const bool known = value.is_string() && std::find(spec.choices.begin(), spec.choices.end(),
                                                        value.get<std::string>()) != spec.choices.end();
      return Require(known, value, pointer, "must be one of: " + list, issues);
    }
    case ParameterKind::kString:
      return Require(value.is_string(), value, pointer, "must be a string", issues);
    case ParameterKind::kRealArray:
      return Require(value.is_array(), value, pointer,
                     spec.length > 0 ? "must be an array of " + std::to_string(spec.length) + " numbers"
                                     : "must be an array of numbers",
                     issues) &&
             Require(spec.length <= 0 || value.size() == static_cast<std::size_t>(spec.length), value, pointer,
                     "must have exactly " + std::to_string(spec.length) + " elements", issues) &&
             CheckEach(value, pointer, number);
    case ParameterKind::kTable:
      return Require(value.is_array(), value, pointer, "must be an array of rows (arrays of numbers)", issues) &&
             CheckEach(value, pointer, [&](const nlohmann::json& row, const std::string& at) {
               return Require(row.is_array() && !row.empty(), row, at, "must be a non-empty array of numbers",
                              issues) &&
                      CheckEach(row, at, number);
             });
    case ParameterKind::kObject:
      return Require(value.is_object(), value, pointer, "must be an object", issues);
    case ParameterKind::kObjectArray:
      return Require(value.is_array(), value, pointer, "must be an array of objects", issues) &&
             CheckEach(value, pointer, [&](const nlohmann::json& element, const std::string& at) {
               return Require(element.is_object(), element, at, "must be an object", issues);
             });
  }
  return false;
}

nlohmann::json ParameterSchema::Resolve(const nlohmann::json& params, const std::string& pointer,
                                        ValidationIssues& issues) const {
  nlohmann::json resolved = nlohmann::json::object();
  if (!params.is_null() && !params.is_object()) {
    issues.Add(pointer, "must be an object", &params);
    return resolved;
  }
  if (params.is_object()) {
    for (const auto& [key, value] : params.items()) {
      const std::string field = pointer + "/" + PointerToken(key);
      const ParameterSpec* spec = Find(key);
      if (!spec) {
        std::string known;
        for (const auto& s : specs_) known += (known.empty() ? "" : ", ") + s.name;
        issues.Add(field, "is not a known parameter (known: " + known + ")");
        continue;
      }
      if (CheckParameterValue(*spec, value, field, issues)) resolved[key] = value;
    }
  }
  for (const auto& spec : specs_) {
    if (resolved.contains(spec.name) || (params.is_object() && params.contains(spec.name))) continue;
    if (spec.default_value.is_null()) {
      issues.Add(pointer + "/" + PointerToken(spec.name), "is required");
      continue;
    }
    resolved[spec.name] = spec.default_value;
  }
  return resolved;
}

nlohmann::json ParameterSchema::ApplyChanges(const nlohmann::json& current, const nlohmann::json& changes,
                                             const std::string& pointer, ValidationIssues& issues) const {
  nlohmann::json updated = current;
  if (!changes.is_object()) {
    issues.Add(pointer, "must be an object of parameter names to values", &changes);
    return updated;
  }
  for (const auto& [key, value] : changes.items()) {
    const std::string field = pointer + "/" + PointerToken(key);
    const ParameterSpec* spec = Find(key);
    if (!spec) {
      issues.Add(field, "is not a known parameter");
      continue;
    }
    if (!spec->tunable) {
      issues.Add(field, "cannot be changed while the run goes (not tunable)", &value);
      continue;
    }
    if (CheckParameterValue(*spec, value, field, issues)) updated[key] = value;
  }
  return updated;
}

nlohmann::json ParameterSchema::ToJson() const {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& spec : specs_) {
    nlohmann::json item = {{"name", spec.name},        {"kind", ToString(spec.kind)},
                           {"default", spec.default_value}, {"unit", spec.unit},
                           {"description", spec.description}, {"tunable", spec.tunable}};
    if (spec.minimum) {
      item["minimum"] = *spec.minimum;
      item["exclusive_minimum"] = spec.exclusive_minimum;
    }
    if (spec.maximum) {
      item["maximum"] = *spec.maximum;
      item["exclusive_maximum"] = spec.exclusive_maximum;
    }
    if (!spec.choices.empty()) item["choices"] = spec.choices;
    if (spec.length > 0) item["length"] = spec.length;
    out.push_back(std::move(item));
  }
  return out;
}

std::vector<double> ReadRealArray(const nlohmann::json& value) {
  std::vector<double> out;
  out.reserve(value.size());
  for (const auto& element : value) out.push_back(element.get<double>());
  return out;
}

std::vector<std::vector<double>> ReadTable(const nlohmann::json& value) {
  std::vector<std::vector<double>> out;
  out.reserve(value.size());
  for (const auto& row : value) out.push_back(ReadRealArray(row));
  return out;
}

}  // namespace wmrlab

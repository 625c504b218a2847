#pragma once
// Declared parameters. Every plant, controller, reference and disturbance declares its parameters
// once (name, kind, default, range, unit, one-line meaning); scenario validation, the catalog the
// dashboard builds its forms from, sweeps and tuning all read that one declaration.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/validation.h"

namespace wmrlab {

enum class ParameterKind {
  kReal,       // a finite number
  kInteger,    // a whole number (0.01 is not one; 2.0 is accepted as 2)
  kBoolean,
  kChoice,     // one string out of `choices`
  kString,
  kRealArray,  // array of finite numbers; `length` fixes its size when > 0
  kTable,      // array of rows, each an array of finite numbers (e.g. open-loop commands)
  kObject,     // nested object validated by the owner (e.g. a cascade's inner controller)
  kObjectArray,  // array of objects validated by the owner (e.g. a group's robots)
};

const char* ToString(ParameterKind kind);

struct ParameterSpec {
  std::string name;
  ParameterKind kind = ParameterKind::kReal;
  nlohmann::json default_value;  // null: required
  std::optional<double> minimum;  // for numbers and for every element of arrays and tables
  std::optional<double> maximum;
  bool exclusive_minimum = false;
  bool exclusive_maximum = false;
  std::string unit;         // SI unit, "" when dimensionless
  std::string description;  // one line
  std::vector<std::string> choices;  // kChoice only
  int length = 0;                    // kRealArray: required size when > 0
  bool tunable = false;              // may be changed while a run goes (live tuning)
};

// Fluent builders keep declarations one line each.
ParameterSpec Real(std::string name, double default_value, std::string unit, std::string description);
ParameterSpec Integer(std::string name, long long default_value, std::string description);
ParameterSpec Boolean(std::string name, bool default_value, std::string description);
ParameterSpec Choice(std::string name, std::string default_value, std::vector<std::string> choices,
                     std::string description);
ParameterSpec RealArray(std::string name, std::vector<double> default_value, int length, std::string unit,
                        std::string description);
ParameterSpec Table(std::string name, std::string description);
ParameterSpec Object(std::string name, std::string description, nlohmann::json default_value = nullptr);
ParameterSpec ObjectArray(std::string name, std::string description, nlohmann::json default_value = nullptr);

// Range modifiers, applied to a spec: Real(...) | Positive() style would need operators; plain
// functions read just as well: AtLeast(Real(...), 0).
ParameterSpec Positive(ParameterSpec spec);                      // > 0
ParameterSpec AtLeast(ParameterSpec spec, double minimum);       // >= minimum
ParameterSpec Between(ParameterSpec spec, double lo, double hi);  // lo <= value <= hi
ParameterSpec Tunable(ParameterSpec spec);

class ParameterSchema {
 public:
  ParameterSchema() = default;
  ParameterSchema(std::initializer_list<ParameterSpec> specs) : specs_(specs) {}
  explicit ParameterSchema(std::vector<ParameterSpec> specs) : specs_(std::move(specs)) {}

  const std::vector<ParameterSpec>& specs() const { return specs_; }
  const ParameterSpec* Find(const std::string& name) const;
  void Add(ParameterSpec spec) { specs_.push_back(std::move(spec)); }

  // Checks `params` (an object, or null for "all defaults") against the schema and returns it
  // with defaults filled in. Unknown keys, wrong types and out-of-range values are recorded in
  // `issues` under `pointer` (e.g. "/controller/params"); checking goes on after a problem so
  // that all of them are reported.
  nlohmann::json Resolve(const nlohmann::json& params, const std::string& pointer,
                         ValidationIssues& issues) const;

  // Live tuning: `changes` may name only tunable parameters; returns `current` with the changes
  // applied. Issues as for Resolve.
  nlohmann::json ApplyChanges(const nlohmann::json& current, const nlohmann::json& changes,
                              const std::string& pointer, ValidationIssues& issues) const;

  // The schema as JSON for the catalog: [{name, kind, default, minimum, maximum, unit, ...}].
  nlohmann::json ToJson() const;

 private:
  std::vector<ParameterSpec> specs_;
};

// Checks one value against one spec; records issues at `pointer`. Returns true when valid.
bool CheckParameterValue(const ParameterSpec& spec, const nlohmann::json& value, const std::string& pointer,
                         ValidationIssues& issues);

// Reads a checked kRealArray/kTable into vectors (the schema already guaranteed the shape).
std::vector<double> ReadRealArray(const nlohmann::json& value);
std::vector<std::vector<double>> ReadTable(const nlohmann::json& value);

}  // namespace wmrlab

#include "sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <sstream>
#include <utility>

#include "sim/text_field.h"

namespace wmrlab {

namespace {

using nlohmann::json;

std::string FormatNumber(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

std::string JoinKeys(const std::vector<std::string>& keys) {
  std::string list;
  for (const auto& key : keys) list += (list.empty() ? "" : ", ") + key;
  return list;
}

// Every key of `object` must be one of `known`; each stranger is one issue.
void CheckKnownKeys(const json& object, const std::string& pointer, const std::vector<std::string>& known,
                    ValidationIssues& issues) {
  for (const auto& [key, value] : object.items()) {
    if (std::find(known.begin(), known.end(), key) == known.end())
      issues.Add(pointer + "/" + PointerToken(key), "is not a known key (known: " + JoinKeys(known) + ")");
  }
}

// A finite JSON number (booleans and strings are not numbers; "3" stays a string).
bool IsFiniteNumber(const json& value) { return value.is_number() && std::isfinite(value.get<double>()); }


bool ReadSeed(const json& value, const std::string& field, std::uint64_t& target, ValidationIssues& issues) {
  const std::string rule = "must be an integer in [0, " + std::to_string(ScenarioLimits::kMaxSeed) + "]";
  // Type before value: 0.01 and "3" are not integers, -5 is not a seed. A float that is whole
  // (2.0) is accepted as the integer, as the parameter declarations do.
  // Parsed text gives non-negative integers as unsigned; JSON built in code may hold them signed.
  if (value.is_number_unsigned() || (value.is_number_integer() && value.get<std::int64_t>() >= 0)) {
    const auto seed = value.get<std::uint64_t>();
    if (seed > ScenarioLimits::kMaxSeed) {
      issues.Add(field, rule, &value);
      return false;
    }
    target = seed;
    return true;
  }
  if (value.is_number_float()) {
    const double number = value.get<double>();
    if (std::isfinite(number) && std::floor(number) == number && number >= 0 &&
        number <= static_cast<double>(ScenarioLimits::kMaxSeed)) {
      target = static_cast<std::uint64_t>(number);
      return true;
    }
  }
  issues.Add(field, rule, &value);
  return false;
}

// {"type", "params"} resolved by a registry, or an empty spec when unknown.
ComponentSpec ToComponent(const json& resolved) {
  ComponentSpec spec;
  if (!resolved.is_object()) return spec;
  spec.type = resolved.value("type", "");
  auto params = resolved.find("params");
  if (params != resolved.end() && params->is_object()) spec.params = *params;
  return spec;
}

// ---------------------------------------------------------------------------------------------
// The field table. One row per key: its name, its rule (as the messages say it), what it means,
// how a present value is read and checked, how the member is written back. The known-key list,
// ParseScenario, ToJson and DescribeScenarioFields all walk the same rows, so a field is added
// in one place. Defaults are the structs' member initialisers (what a row writes for Owner{}).

struct ReadContext {
  const ScenarioCatalog& catalog;
  ValidationIssues& issues;
  const Scenario& scenario;         // the rows read so far, for rules across fields
  std::set<std::string> rejected;   // pointers of keys that were present and bad

  bool Accepted(const std::string& pointer) const { return !rejected.contains(pointer); }
};

template <typename Owner>
struct Field {
  std::string key;
  std::string rule;
  std::string doc;
  // Reads the present `value` at `pointer` into `out`; false when it was rejected (the issues
  // are recorded).
  std::function<bool(const json& value, const std::string& pointer, Owner& out, ReadContext& context)> read;
  std::function<json(const Owner&)> write;
  // Set for a required key: records its absence.
  std::function<void(const std::string& pointer, ReadContext& context)> when_missing;
  // A rule across fields, run after this row unless it was rejected.
  std::function<void(const Owner& out, const std::string& pointer, ReadContext& context)> then;
  // The rows of a nested object, for DescribeScenarioFields.
  std::function<json()> describe_nested;
};

template <typename Owner>
std::vector<std::string> KeysOf(const std::vector<Field<Owner>>& fields) {
  std::vector<std::string> keys;
  for (const auto& field : fields) keys.push_back(field.key);
  return keys;
}

template <typename Owner>
void ReadFields(const std::vector<Field<Owner>>& fields, const json& object, const std::string& pointer, Owner& out,
                ReadContext& context) {
  CheckKnownKeys(object, pointer, KeysOf(fields), context.issues);
  for (const auto& field : fields) {
    const std::string field_pointer = pointer + "/" + field.key;
    bool accepted = true;
    if (auto it = object.find(field.key); it != object.end()) {
      accepted = field.read(*it, field_pointer, out, context);
    } else if (field.when_missing) {
      field.when_missing(field_pointer, context);
    }
    if (!accepted) context.rejected.insert(field_pointer);
    else if (field.then) field.then(out, field_pointer, context);
  }
}

template <typename Owner>
json WriteFields(const std::vector<Field<Owner>>& fields, const Owner& owner) {
  json out = json::object();
  for (const auto& field : fields) out[field.key] = field.write(owner);
  return out;
}

template <typename Owner>
json DescribeFields(const std::vector<Field<Owner>>& fields) {
  const Owner defaults{};
  json rows = json::array();
  for (const auto& field : fields) {
    json row = {{"key", field.key},
                {"rule", field.rule},
                {"default", field.when_missing ? json(nullptr) : field.write(defaults)},
                {"doc", field.doc}};
    if (field.describe_nested) row["fields"] = field.describe_nested();
    rows.push_back(std::move(row));
  }
  return rows;
}

// A finite number whose value satisfies `in_range`; `rule` reads e.g. "in [0, 1] s".
template <typename Owner>
Field<Owner> NumberField(std::string key, double Owner::*member, std::string rule, std::function<bool(double)> in_range,
                         std::string doc) {
  Field<Owner> field{std::move(key), rule, std::move(doc), nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [member, rule, in_range = std::move(in_range)](const json& value, const std::string& pointer,
                                                               Owner& out, ReadContext& context) {
    if (!IsFiniteNumber(value)) {
      context.issues.Add(pointer, "must be a number " + rule, &value);
      return false;
    }
    if (!in_range(value.get<double>())) {
      context.issues.Add(pointer, "must be " + rule, &value);
      return false;
    }
    out.*member = value.get<double>();
    return true;
  };
  field.write = [member](const Owner& owner) { return json(owner.*member); };
  return field;
}

Field<Scenario> TextField(std::string key, std::string Scenario::*member, std::size_t max_length, bool single_line,
                          std::string doc) {
  Field<Scenario> field{std::move(key),
                        "a string of at most " + std::to_string(max_length) + " characters" +
                            (single_line ? ", one line" : ""),
                        std::move(doc), nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [member, max_length, single_line](const json& value, const std::string& pointer, Scenario& out,
                                                 ReadContext& context) {
    return ReadText(value, pointer, max_length, single_line, out.*member, context.issues);
  };
  field.write = [member](const Scenario& scenario) { return json(scenario.*member); };
  return field;
}

// A nested object read by its own rows (unknown keys are errors there too).
template <typename Inner>
Field<Scenario> ObjectField(std::string key, Inner Scenario::*member, const std::vector<Field<Inner>>& rows,
                            std::string doc) {
  const std::string rule = "an object {" + JoinKeys(KeysOf(rows)) + "}";
  Field<Scenario> field{std::move(key), rule, std::move(doc), nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [member, &rows, rule](const json& value, const std::string& pointer, Scenario& out,
                                     ReadContext& context) {
    if (!value.is_object()) {
      context.issues.Add(pointer, "must be " + rule, &value);
      return false;
    }
    ReadFields(rows, value, pointer, out.*member, context);
    return true;
  };
  field.write = [member, &rows](const Scenario& scenario) { return WriteFields(rows, scenario.*member); };
  field.describe_nested = [&rows] { return DescribeFields(rows); };
  return field;
}

// A required {"type", "params"} resolved by `resolve` (a registry's ResolveSpec); its issues
// name the component's own keys, so the row itself is never "rejected".
using ComponentResolver = std::function<json(const json& spec, const std::string& pointer, ReadContext& context)>;

Field<Scenario> ComponentField(std::string key, ComponentSpec Scenario::*member, ComponentResolver resolve,
                               std::function<std::string(const ReadContext&)> required_message, std::string doc) {
  Field<Scenario> field{std::move(key), "{\"type\": a catalog name, \"params\": {...}}", std::move(doc),
                        nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [member, resolve = std::move(resolve)](const json& value, const std::string& pointer, Scenario& out,
                                                      ReadContext& context) {
    out.*member = ToComponent(resolve(value, pointer, context));
    return true;
  };
  field.write = [member](const Scenario& scenario) { return (scenario.*member).ToJson(); };
  field.when_missing = [required_message = std::move(required_message)](const std::string& pointer,
                                                                        ReadContext& context) {
    context.issues.Add(pointer, required_message(context));
  };
  return field;
}

// An array of at most `max_entries`, with its size message.
bool CheckArray(const json& value, const std::string& pointer, std::size_t max_entries, const std::string& shape,
                ValidationIssues& issues) {
  if (!value.is_array()) {
    issues.Add(pointer, "must be " + shape, &value);
    return false;
  }
  if (value.size() > max_entries) {
    issues.AddRendered(pointer, "must have at most " + std::to_string(max_entries) + " entries",
                       std::to_string(value.size()) + " entries");
    return false;
  }
  return true;
}

const auto kNonNegative = [](double v) { return v >= 0; };

const std::vector<Field<SensorNoiseSpec>>& SensorNoiseFields() {
  static const std::vector<Field<SensorNoiseSpec>> rows = {
      NumberField<SensorNoiseSpec>("position_std", &SensorNoiseSpec::position_std, ">= 0 m", kNonNegative,
                                   "standard deviation of the measured x and y"),
      NumberField<SensorNoiseSpec>("heading_std", &SensorNoiseSpec::heading_std, ">= 0 rad", kNonNegative,
                                   "standard deviation of the measured heading θ"),
      NumberField<SensorNoiseSpec>("velocity_std", &SensorNoiseSpec::velocity_std, ">= 0 (m/s or rad/s)",
                                   kNonNegative, "standard deviation of each measured velocity"),
  };
  return rows;
}

Field<RecordSpec> RecordRate() {
  Field<RecordSpec> rate = NumberField<RecordSpec>(
      "rate", &RecordSpec::rate, ">= 0 Hz (0 = one sample per control tick)", kNonNegative,
      "samples per simulated second; 0 = one per control tick");
  rate.read = [read_number = rate.read](const json& value, const std::string& pointer, RecordSpec& out,
                                        ReadContext& context) {
    if (!read_number(value, pointer, out, context)) return false;
    const double dt = context.scenario.dt;
    if (!context.Accepted("/dt") || out.rate <= 1.0 / dt) return true;
    // Recording faster than the integration step would repeat samples.
    context.issues.Add(pointer, "must be <= 1/dt = " + FormatNumber(1.0 / dt) + " Hz", &value);
    return false;
  };
  return rate;
}

Field<RecordSpec> RecordChannels() {
  Field<RecordSpec> field{"channels",
                          "an array of at most " + std::to_string(ScenarioLimits::kMaxRecordChannels) +
                              " distinct channel names",
                          "the channels to record (t always comes first); empty = every channel",
                          nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [](const json& value, const std::string& pointer, RecordSpec& out, ReadContext& context) {
    if (!CheckArray(value, pointer, ScenarioLimits::kMaxRecordChannels, "an array of channel names", context.issues))
      return false;
    std::set<std::string> seen;
    bool ok = true;
    for (std::size_t i = 0; i < value.size(); ++i) {
      const json& name = value[i];
      const std::string entry = pointer + "/" + std::to_string(i);
      if (!name.is_string() || name.get_ref<const std::string&>().empty()) {
        context.issues.Add(entry, "must be a channel name (a non-empty string)", &name);
        ok = false;
      } else if (!seen.insert(name.get<std::string>()).second) {
        context.issues.Add(entry, "repeats a channel listed before", &name);
        ok = false;
      } else {
        out.channels.push_back(name.get<std::string>());
      }
    }
    return ok;
  };
  field.write = [](const RecordSpec& record) { return json(record.channels); };
  return field;
}

const std::vector<Field<MetricOptions>>& MetricOptionFields() {
  static const std::vector<Field<MetricOptions>> rows = {
      NumberField<MetricOptions>(
          "start_time", &MetricOptions::start_time, "in [0, " + FormatNumber(ScenarioLimits::kMaxDuration) + "] s",
          [](double v) { return v >= 0 && v <= ScenarioLimits::kMaxDuration; },
          "> 0: every error channel also reports e_max, mean, s2 and rms over t >= start_time (under from_start)"),
      NumberField<MetricOptions>(
          "sample_period", &MetricOptions::sample_period, "in [0, 1] s", [](double v) { return v >= 0 && v <= 1; },
          "> 0: every error channel also reports the sums over samples of this period divided by the duration "
          "in seconds, Σe/T and Σe²/T (paper 003's reading of eqs. 21-22; under sample_sums)"),
  };
  return rows;
}

const std::vector<Field<RecordSpec>>& RecordFields() {
  static const std::vector<Field<RecordSpec>> rows = {RecordRate(), RecordChannels()};
  return rows;
}

Field<Scenario> DurationField() {
  return NumberField<Scenario>(
      "duration", &Scenario::duration, "in (0, " + FormatNumber(ScenarioLimits::kMaxDuration) + "] s",
      [](double v) { return v > 0 && v <= ScenarioLimits::kMaxDuration; }, "simulated seconds");
}

Field<Scenario> DtField() {
  Field<Scenario> dt = NumberField<Scenario>(
      "dt", &Scenario::dt,
      "in [" + FormatNumber(ScenarioLimits::kMinDt) + ", " + FormatNumber(ScenarioLimits::kMaxDt) + "] s",
      [](double v) { return v >= ScenarioLimits::kMinDt && v <= ScenarioLimits::kMaxDt; },
      "the fixed RK4 integration step");
  dt.then = [](const Scenario& out, const std::string&, ReadContext& context) {
    if (!context.Accepted("/duration") || out.duration / out.dt <= ScenarioLimits::kMaxSteps) return;
    context.issues.AddRendered("/duration",
                               "must be at most " + FormatNumber(ScenarioLimits::kMaxSteps) +
                                   " integration steps (duration / dt)",
                               FormatNumber(out.duration) + " s / " + FormatNumber(out.dt) + " s = " +
                                   FormatNumber(out.duration / out.dt) + " steps");
  };
  return dt;
}

Field<Scenario> SeedField() {
  Field<Scenario> field{"seed", "an integer in [0, " + std::to_string(ScenarioLimits::kMaxSeed) + "]",
                        "drives every noise stream of the run", nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [](const json& value, const std::string& pointer, Scenario& out, ReadContext& context) {
    return ReadSeed(value, pointer, out.seed, context.issues);
  };
  field.write = [](const Scenario& scenario) { return json(scenario.seed); };
  return field;
}

Field<Scenario> DisturbancesField() {
  Field<Scenario> field{"disturbances",
                        "an array of at most " + std::to_string(ScenarioLimits::kMaxDisturbances) +
                            " {\"type\", \"params\"} objects",
                        "forces, slips and pose-rate terms acting on the plant", nullptr, nullptr, nullptr,
                        nullptr, nullptr};
  field.read = [](const json& value, const std::string& pointer, Scenario& out, ReadContext& context) {
    if (!CheckArray(value, pointer, ScenarioLimits::kMaxDisturbances, "an array of {\"type\", \"params\"} objects",
                    context.issues))
      return false;
    for (std::size_t i = 0; i < value.size(); ++i)
      out.disturbances.push_back(ToComponent(
          context.catalog.disturbances.ResolveSpec(value[i], pointer + "/" + std::to_string(i), context.issues)));
    return true;
  };
  field.write = [](const Scenario& scenario) {
    json disturbances = json::array();
    for (const auto& d : scenario.disturbances) disturbances.push_back(d.ToJson());
    return disturbances;
  };
  return field;
}

Field<Scenario> SettlingBandsField() {
  const std::string entry_rule = "must be a finite number > 0 (m, or rad for theta_e)";
  Field<Scenario> field{"settling_bands",
                        "an array of at most " + std::to_string(ScenarioLimits::kMaxSettlingBands) +
                            " finite numbers > 0",
                        "the band |e| must stay within for settling_time, per error channel: x_e, y_e [m], "
                        "theta_e [rad], position_error [m], then the plant's tracking errors; a channel "
                        "past the end of the list gets 0.05",
                        nullptr, nullptr, nullptr, nullptr, nullptr};
  field.read = [entry_rule](const json& value, const std::string& pointer, Scenario& out, ReadContext& context) {
    if (!CheckArray(value, pointer, ScenarioLimits::kMaxSettlingBands, "an array of band widths > 0",
                    context.issues))
      return false;
    std::vector<double> bands;
    for (std::size_t i = 0; i < value.size(); ++i) {
      if (!IsFiniteNumber(value[i]) || !(value[i].get<double>() > 0)) {
        context.issues.Add(pointer + "/" + std::to_string(i), entry_rule, &value[i]);
        continue;
      }
      bands.push_back(value[i].get<double>());
    }
    if (bands.size() != value.size()) return false;
    out.settling_bands = std::move(bands);
    return true;
  };
  field.write = [](const Scenario& scenario) { return json(scenario.settling_bands); };
  return field;
}

// A component looked up in one of the catalog's registries, chosen by `registry_of`.
template <typename RegistryOf>
Field<Scenario> RegistryComponentField(std::string key, ComponentSpec Scenario::*member, RegistryOf registry_of,
                                       std::string doc) {
  return ComponentField(
      std::move(key), member,
      [registry_of](const json& spec, const std::string& pointer, ReadContext& context) {
        return registry_of(context.catalog).ResolveSpec(spec, pointer, context.issues);
      },
      [registry_of](const ReadContext& context) {
        return "is required: {\"type\": one of " + registry_of(context.catalog).Names() + ", \"params\": {...}}";
      },
      std::move(doc));
}

Field<Scenario> ControllerField() {
  // sim/ cannot see the controller registry: the catalog's callback resolves the spec.
  return ComponentField(
      "controller", &Scenario::controller,
      [](const json& spec, const std::string& pointer, ReadContext& context) -> json {
        if (context.catalog.resolve_controller) return context.catalog.resolve_controller(spec, pointer, context.issues);
        context.issues.Add(pointer, "cannot be checked: no controller registry was given");
        return nullptr;
      },
      [](const ReadContext&) { return std::string("is required: {\"type\": ..., \"params\": {...}}"); },
      "the control law and its parameters");
}

const std::vector<Field<Scenario>>& ScenarioFields() {
  static const std::vector<Field<Scenario>> rows = {
      TextField("name", &Scenario::name, ScenarioLimits::kMaxNameLength, true, "a short title"),
      TextField("description", &Scenario::description, ScenarioLimits::kMaxDescriptionLength, false,
                "free text, newlines allowed"),
      RegistryComponentField(
          "plant", &Scenario::plant, [](const ScenarioCatalog& c) -> const PlantCatalog& { return c.plants; },
          "the robot model and its parameters"),
      RegistryComponentField(
          "reference", &Scenario::reference,
          [](const ScenarioCatalog& c) -> const ReferenceCatalog& { return c.references; },
          "the trajectory to track"),
      ControllerField(),
      DisturbancesField(),
      ObjectField<SensorNoiseSpec>("sensor_noise", &Scenario::sensor_noise, SensorNoiseFields(),
                  "additive Gaussian noise on what the sensors report"),
      DurationField(),
      DtField(),
      SeedField(),
      NumberField<Scenario>(
          "realtime_factor", &Scenario::realtime_factor,
          "in [0, " + FormatNumber(ScenarioLimits::kMaxRealtimeFactor) + "] (0 = as fast as possible)",
          [](double v) { return v >= 0 && v <= ScenarioLimits::kMaxRealtimeFactor; },
          "simulated seconds per wall second"),
      ObjectField<RecordSpec>("record", &Scenario::record, RecordFields(), "what is recorded, and how often"),
      SettlingBandsField(),
      ObjectField<MetricOptions>("metric_options", &Scenario::metric_options, MetricOptionFields(),
                                 "a later start of the error statistics and the Σ/T reading of them"),
  };
  return rows;
}

}  // namespace

ValidationIssues ParseScenario(const json& root, const ScenarioCatalog& catalog, Scenario& out) {
  ValidationIssues issues;
  out = Scenario{};
  if (!root.is_object()) {
    issues.Add("", "a scenario must be a JSON object", &root);
    return issues;
  }
  ReadContext context{catalog, issues, out, {}};
  ReadFields(ScenarioFields(), root, "", out, context);
  return issues;
}

nlohmann::json ToJson(const Scenario& scenario) { return WriteFields(ScenarioFields(), scenario); }

nlohmann::json DescribeScenarioFields() { return DescribeFields(ScenarioFields()); }

}  // namespace wmrlab

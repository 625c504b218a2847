#include "sim/scenario.h"

#include <cmath>
#include <set>
#include <sstream>
#include <utility>

namespace wmrlab {

namespace {

using nlohmann::json;

std::string FormatNumber(double value) {
  std::ostringstream out;
  out.precision(12);
  out << value;
  return out.str();
}

// Every key of `object` must be one of `known`; each stranger is one issue.
void CheckKnownKeys(const json& object, const std::string& pointer, std::initializer_list<const char*> known,
                    ValidationIssues& issues) {
  std::string list;
  for (const char* key : known) list += (list.empty() ? "" : ", ") + std::string(key);
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (!found) issues.Add(pointer + "/" + PointerToken(key), "is not a known key (known: " + list + ")");
  }
}

// A finite JSON number (booleans and strings are not numbers; "3" stays a string).
bool IsFiniteNumber(const json& value) { return value.is_number() && std::isfinite(value.get<double>()); }

// Reads the optional number `key` of `object` into `target` when it satisfies `in_range`;
// otherwise records "must be <rule>" with the value (`rule` reads e.g. "in [0, 1] s").
// Returns false when the key was present and bad.
template <typename InRange>
bool ReadNumber(const json& object, const char* key, const std::string& pointer, const std::string& rule,
                InRange in_range, double& target, ValidationIssues& issues) {
  auto it = object.find(key);
  if (it == object.end()) return true;
  const std::string field = pointer + "/" + key;
  if (!IsFiniteNumber(*it)) {
    issues.Add(field, "must be a number " + rule, &*it);
    return false;
  }
  const double value = it->get<double>();
  if (!in_range(value)) {
    issues.Add(field, "must be " + rule, &*it);
    return false;
  }
  target = value;
  return true;
}

// Decodes UTF-8, counting code points and noting control characters. Returns false on an
// invalid sequence (overlong forms, surrogates and code points past U+10FFFF included).
struct TextScan {
  bool valid_utf8 = true;
  std::size_t code_points = 0;
  bool has_control = false;       // C0 (except tab, CR, LF), DEL or C1
  bool has_line_control = false;  // tab, CR or LF
};

TextScan ScanText(const std::string& text) {
  TextScan scan;
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned char lead = bytes[i];
    std::uint32_t code = 0;
    std::size_t length = 0;
    if (lead < 0x80) {
      code = lead;
      length = 1;
    } else if ((lead & 0xE0) == 0xC0) {
      code = lead & 0x1Fu;
      length = 2;
    } else if ((lead & 0xF0) == 0xE0) {
      code = lead & 0x0Fu;
      length = 3;
    } else if ((lead & 0xF8) == 0xF0) {
      code = lead & 0x07u;
      length = 4;
    } else {
      scan.valid_utf8 = false;
      return scan;
    }
    if (i + length > n) {
      scan.valid_utf8 = false;
      return scan;
    }
    for (std::size_t k = 1; k < length; ++k) {
      if ((bytes[i + k] & 0xC0) != 0x80) {
        scan.valid_utf8 = false;
        return scan;
      }
      code = (code << 6) | (bytes[i + k] & 0x3Fu);
    }
    static constexpr std::uint32_t kSmallest[] = {0, 0, 0x80, 0x800, 0x10000};
    if (code < kSmallest[length] || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) {
      scan.valid_utf8 = false;
      return scan;
    }
    if (code == '\t' || code == '\n' || code == '\r') scan.has_line_control = true;
    else if (code < 0x20 || code == 0x7F || (code >= 0x80 && code <= 0x9F)) scan.has_control = true;
    ++scan.code_points;
    i += length;
  }
  return scan;
}

// Checks a free-text field. `single_line` forbids tab, CR and LF as well.
void ReadText(const json& object, const char* key, const std::string& pointer, std::size_t max_length,
              bool single_line, std::string& target, ValidationIssues& issues) {
  auto it = object.find(key);
  if (it == object.end()) return;
  const std::string field = pointer + "/" + key;
  if (!it->is_string()) {
    issues.Add(field, "must be a string", &*it);
    return;
  }
  const auto& text = it->get_ref<const std::string&>();
  const TextScan scan = ScanText(text);
  bool ok = true;
  if (!scan.valid_utf8) {
    issues.Add(field, "must be valid UTF-8", &*it);
    ok = false;
  } else {
    if (scan.code_points > max_length) {
      issues.AddRendered(field, "must be at most " + std::to_string(max_length) + " characters",
                         std::to_string(scan.code_points) + " characters");
      ok = false;
    }
    if (scan.has_control || (single_line && scan.has_line_control)) {
      issues.Add(field,
                 single_line ? "must not contain control characters (tab, newline included)"
                             : "must not contain control characters other than tab and newline",
                 &*it);
      ok = false;
    }
  }
  if (ok) target = text;
}

void ReadSeed(const json& object, const std::string& pointer, std::uint64_t& target, ValidationIssues& issues) {
  auto it = object.find("seed");
  if (it == object.end()) return;
  const std::string rule = "must be an integer in [0, " + std::to_string(ScenarioLimits::kMaxSeed) + "]";
  const std::string field = pointer + "/seed";
  // Type before value: 0.01 and "3" are not integers, -5 is not a seed. A float that is whole
  // (2.0) is accepted as the integer, as the parameter declarations do.
  // Parsed text gives non-negative integers as unsigned; JSON built in code may hold them signed.
  if (it->is_number_unsigned() || (it->is_number_integer() && it->get<std::int64_t>() >= 0)) {
    const auto seed = it->get<std::uint64_t>();
    if (seed > ScenarioLimits::kMaxSeed) {
      issues.Add(field, rule, &*it);
      return;
    }
    target = seed;
    return;
  }
  if (it->is_number_float()) {
    const double value = it->get<double>();
    if (std::isfinite(value) && std::floor(value) == value && value >= 0 &&
        value <= static_cast<double>(ScenarioLimits::kMaxSeed)) {
      target = static_cast<std::uint64_t>(value);
      return;
    }
  }
  issues.Add(field, rule, &*it);
}

void ReadSensorNoise(const json& root, SensorNoiseSpec& out, ValidationIssues& issues) {
  auto it = root.find("sensor_noise");
  if (it == root.end()) return;
  const std::string pointer = "/sensor_noise";
  if (!it->is_object()) {
    issues.Add(pointer, "must be an object {position_std, heading_std, velocity_std}", &*it);
    return;
  }
  CheckKnownKeys(*it, pointer, {"position_std", "heading_std", "velocity_std"}, issues);
  const auto non_negative = [](double v) { return v >= 0; };
  ReadNumber(*it, "position_std", pointer, ">= 0 m", non_negative, out.position_std, issues);
  ReadNumber(*it, "heading_std", pointer, ">= 0 rad", non_negative, out.heading_std, issues);
  ReadNumber(*it, "velocity_std", pointer, ">= 0 (m/s or rad/s)", non_negative, out.velocity_std, issues);
}

void ReadRecord(const json& root, double dt, bool dt_valid, RecordSpec& out, ValidationIssues& issues) {
  auto it = root.find("record");
  if (it == root.end()) return;
  const std::string pointer = "/record";
  if (!it->is_object()) {
    issues.Add(pointer, "must be an object {rate, channels}", &*it);
    return;
  }
  CheckKnownKeys(*it, pointer, {"rate", "channels"}, issues);
  if (ReadNumber(*it, "rate", pointer, ">= 0 Hz (0 = one sample per control tick)",
                 [](double v) { return v >= 0; }, out.rate, issues) &&
      dt_valid && out.rate > 1.0 / dt) {
    // Recording faster than the integration step would repeat samples.
    issues.Add(pointer + "/rate", "must be <= 1/dt = " + FormatNumber(1.0 / dt) + " Hz", &it->at("rate"));
  }
  auto channels = it->find("channels");
  if (channels == it->end()) return;
  if (!channels->is_array()) {
    issues.Add(pointer + "/channels", "must be an array of channel names", &*channels);
    return;
  }
  if (channels->size() > ScenarioLimits::kMaxRecordChannels) {
    issues.AddRendered(pointer + "/channels",
                       "must have at most " + std::to_string(ScenarioLimits::kMaxRecordChannels) + " entries",
                       std::to_string(channels->size()) + " entries");
    return;
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < channels->size(); ++i) {
    const json& name = (*channels)[i];
    const std::string field = pointer + "/channels/" + std::to_string(i);
    if (!name.is_string() || name.get_ref<const std::string&>().empty()) {
      issues.Add(field, "must be a channel name (a non-empty string)", &name);
      continue;
    }
    if (!seen.insert(name.get<std::string>()).second) {
      issues.Add(field, "repeats a channel listed before", &name);
      continue;
    }
    out.channels.push_back(name.get<std::string>());
  }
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

template <typename RegistryType>
void ReadComponent(const json& root, const char* key, const RegistryType& registry, ComponentSpec& out,
                   ValidationIssues& issues) {
  const std::string pointer = std::string("/") + key;
  auto it = root.find(key);
  if (it == root.end()) {
    issues.Add(pointer, "is required: {\"type\": one of " + registry.Names() + ", \"params\": {...}}");
    return;
  }
  out = ToComponent(registry.ResolveSpec(*it, pointer, issues));
}

void ReadDisturbances(const json& root, const DisturbanceCatalog& registry, std::vector<ComponentSpec>& out,
                      ValidationIssues& issues) {
  auto it = root.find("disturbances");
  if (it == root.end()) return;
  const std::string pointer = "/disturbances";
  if (!it->is_array()) {
    issues.Add(pointer, "must be an array of {\"type\", \"params\"} objects", &*it);
    return;
  }
  if (it->size() > ScenarioLimits::kMaxDisturbances) {
    issues.AddRendered(pointer, "must have at most " + std::to_string(ScenarioLimits::kMaxDisturbances) + " entries",
                       std::to_string(it->size()) + " entries");
    return;
  }
  for (std::size_t i = 0; i < it->size(); ++i)
    out.push_back(ToComponent(registry.ResolveSpec((*it)[i], pointer + "/" + std::to_string(i), issues)));
}

}  // namespace

ValidationIssues ParseScenario(const json& root, const ScenarioCatalog& catalog, Scenario& out) {
  ValidationIssues issues;
  out = Scenario{};
  if (!root.is_object()) {
    issues.Add("", "a scenario must be a JSON object", &root);
    return issues;
  }
  CheckKnownKeys(root, "",
                 {"name", "description", "plant", "reference", "controller", "disturbances", "sensor_noise",
                  "duration", "dt", "seed", "realtime_factor", "record"},
                 issues);

  ReadText(root, "name", "", ScenarioLimits::kMaxNameLength, true, out.name, issues);
  ReadText(root, "description", "", ScenarioLimits::kMaxDescriptionLength, false, out.description, issues);

  ReadComponent(root, "plant", catalog.plants, out.plant, issues);
  ReadComponent(root, "reference", catalog.references, out.reference, issues);
  if (auto it = root.find("controller"); it == root.end()) {
    issues.Add("/controller", "is required: {\"type\": ..., \"params\": {...}}");
  } else if (catalog.resolve_controller) {
    out.controller = ToComponent(catalog.resolve_controller(*it, "/controller", issues));
  } else {
    issues.Add("/controller", "cannot be checked: no controller registry was given");
  }
  ReadDisturbances(root, catalog.disturbances, out.disturbances, issues);
  ReadSensorNoise(root, out.sensor_noise, issues);

  const bool duration_ok =
      ReadNumber(root, "duration", "", "in (0, " + FormatNumber(ScenarioLimits::kMaxDuration) + "] s",
                 [](double v) { return v > 0 && v <= ScenarioLimits::kMaxDuration; }, out.duration, issues);
  const bool dt_ok = ReadNumber(
      root, "dt", "",
      "in [" + FormatNumber(ScenarioLimits::kMinDt) + ", " + FormatNumber(ScenarioLimits::kMaxDt) + "] s",
      [](double v) { return v >= ScenarioLimits::kMinDt && v <= ScenarioLimits::kMaxDt; }, out.dt, issues);
  if (duration_ok && dt_ok && out.duration / out.dt > ScenarioLimits::kMaxSteps) {
    issues.AddRendered("/duration",
                       "must be at most " + FormatNumber(ScenarioLimits::kMaxSteps) +
                           " integration steps (duration / dt)",
                       FormatNumber(out.duration) + " s / " + FormatNumber(out.dt) + " s = " +
                           FormatNumber(out.duration / out.dt) + " steps");
  }
  ReadSeed(root, "", out.seed, issues);
  ReadNumber(root, "realtime_factor", "",
             "in [0, " + FormatNumber(ScenarioLimits::kMaxRealtimeFactor) + "] (0 = as fast as possible)",
             [](double v) { return v >= 0 && v <= ScenarioLimits::kMaxRealtimeFactor; }, out.realtime_factor,
             issues);
  ReadRecord(root, out.dt, dt_ok, out.record, issues);
  return issues;
}

nlohmann::json ToJson(const Scenario& scenario) {
  json disturbances = json::array();
  for (const auto& d : scenario.disturbances) disturbances.push_back(d.ToJson());
  return {
      {"name", scenario.name},
      {"description", scenario.description},
      {"plant", scenario.plant.ToJson()},
      {"reference", scenario.reference.ToJson()},
      {"controller", scenario.controller.ToJson()},
      {"disturbances", std::move(disturbances)},
      {"sensor_noise",
       {{"position_std", scenario.sensor_noise.position_std},
        {"heading_std", scenario.sensor_noise.heading_std},
        {"velocity_std", scenario.sensor_noise.velocity_std}}},
      {"duration", scenario.duration},
      {"dt", scenario.dt},
      {"seed", scenario.seed},
      {"realtime_factor", scenario.realtime_factor},
      {"record", {{"rate", scenario.record.rate}, {"channels", scenario.record.channels}}},
  };
}

}  // namespace wmrlab

#pragma once
// A Scenario is the whole configuration of one run, as a plain struct with in-class defaults.
// Its JSON form (the file a user writes, the body the server receives, what the store keeps):
//
//   {"name": "...", "description": "...",
//    "plant":      {"type": "unicycle", "params": {...}},
//    "reference":  {"type": "circle",   "params": {...}},
//    "controller": {"type": "kanayama", "params": {...}},
//    "disturbances": [{"type": "sine", "params": {...}}, ...],
//    "sensor_noise": {"position_std": 0, "heading_std": 0, "velocity_std": 0},
//    "duration": 30, "dt": 0.001, "seed": 1, "realtime_factor": 0,
//    "record": {"rate": 0, "channels": []}, "settling_bands": [0.05, 0.05, 0.05, 0.05]}
//
// plant, reference and controller are required; every other key has the default below.
// Each key is one row of the field table in sim/scenario.cc, which the known-key list, the
// reads with their rules and ToJson all come from; DescribeScenarioFields lists the rows.
// Parsing checks everything and lists every problem at once, each naming the JSON Pointer of the
// field, the rule and the value ("/duration: must be in (0, 86400] s, got -1"). Unknown keys are
// errors everywhere, and types are checked before any conversion. The caps keep one request
// from tying up a server: at most a day of simulated time, 2e8 integration steps, 64
// disturbances, 16 settling bands.
//
// sim/ cannot see controllers/, so the controller spec is resolved by a callback
// (controllers/assembly/simulation_builder.h supplies the controller registry's); the checks that need
// built objects (the controller's period against dt, record channel names against the
// simulation's channel layout) are made there too.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/catalog.h"
#include "sim/run_settings.h"
#include "sim/validation.h"

namespace wmrlab {

// A registry entry chosen by name with its parameters: {"type": ..., "params": {...}}. After
// parsing, `params` is the resolved object (every default filled in).
struct ComponentSpec {
  std::string type;
  nlohmann::json params = nlohmann::json::object();

  nlohmann::json ToJson() const { return {{"type", type}, {"params", params}}; }
  bool operator==(const ComponentSpec&) const = default;
};

struct SensorNoiseSpec {
  double position_std = 0.0;  // m, on x and y
  double heading_std = 0.0;   // rad, on θ
  double velocity_std = 0.0;  // m/s (rad/s) on each measured velocity
  bool operator==(const SensorNoiseSpec&) const = default;
};

// The run settings (duration, dt, seed, realtime_factor, record, settling_bands) are the
// RunSettings base, which the Simulation takes as they are.
struct Scenario : RunSettings {
  std::string name = "untitled";
  std::string description;
  ComponentSpec plant;
  ComponentSpec reference;
  ComponentSpec controller;
  std::vector<ComponentSpec> disturbances;
  SensorNoiseSpec sensor_noise;

  bool operator==(const Scenario&) const = default;
};

// Limits, shared with the server's documentation and the tests.
struct ScenarioLimits {
  static constexpr double kMaxDuration = 86400.0;  // s
  static constexpr double kMinDt = 1e-5;           // s
  static constexpr double kMaxDt = 0.1;            // s
  static constexpr double kMaxSteps = 2e8;         // duration / dt
  static constexpr double kMaxRealtimeFactor = 1000.0;
  static constexpr std::uint64_t kMaxSeed = std::uint64_t{1} << 53;  // exact in a double (JavaScript)
  static constexpr std::size_t kMaxNameLength = 200;          // characters (code points)
  static constexpr std::size_t kMaxDescriptionLength = 4000;  // characters (code points)
  static constexpr std::size_t kMaxDisturbances = 64;
  static constexpr std::size_t kMaxRecordChannels = 256;
  static constexpr std::size_t kMaxSettlingBands = 16;  // one per error channel
};

// Resolves {"type", "params"} of the controller at `pointer`, recording issues; returns the
// resolved {"type", "params"} or null when it could not (ControllerCatalog::ResolveSpec fits).
using ControllerSpecResolver =
    std::function<nlohmann::json(const nlohmann::json& spec, const std::string& pointer, ValidationIssues& issues)>;

// The registries a scenario's names are looked up in. Production code passes the built-in
// ones (Plants(), References(), Disturbances()); tests may pass registries of their own.
struct ScenarioCatalog {
  const PlantCatalog& plants;
  const ReferenceCatalog& references;
  const DisturbanceCatalog& disturbances;
  ControllerSpecResolver resolve_controller;
};

// Parses and validates `json` into `out`. Returns every issue found (empty = valid). `out` is
// filled as far as the input allowed; use it only when the result is empty.
ValidationIssues ParseScenario(const nlohmann::json& json, const ScenarioCatalog& catalog, Scenario& out);

// The canonical JSON form: every key present, components resolved, defaults filled, so that
// parsing it gives back an equal Scenario.
nlohmann::json ToJson(const Scenario& scenario);

// The field table as data, one entry per top-level key in table order:
// {"key", "rule", "default" (null for a required key), "doc"}; nested objects (sensor_noise,
// record) list their own keys under "fields". For documentation and tests.
nlohmann::json DescribeScenarioFields();

}  // namespace wmrlab

#pragma once
// What a tuning asks for (POST /api/tunings, docs/research-api.md): the base scenario (under
// server/scenarios/scenario_source.h's rules), the gains with their ranges, the objective's
// terms and seeds, the NLopt algorithm and the budget. ParseTuningSpec checks the whole
// document at once; TuningManager (server/research/tuning_manager.h) runs what it describes.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/scenarios/scenario_source.h"
#include "sim/validation.h"

namespace wmrlab {

struct TuningGain {
  std::string pointer;
  double min = 0, max = 0, initial = 0;
  bool integer = false;  // the declared parameter is an integer: trials round it
};

struct ObjectiveTerm {
  std::string metric;  // flattened pointer into the run's metrics, e.g. /errors/position/itae
  double weight = 1;
};

struct TuningSpec {
  std::string name = "tuning";
  nlohmann::json base_scenario;  // canonical
  std::uint64_t base_samples = 0;  // what a run of the base records (server/live/run_budget.h)
  std::optional<std::string> preset;
  std::vector<TuningGain> gains;
  std::vector<ObjectiveTerm> terms;
  std::vector<std::uint64_t> seeds;  // empty: the base scenario's seed
  std::string algorithm = "bobyqa";
  int max_trials = 50;
  double max_seconds = 0;  // 0: no limit
  std::uint64_t seed = 1;
  double penalty = 1e9;
};

// Parses and checks the document (every gain range must be accepted by the parameter's
// declared schema: the scenario with min and with max must validate). Throws ValidationError.
TuningSpec ParseTuningSpec(const nlohmann::json& document, const PresetLoader& presets);

// The NLopt algorithm names accepted in "algorithm".
const std::vector<std::string>& TuningAlgorithms();

// The scenario with each gain's value set ({"/pointer": value}).
nlohmann::json ScenarioWithGains(const nlohmann::json& base, const nlohmann::json& gains);

// A gain's value as the scenario takes it (rounded for an integer parameter).
nlohmann::json GainValue(const TuningGain& gain, double value);

}  // namespace wmrlab

#pragma once
// Automatic tuning (POST /api/tunings, docs/research-api.md): NLopt's derivative-free
// algorithms minimise an objective built from run metrics over declared gains, every trial one
// stored run per seed. Gains are optimised in normalised coordinates u in [0, 1]^n (gain = min +
// u (max - min)), so one initial step suits gains of any scale. Trial 0 always evaluates the base
// scenario's gains (the "defaults" an improvement is measured against); a point NLopt asks for
// twice is answered from memory. Deterministic for a given spec: the simulations are, the local
// algorithms are, and NLopt's random numbers (CRS) are seeded with the spec's seed.
//
// NLopt's loop blocks while a trial's runs execute on the RunManager's workers (as research
// runs; the seeds of one trial run in parallel), so a tuning needs a thread while it optimises:
// a fixed set of driver threads (kTuningDrivers) takes the tunings in the order they were
// started, and the others wait (stored as running, with no trial yet). The thread count never
// grows with the number of tunings; each active tuning, waiting or not, holds one of the
// RunManager's research slots (QueueFullError beyond). Cancel stops the trial's runs and ends the
// optimisation with the best found so far; a tuning still waiting ends at once.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/research_store.h"
#include "server/live/run_manager.h"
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

// Tunings that optimise at once (the driver threads).
inline constexpr int kTuningDrivers = 2;

class TuningManager {
 public:
  TuningManager(ResearchStore& research, RunManager& runs, PresetLoader presets, int drivers = kTuningDrivers);
  ~TuningManager();  // Shutdown()
  TuningManager(const TuningManager&) = delete;
  TuningManager& operator=(const TuningManager&) = delete;

  // Throws ValidationError, or QueueFullError when no research slot is free.
  std::int64_t Start(const nlohmann::json& document);
  bool Cancel(std::int64_t id);
  bool IsActive(std::int64_t id) const;
  bool WaitUntilEnded(std::int64_t id, double timeout_seconds) const;
  // The base scenario with the best gains found (nullopt: unknown tuning or no finished trial).
  std::optional<nlohmann::json> BestScenario(std::int64_t id);
  void Shutdown();

 private:
  struct Active {
    std::int64_t id = 0;
    TuningSpec spec;
    std::atomic<bool> cancelled{false};
    RunManager::ResearchSlot slot;
  };
  void DriverLoop();
  void Optimise(Active& tuning);
  // Runs every seed of one trial and waits for them; the objective, or nullopt if cancelled.
  struct TrialResult {
    double objective = 0;
    std::string status;
    std::vector<std::int64_t> run_ids;
  };
  std::optional<TrialResult> Evaluate(Active& tuning, const nlohmann::json& scenario_with_gains);
  void OnRunFinished(std::int64_t id, const std::string& status);

  ResearchStore& research_;
  RunManager& runs_;
  PresetLoader presets_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::map<std::int64_t, std::shared_ptr<Active>> active_;
  std::map<std::int64_t, std::string> finished_;  // watched run id -> status ("" = still running)
  std::deque<std::shared_ptr<Active>> waiting_;    // started, not yet taken by a driver
  bool stopping_ = false;
  std::vector<std::thread> drivers_;
};

// GET /api/tunings/{id}: the record with each trial's best_so_far, the best trial, the initial
// objective and the improvement 1 - best / initial.
nlohmann::json TuningJson(const TuningRecord& tuning, bool trials);

// The scenario with each gain's value set ({"/pointer": value}).
nlohmann::json ScenarioWithGains(const nlohmann::json& base, const nlohmann::json& gains);

}  // namespace wmrlab

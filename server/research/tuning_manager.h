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

#include "server/research/active_drives.h"
#include "server/storage/research_store.h"
#include "server/live/run_manager.h"
#include "server/research/tuning_spec.h"
#include "sim/validation.h"

namespace wmrlab {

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
  // Called once a tuning's end is recorded and it is no longer active; must not block.
  void AddEndedListener(DriveEndListeners::Listener listener) { ended_listeners_.Add(std::move(listener)); }
  // The base scenario with the best gains found (nullopt: unknown tuning or no finished trial).
  std::optional<nlohmann::json> BestScenario(std::int64_t id);
  void Shutdown();

 private:
  struct Active {
    std::int64_t id = 0;
    TuningSpec spec;
    std::atomic<bool> cancelled{false};
    int trials_started = 0;  // names the trial runs ("<name> #3 trial 5"); the driver thread only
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
  DriveEndListeners ended_listeners_;
  std::vector<std::thread> drivers_;
};

// GET /api/tunings/{id}: the record with each trial's best_so_far, the best trial, the initial
// objective and the improvement 1 - best / initial.
nlohmann::json TuningJson(const TuningRecord& tuning, bool trials);

}  // namespace wmrlab

#include "server/research/tuning_manager.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <nlopt.hpp>

#include "server/research/active_drives.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

nlopt::algorithm AlgorithmOf(const std::string& name) {
  if (name == "bobyqa") return nlopt::LN_BOBYQA;
  if (name == "cobyla") return nlopt::LN_COBYLA;
  if (name == "neldermead") return nlopt::LN_NELDERMEAD;
  if (name == "sbplx") return nlopt::LN_SBPLX;
  if (name == "direct") return nlopt::GN_DIRECT;
  if (name == "direct_l") return nlopt::GN_DIRECT_L;
  return nlopt::GN_CRS2_LM;  // "crs2"
}

}  // namespace

TuningManager::TuningManager(ResearchStore& research, RunManager& runs, PresetLoader presets, int drivers)
    : research_(research), runs_(runs), presets_(std::move(presets)) {
  runs_.AddFinishedListener([this](std::int64_t id, const std::string& status) { OnRunFinished(id, status); });
  for (int i = 0; i < std::max(1, drivers); ++i) drivers_.emplace_back([this] { DriverLoop(); });
}

TuningManager::~TuningManager() { Shutdown(); }

void TuningManager::OnRunFinished(std::int64_t id, const std::string& status) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = finished_.find(id);
    if (it == finished_.end()) return;
    it->second = status.empty() ? "unknown" : status;
  }
  changed_.notify_all();
}

std::int64_t TuningManager::Start(const json& document) {
  TuningSpec spec = ParseTuningSpec(document, presets_);
  runs_.CheckBudget(spec.base_samples, document["base"].contains("scenario") ? "/base/scenario" : "/base");  // 400 over_budget
  json stored = {{"request", document}, {"base_scenario", spec.base_scenario},
                 {"preset", spec.preset ? json(*spec.preset) : json(nullptr)}};
  auto tuning = std::make_shared<Active>();
  tuning->spec = std::move(spec);
  tuning->slot = runs_.AdmitResearch("tuning");  // QueueFullError: nothing stored
  tuning->id = research_.CreateTuning(tuning->spec.name, stored);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) throw std::runtime_error("the server is stopping");
    active_[tuning->id] = tuning;
    waiting_.push_back(tuning);
  }
  changed_.notify_all();
  return tuning->id;
}

void TuningManager::DriverLoop() {
  for (;;) {
    std::shared_ptr<Active> tuning;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stopping_ || !waiting_.empty(); });
      if (stopping_) return;  // Shutdown records the waiting tunings
      tuning = waiting_.front();
      waiting_.pop_front();
    }
    Optimise(*tuning);
    tuning->slot.Release();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!stopping_) active_.erase(tuning->id);
    }
    changed_.notify_all();
    ended_listeners_.Notify(tuning->id);  // during a stop, still in active_ until Shutdown clears it
  }
}

std::optional<TuningManager::TrialResult> TuningManager::Evaluate(Active& tuning, const json& scenario_with_gains) {
  const TuningSpec& spec = tuning.spec;
  std::vector<std::uint64_t> seeds = spec.seeds;
  if (seeds.empty()) seeds.push_back(scenario_with_gains.value("seed", std::uint64_t{1}));
  TrialResult result;
  const int trial = tuning.trials_started++;
  for (std::uint64_t seed : seeds) {
    json scenario = scenario_with_gains;
    scenario["seed"] = seed;
    RunManager::SubmitOptions options;
    options.preset = spec.preset;
    options.origin = RunOrigin::kResearch;
    options.name = spec.name + " #" + std::to_string(tuning.id) + " trial " + std::to_string(trial) +
                   (seeds.size() > 1 ? " seed=" + std::to_string(seed) : "");
    if (options.name->size() > 200) options.name->resize(200);
    options.tags = {"tuning:" + std::to_string(tuning.id)};
    std::lock_guard<std::mutex> lock(mutex_);  // watched before it can end
    const std::int64_t id = runs_.Submit(scenario, std::move(options)).id;
    finished_[id] = "";
    result.run_ids.push_back(id);
  }
  {
    std::unique_lock<std::mutex> lock(mutex_);
    bool stop_sent = false;
    for (;;) {
      bool all = true;
      for (std::int64_t id : result.run_ids) all = all && !finished_[id].empty();
      if (all) break;
      if ((tuning.cancelled || stopping_) && !stop_sent) {
        lock.unlock();
        for (std::int64_t id : result.run_ids) runs_.Stop(id);
        lock.lock();
        stop_sent = true;
      }
      changed_.wait_for(lock, std::chrono::milliseconds(100));
    }
    for (std::int64_t id : result.run_ids) finished_.erase(id);
  }
  if (tuning.cancelled || stopping_) return std::nullopt;

  double total = 0;
  result.status = "finished";
  for (std::int64_t id : result.run_ids) {
    auto run = research_.runs().GetRun(id);
    double value = spec.penalty;
    if (run && run->status == "finished" && run->metrics.is_object()) {
      const json flat = run->metrics.flatten();
      value = 0;
      for (const ObjectiveTerm& term : spec.terms) {
        if (!flat.contains(term.metric) || !flat[term.metric].is_number()) {
          value = spec.penalty;
          result.status = "metric " + term.metric + " missing or not finite";
          break;
        }
        value += term.weight * flat[term.metric].get<double>();
      }
    } else {
      result.status = run ? run->status : "run missing";
    }
    total += value;
  }
  result.objective = total / static_cast<double>(result.run_ids.size());
  return result;
}

void TuningManager::Optimise(Active& tuning) {
  const TuningSpec& spec = tuning.spec;
  const std::size_t n = spec.gains.size();
  const auto started = std::chrono::steady_clock::now();
  std::map<std::vector<double>, double> memo;  // normalised point -> objective
  int trials = 0;
  bool budget_hit = false;
  std::string failure;

  auto gains_of = [&](const std::vector<double>& u) {
    json gains = json::object();
    for (std::size_t i = 0; i < n; ++i) {
      const TuningGain& gain = spec.gains[i];
      gains[gain.pointer] = GainValue(gain, gain.min + std::clamp(u[i], 0.0, 1.0) * (gain.max - gain.min));
    }
    return gains;
  };
  auto evaluate = [&](const std::vector<double>& u) -> double {
    if (auto hit = memo.find(u); hit != memo.end()) return hit->second;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    if (trials >= spec.max_trials || (spec.max_seconds > 0 && elapsed >= spec.max_seconds)) {
      budget_hit = true;
      throw nlopt::forced_stop();
    }
    const json gains = gains_of(u);
    auto result = Evaluate(tuning, ScenarioWithGains(spec.base_scenario, gains));
    if (!result) throw nlopt::forced_stop();
    TrialRecord trial;
    trial.index = trials++;
    trial.gains = gains;
    trial.objective = std::isfinite(result->objective) ? std::optional<double>(result->objective) : std::nullopt;
    trial.status = result->status;
    trial.run_ids = result->run_ids;
    research_.AddTrial(tuning.id, trial);
    const double value = std::isfinite(result->objective) ? result->objective : spec.penalty;
    memo[u] = value;
    return value;
  };

  std::vector<double> u0(n);
  for (std::size_t i = 0; i < n; ++i)
    u0[i] = (spec.gains[i].initial - spec.gains[i].min) / (spec.gains[i].max - spec.gains[i].min);
  try {
    evaluate(u0);  // trial 0: the defaults
    if (trials < spec.max_trials) {
      nlopt::srand(spec.seed);
      nlopt::opt optimiser(AlgorithmOf(spec.algorithm), static_cast<unsigned>(n));
      optimiser.set_lower_bounds(std::vector<double>(n, 0.0));
      optimiser.set_upper_bounds(std::vector<double>(n, 1.0));
      optimiser.set_initial_step(0.1);
      optimiser.set_xtol_rel(1e-4);
      optimiser.set_maxeval(spec.max_trials + 1);  // the memo answers the repeated x0
      using Objective = std::function<double(const std::vector<double>&)>;
      Objective objective = evaluate;
      optimiser.set_min_objective(
          [](const std::vector<double>& x, std::vector<double>&, void* data) {
            return (*static_cast<Objective*>(data))(x);
          },
          &objective);
      double best = 0;
      std::vector<double> x = u0;
      optimiser.optimize(x, best);
    }
  } catch (const nlopt::forced_stop&) {
    // budget, cancel or shutdown: the trials so far stand
  } catch (const std::exception& e) {
    if (!budget_hit) failure = e.what();
  }
  std::string status = "finished", message = budget_hit ? "budget reached" : "converged";
  if (tuning.cancelled) {
    status = "cancelled";
    message = "cancelled after " + std::to_string(trials) + " trials";
  } else if (stopping_) {
    status = "interrupted";
    message = "the server stopped during the tuning";
  } else if (!failure.empty()) {
    status = "failed";
    message = failure;
  }
  try {
    research_.EndTuning(tuning.id, status, message);
  } catch (const std::exception&) {
    // the store is closing; its next open marks the tuning interrupted
  }
}

bool TuningManager::Cancel(std::int64_t id) {
  std::shared_ptr<Active> never_started;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = active_.find(id);
    if (it == active_.end()) return false;
    it->second->cancelled = true;
    // Still waiting for a driver: it ends now rather than when a driver comes free.
    if (auto waiting = std::find(waiting_.begin(), waiting_.end(), it->second); waiting != waiting_.end()) {
      never_started = it->second;
      waiting_.erase(waiting);
      active_.erase(it);
    }
  }
  if (never_started) {
    try {
      research_.EndTuning(id, "cancelled", "cancelled after 0 trials (before its first trial)");
    } catch (const std::exception&) {
      // the store is closing; its next open marks the tuning interrupted
    }
    never_started->slot.Release();
  }
  changed_.notify_all();
  if (never_started) ended_listeners_.Notify(id);
  return true;
}

bool TuningManager::IsActive(std::int64_t id) const { return IsActiveIn(mutex_, active_, id); }

bool TuningManager::WaitUntilEnded(std::int64_t id, double timeout_seconds) const {
  return WaitUntilGone(mutex_, changed_, active_, id, timeout_seconds);
}

std::optional<json> TuningManager::BestScenario(std::int64_t id) {
  auto tuning = research_.GetTuning(id);
  if (!tuning || !tuning->spec.is_object() || !tuning->spec.contains("base_scenario")) return std::nullopt;
  const TrialRecord* best = nullptr;
  for (const TrialRecord& trial : tuning->trials)
    if (trial.objective && (!best || *trial.objective < *best->objective)) best = &trial;
  if (!best) return std::nullopt;
  return ScenarioWithGains(tuning->spec["base_scenario"], best->gains);
}

void TuningManager::Shutdown() {
  std::deque<std::shared_ptr<Active>> never_started;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    never_started.swap(waiting_);
  }
  changed_.notify_all();
  // The optimising tunings see stopping_, stop their trial's runs and record themselves.
  for (auto& driver : drivers_)
    if (driver.joinable()) driver.join();
  drivers_.clear();
  for (const auto& tuning : never_started) {
    try {
      research_.EndTuning(tuning->id, "interrupted", "the server stopped before the tuning's first trial");
    } catch (const std::exception&) {
      // the store is closing; its next open marks the tuning interrupted
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    active_.clear();
  }
  changed_.notify_all();
  for (const auto& tuning : never_started) ended_listeners_.Notify(tuning->id);
}

json TuningJson(const TuningRecord& tuning, bool trials) {
  json list = json::array();
  std::optional<std::size_t> best;
  std::optional<double> best_value;
  for (std::size_t i = 0; i < tuning.trials.size(); ++i) {
    const TrialRecord& trial = tuning.trials[i];
    if (trial.objective && (!best_value || *trial.objective < *best_value)) {
      best_value = trial.objective;
      best = i;
    }
    if (trials)
      list.push_back({{"index", trial.index},
                      {"gains", trial.gains},
                      {"objective", trial.objective ? json(*trial.objective) : json(nullptr)},
                      {"status", trial.status},
                      {"run_ids", trial.run_ids},
                      {"best_so_far", best_value ? json(*best_value) : json(nullptr)}});
  }
  json out = DriveRecordJson(tuning, "tuning",
                             tuning.spec.is_object() && tuning.spec.contains("request") ? tuning.spec["request"] : tuning.spec);
  out["trial_count"] = tuning.trials.size();
  if (trials) out["trials"] = std::move(list);
  if (best) {
    const TrialRecord& trial = tuning.trials[*best];
    out["best"] = {{"index", trial.index}, {"gains", trial.gains}, {"objective", *trial.objective}, {"run_ids", trial.run_ids}};
  } else {
    out["best"] = nullptr;
  }
  const bool has_initial = !tuning.trials.empty() && tuning.trials.front().objective;
  out["initial"] = has_initial ? json{{"objective", *tuning.trials.front().objective}, {"gains", tuning.trials.front().gains}}
                               : json(nullptr);
  out["improvement"] = has_initial && best_value && *tuning.trials.front().objective != 0
                           ? json(1.0 - *best_value / *tuning.trials.front().objective)
                           : json(nullptr);
  return out;
}

}  // namespace wmrlab

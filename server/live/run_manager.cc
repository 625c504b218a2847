#include "server/live/run_manager.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <sstream>

#include "controllers/assembly/simulation_builder.h"
#include "server/common/json_response.h"
#include "server/common/version.h"
#include "server/live/external_commands.h"
#include "server/live/run_budget.h"
#include "server/storage/manifest.h"
#include "sim/simulator.h"

namespace wmrlab {
namespace {

// What a run stopped by the server (not by a user) ends as: the status and message the
// watchdog set, read under the run's mutex.
struct ServerStop {
  std::mutex& mutex;
  const std::optional<RunStatus>& status;
  const std::string& message;
};

// Forwards to the store and the broadcaster; when the server is going down, a run ended by
// that stop is recorded as interrupted rather than stopped (nobody asked for it), and a run the
// server stopped for a budget as what that budget says (timeout, storage_full). The run's end
// is committed before the viewers hear of it: a page that reads GET /api/runs/{id} on the
// final frame finds the run ended, with its metrics.
class RunSinks : public SampleSink {
 public:
  RunSinks(StoreSink& store, StoreWriter& writer, RunBroadcaster& broadcaster, const bool& shutting_down,
           std::mutex& shutdown_mutex, std::string& final_status, ServerStop server_stop)
      : store_(store),
        writer_(writer),
        broadcaster_(broadcaster),
        shutting_down_(shutting_down),
        shutdown_mutex_(shutdown_mutex),
        final_status_(final_status),
        server_stop_(server_stop) {}
  void OnStart(const ChannelLayout& layout) override {
    store_.OnStart(layout);
    broadcaster_.OnStart(layout);
  }
  void OnSample(const Sample& sample) override {
    store_.OnSample(sample);
    broadcaster_.OnSample(sample);
  }
  void OnEvent(const RunEvent& event) override {
    store_.OnEvent(event);
    broadcaster_.OnEvent(event);
  }
  void OnFinish(const RunOutcome& outcome) override {
    RunOutcome recorded = outcome;
    bool interrupted = false;
    {
      std::lock_guard<std::mutex> lock(shutdown_mutex_);
      interrupted = shutting_down_;
    }
    if (interrupted && outcome.status == RunStatus::kStopped) {
      recorded.status = RunStatus::kInterrupted;
      recorded.message = "the server stopped during the run";
    } else if (outcome.status == RunStatus::kStopped) {
      std::lock_guard<std::mutex> lock(server_stop_.mutex);
      if (server_stop_.status) {
        recorded.status = *server_stop_.status;
        recorded.message = server_stop_.message;
      }
    }
    final_status_ = ToString(recorded.status);
    store_.OnFinish(recorded);
    // Waits for the writer thread (a finish is committed at once), not for SQLite work here.
    writer_.Flush();
    broadcaster_.OnFinish(recorded);
  }

 private:
  StoreSink& store_;
  StoreWriter& writer_;
  RunBroadcaster& broadcaster_;
  const bool& shutting_down_;
  std::mutex& shutdown_mutex_;
  std::string& final_status_;
  ServerStop server_stop_;
};

}  // namespace

RunManager::RunManager(Store& store, StoreWriter& writer, RunManagerOptions options)
    : store_(store), writer_(writer), options_(options) {
  int workers = options.workers;
  if (workers <= 0) workers = static_cast<int>(std::thread::hardware_concurrency());
  if (workers <= 0) workers = 1;
  research_workers_ = static_cast<std::size_t>(workers);
  // One thread more than the workers asked for, which only interactive runs may take: a batch
  // keeps every worker it was promised and a run started by hand still starts at once.
  const int threads = workers + (options.keep_worker_for_interactive ? 1 : 0);
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { WorkerLoop(); });
  watchdog_ = std::thread([this] { WatchdogLoop(); });
}

void RunManager::CheckBudget(const PreparedRun& run, const std::string& at) const {
  CheckSampleBudget(run, options_.max_samples_per_run, at);
}

void RunManager::CheckBudget(std::uint64_t samples, const std::string& at) const {
  CheckSampleBudget(samples, options_.max_samples_per_run, at);
}

void RunManager::CheckRoom(const PreparedRun& run) const {
  CheckBudget(run);
  if (const std::int64_t cap = store_.max_bytes(); cap > 0) {
    // A lower bound of what the run adds to the store (t and at least one more channel, 8 bytes
    // each), so that a run refused here could not have fit; the real size is checked as it runs.
    const std::uint64_t channels = std::max<std::size_t>(2, run.scenario.record.channels.size());
    const std::uint64_t adds = RecordedSamples(run) * channels * sizeof(double);
    const std::int64_t holds = store_.last_size();
    if (static_cast<double>(holds) + static_cast<double>(adds) > static_cast<double>(cap))
      throw ApiError(http::status::bad_request, "over_budget",
                     "the run would add at least " + GroupedNumber(adds) + " bytes to the store, which holds " +
                         GroupedNumber(static_cast<std::uint64_t>(std::max<std::int64_t>(holds, 0))) +
                         " of its cap of " + GroupedNumber(static_cast<std::uint64_t>(cap)) +
                         " bytes (--max-store-bytes)",
                     "/duration", "shorten /duration, record less often (/record/rate) or fewer channels (/record/channels)");
  }
  // Batches and tunings submit here too, without passing the HTTP guard (server/api/writable_store.h).
  if (auto refusal = store_.WriteRefusal())
    throw ApiError(http::status::insufficient_storage, "storage_full", *refusal, std::nullopt, "GET /api/health shows the store's state");
}

void RunManager::StopFor(ActiveRun& run, RunStatus status, const std::string& message) {
  std::lock_guard<std::mutex> lock(run.mutex);
  if (run.ended || run.stop_requested || !run.simulation) return;
  run.stop_requested = true;
  run.stop_status = status;
  run.stop_message = message;
  run.simulation->RequestStop();
  if (run.store_sink) run.store_sink->Cancel();
}

void RunManager::WatchdogLoop() {
  std::unique_lock<std::mutex> lock(watchdog_mutex_);
  while (!watchdog_wake_.wait_for(lock, kWatchdogPeriod, [this] { return watchdog_stopping_; })) {
    lock.unlock();
    // Probing here (at most every kProbeInterval) lets a full store recover with no request.
    const std::optional<std::string> refusal = store_.WriteRefusal();
    std::vector<std::shared_ptr<ActiveRun>> running;
    {
      std::lock_guard<std::mutex> runs_lock(mutex_);
      for (const auto& [id, run] : active_) running.push_back(run);
    }
    const auto now = std::chrono::steady_clock::now();
    const double limit = options_.run_time_limit_seconds;
    for (const auto& run : running) {
      bool started = false;
      std::chrono::steady_clock::time_point started_at;
      {
        std::lock_guard<std::mutex> run_lock(run->mutex);
        started = run->simulation != nullptr;
        started_at = run->started_at;
      }
      if (!started) continue;
      if (refusal) {
        StopFor(*run, RunStatus::kStorageFull, "stopped: " + *refusal);
      } else if (limit > 0 && std::chrono::duration<double>(now - started_at).count() >= limit) {
        std::ostringstream text;
        text << "stopped after the wall-clock limit of " << limit << " s per run (--run-time-limit)";
        StopFor(*run, RunStatus::kTimeout, text.str());
      }
    }
    lock.lock();
  }
}

RunManager::~RunManager() { Shutdown(); }

RunManager::Submitted RunManager::Submit(const nlohmann::json& scenario_json, std::optional<std::string> preset) {
  SubmitOptions options;
  options.preset = std::move(preset);
  return Submit(scenario_json, std::move(options));
}

PreparedRun RunManager::Prepare(const nlohmann::json& scenario) const {
  PreparedRun run = options_.catalogs ? PrepareRun(scenario, *options_.catalogs) : PrepareRun(scenario);
  CheckControllerCommand(run);
  return run;
}

namespace {
ExternalCommands CommandsOf(const RunManagerOptions& options) {
  return {options.controller_commands, options.controller_command};
}
}  // namespace

void RunManager::CheckControllerCommand(const PreparedRun& run) const { CommandsOf(options_).Check(run.scenario); }

void RunManager::BindExternalController(ActiveRun& run, Simulation& simulation) const {
  CommandsOf(options_).Bind(simulation, run.id, run.external_scenario, run.mailbox);
}

RunManager::Submitted RunManager::Submit(const nlohmann::json& scenario_json, SubmitOptions options) {
  return Submit(Prepare(scenario_json), std::move(options));  // throws ValidationError with every issue
}

RunManager::Submitted RunManager::Submit(PreparedRun prepared, SubmitOptions options) {
  CheckRoom(prepared);  // 400 over_budget, 507 storage_full
  CheckControllerCommand(prepared);
  // Validated against the built controller now, so a bad replay is a 400, not a failed run;
  // scheduled in the very Simulation that will run.
  if (!options.scheduled_changes.empty())
    prepared.simulation->ScheduleParameterChanges(options.scheduled_changes).ThrowIfAny();
  auto run = std::make_shared<ActiveRun>();
  NewRun record;
  record.name = options.name ? std::move(*options.name) : prepared.scenario.name;
  record.tags = std::move(options.tags);
  record.note = std::move(options.note);
  record.preset = std::move(options.preset);
  record.controller = prepared.scenario.controller.type;
  record.scenario = std::move(prepared.canonical);
  record.code_version = CodeVersion();
  const nlohmann::json manifest = BuildManifest(record.scenario, options.replayed_from, options.scheduled_changes.size());

  run->origin = options.origin;
  if (prepared.scenario.controller.type == "external") {
    run->external_scenario = record.scenario;
    if (CommandsOf(options_).ConnectsOverWebSocket(prepared.scenario))
      run->mailbox = std::make_shared<ControllerMailbox>();
  }

  std::lock_guard<std::mutex> lock(mutex_);
  if (shutting_down_) throw std::runtime_error("the server is stopping");
  const bool interactive = run->origin == RunOrigin::kInteractive;
  // Checked before the run is recorded: a refused run leaves nothing in the store.
  if (interactive && interactive_queue_.size() >= options_.max_queued_runs)
    throw QueueFullError("the run queue is full: " + std::to_string(interactive_queue_.size()) +
                             " runs are waiting for a worker (the cap, --max-queued-runs, is " +
                             std::to_string(options_.max_queued_runs) + ")",
                         RetryAfterLocked(interactive_queue_.size(), threads_.size()));
  run->id = store_.CreateRun(record, manifest);
  run->prepared = std::move(prepared.simulation);
  run->broadcaster = std::make_shared<RunBroadcaster>(run->id);
  // A worker takes the run at once when one is idle and nothing queued comes before it.
  const std::size_t idle = static_cast<std::size_t>(idle_workers_);
  const bool free_worker =
      interactive ? idle > interactive_queue_.size()
                  : idle > interactive_queue_.size() + research_queue_.size() &&
                        running_research_ + research_queue_.size() < ResearchWorkerLimit();
  (interactive ? interactive_queue_ : research_queue_).push_back(run);
  active_[run->id] = run;
  // Every idle worker rechecks: one woken for a research run it may not take must not swallow
  // the wake-up another worker needed.
  wake_.notify_all();
  return {run->id, free_worker ? "running" : "queued"};
}

std::size_t RunManager::ResearchWorkerLimit() const { return research_workers_; }

std::shared_ptr<RunManager::ActiveRun> RunManager::TakeNextLocked() {
  std::shared_ptr<ActiveRun> run;
  if (!interactive_queue_.empty()) {
    run = interactive_queue_.front();
    interactive_queue_.pop_front();
  } else if (!research_queue_.empty() && running_research_ < ResearchWorkerLimit()) {
    run = research_queue_.front();
    research_queue_.pop_front();
    ++running_research_;
  }
  return run;
}

int RunManager::RetryAfterLocked(std::size_t waiting, std::size_t parallel) const {
  // Without a finished run to go by, guess a second per run ahead.
  const double per_run = mean_run_seconds_ > 0 ? mean_run_seconds_ : 1.0;
  const double seconds = per_run * static_cast<double>(waiting + 1) / static_cast<double>(std::max<std::size_t>(parallel, 1));
  return static_cast<int>(std::clamp(std::ceil(seconds), 1.0, 3600.0));
}

void RunManager::ResearchSlot::Release() {
  if (!owner_) return;
  {
    std::lock_guard<std::mutex> lock(owner_->mutex_);
    --owner_->active_research_;
  }
  owner_ = nullptr;
}

RunManager::ResearchSlot RunManager::AdmitResearch(const std::string& what) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (shutting_down_) throw std::runtime_error("the server is stopping");
  if (active_research_ >= options_.max_active_research)
    throw QueueFullError("no room for another " + what + ": " + std::to_string(active_research_) +
                             " batches and tunings are active (the cap is " +
                             std::to_string(options_.max_active_research) + ")",
                         RetryAfterLocked(research_queue_.size() + running_research_, ResearchWorkerLimit()));
  ++active_research_;
  return ResearchSlot(this);
}

void RunManager::WorkerLoop() {
  for (;;) {
    std::shared_ptr<ActiveRun> run;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ++idle_workers_;
      wake_.wait(lock, [&] { return shutting_down_ || (run = TakeNextLocked()) != nullptr; });
      --idle_workers_;
      if (shutting_down_) return;  // nothing was taken then; Shutdown records the queued runs
    }
    const auto started = std::chrono::steady_clock::now();
    Execute(run);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    {
      std::lock_guard<std::mutex> run_lock(run->mutex);
      run->simulation = nullptr;
      run->ended = true;
    }
    // The store has the outcome (RunSinks::OnFinish waited for its commit), so a viewer that
    // no longer finds the broadcaster finds the ended run in the store.
    {
      std::lock_guard<std::mutex> lock(mutex_);
      active_.erase(run->id);
      if (run->origin == RunOrigin::kResearch) {
        --running_research_;
        wake_.notify_all();  // a worker held back by the research limit may take the next member
      }
      // For Retry-After only: a rough mean that follows the recent runs.
      mean_run_seconds_ = mean_run_seconds_ > 0 ? 0.8 * mean_run_seconds_ + 0.2 * seconds : seconds;
    }
    NotifyFinished(run->id, run->final_status);
  }
}

void RunManager::AddFinishedListener(FinishedListener listener) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  listeners_.push_back(std::move(listener));
}

void RunManager::NotifyFinished(std::int64_t id, const std::string& status) {
  std::vector<FinishedListener> listeners;
  {
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    listeners = listeners_;
  }
  for (const auto& listener : listeners) listener(id, status);
}

void RunManager::Execute(const std::shared_ptr<ActiveRun>& run) {
  StoreSink store_sink(writer_, run->id);
  RunSinks sinks(store_sink, writer_, *run->broadcaster, shutting_down_, mutex_, run->final_status,
                 ServerStop{run->mutex, run->stop_status, run->stop_message});
  if (auto refusal = store_.WriteRefusal(/*probe=*/false)) {
    // Queued before the store refused writes: it would only lose its samples.
    RunOutcome outcome;
    outcome.status = RunStatus::kStorageFull;
    outcome.message = "not started: " + *refusal;
    sinks.OnStart(ChannelLayout{});
    sinks.OnFinish(outcome);
    if (run->mailbox) run->mailbox->Close();
    return;
  }
  // Destroyed here, on the worker, when the run has ended.
  const std::unique_ptr<Simulation> simulation = std::move(run->prepared);
  BindExternalController(*run, *simulation);
  {
    std::lock_guard<std::mutex> lock(run->mutex);
    run->simulation = simulation.get();
    run->store_sink = &store_sink;
    run->started_at = std::chrono::steady_clock::now();
    if (run->stop_requested) {
      simulation->RequestStop();
      store_sink.Cancel();
    }
  }
  SampleSink* const sink_list[] = {&sinks};
  try {
    simulation->Run(sink_list);
  } catch (const std::exception& e) {
    RunOutcome outcome;
    outcome.status = RunStatus::kControllerFailed;
    outcome.message = std::string("the run failed: ") + e.what();
    outcome.end_time = simulation->progress_time();
    sinks.OnFinish(outcome);
  }
  if (run->mailbox) run->mailbox->Close();
  std::lock_guard<std::mutex> lock(run->mutex);
  run->simulation = nullptr;
  run->store_sink = nullptr;
}

std::shared_ptr<ControllerMailbox> RunManager::ControllerMailboxFor(std::int64_t id) const {
  auto run = Find(id);
  if (!run) return nullptr;
  std::lock_guard<std::mutex> lock(run->mutex);
  return run->ended ? nullptr : run->mailbox;
}

std::shared_ptr<RunManager::ActiveRun> RunManager::Find(std::int64_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = active_.find(id);
  return it == active_.end() ? nullptr : it->second;
}

bool RunManager::Stop(std::int64_t id) {
  auto run = Find(id);
  if (!run) return false;
  std::lock_guard<std::mutex> lock(run->mutex);
  if (run->ended) return false;
  run->stop_requested = true;
  if (run->simulation) run->simulation->RequestStop();
  if (run->store_sink) run->store_sink->Cancel();
  return true;
}

RunManager::ChangeOutcome RunManager::ChangeParameters(std::int64_t id, const nlohmann::json& params) {
  ChangeOutcome outcome;
  auto run = Find(id);
  if (!run) return outcome;
  std::lock_guard<std::mutex> lock(run->mutex);
  if (run->ended) return outcome;  // kNotActive
  if (!run->simulation) {
    outcome.result = ChangeResult::kNotStarted;
    return outcome;
  }
  outcome.issues = run->simulation->RequestParameterChange(params);
  outcome.result = outcome.issues.empty() ? ChangeResult::kAccepted : ChangeResult::kRejected;
  return outcome;
}

std::shared_ptr<RunBroadcaster> RunManager::Broadcaster(std::int64_t id) const {
  auto run = Find(id);
  return run ? run->broadcaster : nullptr;
}

bool RunManager::IsActive(std::int64_t id) const { return Find(id) != nullptr; }

std::vector<std::int64_t> RunManager::ActiveIds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::int64_t> ids;
  ids.reserve(active_.size());
  for (const auto& [id, run] : active_) ids.push_back(id);
  return ids;
}

std::size_t RunManager::active_count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return active_.size();
}

void RunManager::Shutdown() {
  std::deque<std::shared_ptr<ActiveRun>> never_started;
  std::vector<std::shared_ptr<ActiveRun>> running;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (shutting_down_ && threads_.empty()) return;
    shutting_down_ = true;
    // In the order they would have started.
    never_started.swap(interactive_queue_);
    never_started.insert(never_started.end(), research_queue_.begin(), research_queue_.end());
    research_queue_.clear();
    {
      std::lock_guard<std::mutex> watchdog_lock(watchdog_mutex_);
      watchdog_stopping_ = true;
    }
    watchdog_wake_.notify_all();
    for (const auto& [id, run] : active_) running.push_back(run);
    wake_.notify_all();
  }
  for (const auto& run : running) {
    std::lock_guard<std::mutex> lock(run->mutex);
    run->stop_requested = true;
    if (run->simulation) run->simulation->RequestStop();
    if (run->store_sink) run->store_sink->Cancel();
  }
  for (auto& thread : threads_)
    if (thread.joinable()) thread.join();
  threads_.clear();
  if (watchdog_.joinable()) watchdog_.join();
  RunOutcome interrupted;
  interrupted.status = RunStatus::kInterrupted;
  interrupted.message = "the server stopped before the run started";
  for (const auto& run : never_started) writer_.RunFinished(run->id, interrupted);
  // Committed before the viewers hear of it, as for a run that ran.
  writer_.Flush();
  for (const auto& run : never_started) {
    run->broadcaster->OnFinish(interrupted);
    if (run->mailbox) run->mailbox->Close();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    active_.clear();
  }
  for (const auto& run : never_started) NotifyFinished(run->id, ToString(RunStatus::kInterrupted));
}

}  // namespace wmrlab

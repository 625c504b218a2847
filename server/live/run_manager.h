#pragma once
// Runs scenarios submitted to the server. Submit prepares the run at once (PrepareRun in
// controllers/assembly/simulation_builder.h: every problem reported then, never later, and the
// Simulation built, on the caller's thread: the HTTP request pool, a batch's driver, never an
// I/O thread), records it as queued in the store and queues it; `workers` threads (default: as
// many as cores) each take the next queued run and run the Simulation it was prepared with.
// Nothing is parsed or built again; a queued run holds its built Simulation, whose worker pools
// start no thread before the run does. Each run has two sinks: the store's StoreSink (samples,
// events, metrics, status go to the one StoreWriter thread) and the run's RunBroadcaster
// (frames to its WebSocket viewers). The broadcaster's final frame goes out only once the store
// has committed the run's end, so a viewer told "finished" finds the run finished, with its
// metrics, in the store. The worker threads touch neither SQLite nor sockets; the I/O threads
// call Stop, ChangeParameters and Broadcaster, none of which waits for a simulation.
//
// Two queues, so that a sweep never delays the person at the dashboard: interactive runs
// (POST /api/runs, rerun, apply) and research runs (members of batches and trials of tunings).
// A free worker always takes an interactive run first; research runs use at most `workers`
// threads, and one more thread is kept for interactive runs, so one is always free. At most
// max_queued_runs interactive runs wait (beyond: QueueFullError, HTTP 429); research runs are
// bounded by their drivers instead (AdmitResearch caps the active batches and tunings, and each
// keeps only a few members submitted at once).
//
// Shutdown stops every running run within one integration step and records it, with every
// run still queued, as `interrupted`.
//
// Budgets: Submit refuses (400 over_budget) a scenario that would record more than
// max_samples_per_run samples (server/live/run_budget.h). A watchdog thread, waking every
// kWatchdogPeriod, ends a run that has run longer than run_time_limit wall seconds as
// `timeout`, and every running run as `storage_full` while the store refuses writes (a full
// disk, or at its size cap: Store::WriteRefusal, which the watchdog also probes, so that the
// store recovers without waiting for a request). A queued run that starts while the store
// refuses writes ends `storage_full` at once.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "server/live/broadcaster.h"
#include "server/live/controller_mailbox.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "sim/scenario.h"
#include "sim/simulator.h"
#include "sim/validation.h"

namespace wmrlab {


struct RunManagerOptions {
  int workers = 0;  // 0: std::thread::hardware_concurrency() (at least 1)
  // Interactive runs waiting for a worker (those running do not count); beyond: QueueFullError.
  std::size_t max_queued_runs = 1000;
  // Batches and tunings active at once (AdmitResearch).
  std::size_t max_active_research = 16;
  // One worker thread beyond `workers` that only interactive runs take, so that research runs
  // use all `workers` and an interactive run never waits behind them. Off for `wmrlab batch`,
  // where there are no interactive runs to keep it for.
  bool keep_worker_for_interactive = true;
  std::uint64_t max_samples_per_run = 20'000'000;  // 0 = no limit (--max-samples-per-run)
  double run_time_limit_seconds = 3600;            // wall-clock s per run; 0 = none (--run-time-limit)
  // What scenarios are prepared with; null: BuiltInCatalogs(). Must outlive the manager.
  const SimulationCatalogs* catalogs = nullptr;
  // External controllers (controllers/external): the commands the operator allowed by NAME
  // (serve --allow-controller-command NAME=CMD), which a scenario's /controller/params/command
  // may name; and, when not empty, the one command line every external run starts instead
  // (`wmrlab batch --controller-cmd`). An external run with neither waits for its controller on
  // /ws/runs/{id}/control (ControllerMailboxFor). Each run starts its own process.
  std::map<std::string, std::string> controller_commands = {};
  std::string controller_command = {};
};

inline constexpr std::chrono::milliseconds kWatchdogPeriod{200};

// Submit or AdmitResearch refused because the queue is full: the API answers 429
// too_many_queued with Retry-After (server/api/queue_refusal.h).
class QueueFullError : public std::runtime_error {
 public:
  QueueFullError(std::string message, int retry_after_seconds)
      : std::runtime_error(std::move(message)), retry_after_seconds_(retry_after_seconds) {}
  int retry_after_seconds() const { return retry_after_seconds_; }

 private:
  int retry_after_seconds_;
};

// Whose run it is: decides the queue it waits in (see the header comment).
enum class RunOrigin { kInteractive, kResearch };

class RunManager {
 public:
  RunManager(Store& store, StoreWriter& writer, RunManagerOptions options = {});
  ~RunManager();  // Shutdown()
  RunManager(const RunManager&) = delete;
  RunManager& operator=(const RunManager&) = delete;

  struct Submitted {
    std::int64_t id = 0;
    std::string status;  // "running" when a worker was free, else "queued"
  };
  // Throws ValidationError (every issue) for an invalid scenario.
  Submitted Submit(const nlohmann::json& scenario, std::optional<std::string> preset);

  struct SubmitOptions {
    std::optional<std::string> preset;
    // Event replay: changes applied at the control ticks of their times (Simulation::
    // ScheduleParameterChanges); their issues are reported under /changes/<i>.
    std::vector<Simulation::TimedChange> scheduled_changes;
    std::optional<std::int64_t> replayed_from;  // recorded in the manifest
    RunOrigin origin = RunOrigin::kInteractive;
    // Labels (server/storage/run_metadata.h, bounded by the caller): the run's name (default:
    // the scenario's), tags and note.
    std::optional<std::string> name;
    std::vector<std::string> tags;
    std::string note;
  };
  // Also throws QueueFullError for an interactive run when max_queued_runs are waiting.
  Submitted Submit(const nlohmann::json& scenario, SubmitOptions options);
  // The same for a run already prepared with Prepare (a batch member validated up front).
  Submitted Submit(PreparedRun run, SubmitOptions options);

  // PrepareRun with this manager's catalogs. Throws ValidationError (every issue).
  PreparedRun Prepare(const nlohmann::json& scenario) const;

  // One of the max_active_research places for a batch or a tuning, given back when the
  // ResearchSlot is released or destroyed. Throws QueueFullError when none is free.
  class ResearchSlot {
   public:
    ResearchSlot() = default;
    ~ResearchSlot() { Release(); }
    ResearchSlot(ResearchSlot&& other) noexcept : owner_(std::exchange(other.owner_, nullptr)) {}
    ResearchSlot& operator=(ResearchSlot&& other) noexcept {
      if (this != &other) {
        Release();
        owner_ = std::exchange(other.owner_, nullptr);
      }
      return *this;
    }
    void Release();

   private:
    friend class RunManager;
    explicit ResearchSlot(RunManager* owner) : owner_(owner) {}
    RunManager* owner_ = nullptr;
  };
  ResearchSlot AdmitResearch(const std::string& what);
  // Throws ApiError 400 over_budget when the run would record more samples than allowed;
  // `at` prefixes the field (a batch member's "/members/3").
  void CheckBudget(const PreparedRun& run, const std::string& at = "") const;
  // The same for a count of samples (RecordedSamples in server/live/run_budget.h).
  void CheckBudget(std::uint64_t samples, const std::string& at) const;

  // Called on a worker thread once a run has ended and its outcome is in the store (and for
  // each queued run Shutdown records as interrupted). BatchManager and TuningManager each add
  // one; a listener must not block.
  using FinishedListener = std::function<void(std::int64_t id, const std::string& status)>;
  void AddFinishedListener(FinishedListener listener);

  // False when the run is not queued or running here.
  bool Stop(std::int64_t id);

  enum class ChangeResult { kAccepted, kRejected, kNotActive, kNotStarted };
  struct ChangeOutcome {
    ChangeResult result = ChangeResult::kNotActive;
    ValidationIssues issues;  // kRejected: pointers under /params
  };
  // Validates now; an accepted change takes effect at the run's next control tick and is
  // stored as a "params_changed" event with that time.
  ChangeOutcome ChangeParameters(std::int64_t id, const nlohmann::json& params);

  // The mailbox an external controller of run `id` connects to over the WebSocket; null when
  // the run is not active here or its controller is not one that connects (another type, or a
  // command the server starts).
  std::shared_ptr<ControllerMailbox> ControllerMailboxFor(std::int64_t id) const;

  // The live run's broadcaster, null when the run is not queued or running here.
  std::shared_ptr<RunBroadcaster> Broadcaster(std::int64_t id) const;
  bool IsActive(std::int64_t id) const;
  // The ids of the runs queued or running here, ascending (the Foxglove endpoint advertises them).
  std::vector<std::int64_t> ActiveIds() const;
  std::size_t active_count() const;
  // The workers research runs may use (the thread kept for interactive runs not counted).
  int workers() const { return static_cast<int>(research_workers_); }

  // Idempotent: refuses new runs, stops the running ones, marks them and the queued ones
  // interrupted, joins the workers.
  void Shutdown();

 private:
  struct ActiveRun {
    std::int64_t id = 0;
    // Built by Submit (replayed changes already scheduled); the worker that takes the run owns it.
    std::unique_ptr<Simulation> prepared;
    std::shared_ptr<RunBroadcaster> broadcaster;
    std::mutex mutex;  // guards simulation and stop_requested
    Simulation* simulation = nullptr;  // while it runs
    // While it runs: a stop also releases its store sink from waiting for the store writer.
    StoreSink* store_sink = nullptr;
    bool stop_requested = false;
    bool ended = false;  // Run returned; the worker waits for the store before forgetting it
    std::string final_status;  // as recorded (set by the sinks' OnFinish)
    RunOrigin origin = RunOrigin::kInteractive;
    // Set when the server (not a user) stopped the run: what it ends as instead of `stopped`.
    std::optional<RunStatus> stop_status;
    std::string stop_message;
    std::chrono::steady_clock::time_point started_at{};  // when its simulation began
    // An external controller's: the canonical scenario (for its setup) and, when it connects
    // over the WebSocket, its mailbox.
    nlohmann::json external_scenario;
    std::shared_ptr<ControllerMailbox> mailbox;
  };
  // Refuses (ValidationError at /controller/params/command) an external run naming a command
  // that is not allowlisted.
  void CheckControllerCommand(const PreparedRun& run) const;
  // Hands the run's external controller (if it has one) its transport, before it runs.
  void BindExternalController(ActiveRun& run, Simulation& simulation) const;

  void WorkerLoop();
  // mutex_ held: the next run a free worker may take (interactive first), null when none.
  std::shared_ptr<ActiveRun> TakeNextLocked();
  std::size_t ResearchWorkerLimit() const;
  std::size_t research_workers_ = 1;
  // mutex_ held: seconds until a place is likely free, from the mean wall time of recent runs.
  int RetryAfterLocked(std::size_t waiting, std::size_t parallel) const;
  void Execute(const std::shared_ptr<ActiveRun>& run);
  // Sample budget, store cap and write refusal (400 over_budget, 507 storage_full).
  void CheckRoom(const PreparedRun& run) const;
  void WatchdogLoop();
  // Stops a running run on the server's behalf; it ends as `status` unless already stopping.
  static void StopFor(ActiveRun& run, RunStatus status, const std::string& message);
  std::shared_ptr<ActiveRun> Find(std::int64_t id) const;

  Store& store_;
  StoreWriter& writer_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  RunManagerOptions options_;
  std::deque<std::shared_ptr<ActiveRun>> interactive_queue_;
  std::deque<std::shared_ptr<ActiveRun>> research_queue_;
  std::size_t running_research_ = 0;
  std::size_t active_research_ = 0;  // ResearchSlots held
  double mean_run_seconds_ = 0;      // moving mean of recent runs' wall time (0: none ended yet)
  std::map<std::int64_t, std::shared_ptr<ActiveRun>> active_;
  int idle_workers_ = 0;
  bool shutting_down_ = false;
  std::vector<std::thread> threads_;
  std::mutex watchdog_mutex_;
  std::condition_variable watchdog_wake_;
  bool watchdog_stopping_ = false;
  std::thread watchdog_;
  std::mutex listeners_mutex_;
  std::vector<FinishedListener> listeners_;
  void NotifyFinished(std::int64_t id, const std::string& status);
};

}  // namespace wmrlab

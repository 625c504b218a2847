#pragma once
// Drives batches (POST /api/batches, `wmrlab batch`): validates every member up front, takes
// one of the RunManager's research slots (at most 16 batches and tunings are active at once;
// beyond, QueueFullError), then keeps at most max_parallel of its members running, and never more
// than the server's workers (with one more per worker queued when max_parallel is the worker
// count), submitted to the RunManager as research runs (the rest wait
// here; those submitted wait in the research queue, which interactive runs overtake), and
// records the batch's end. Every member is an ordinary stored run; the store is the truth for
// progress (BatchJson reads it), this class only decides what to submit next.
//
// One driver thread does every submission and store write; the RunManager's finished listener
// only queues a note for it (worker threads never touch SQLite). Cancel stops the in-flight
// members at once (each ends within one integration step) and submits no more.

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
#include "server/research/batch_plan.h"
#include "server/storage/research_store.h"
#include "server/live/run_manager.h"
#include "server/scenarios/scenario_source.h"

namespace wmrlab {

class BatchManager {
 public:
  BatchManager(ResearchStore& research, RunManager& runs, PresetLoader presets);
  ~BatchManager();  // Shutdown()
  BatchManager(const BatchManager&) = delete;
  BatchManager& operator=(const BatchManager&) = delete;

  struct Started {
    std::int64_t id = 0;
    std::size_t total = 0;
  };
  // Throws ValidationError with every problem of the document and of its members
  // (/members/<i>/...); nothing is stored then.
  Started Start(const nlohmann::json& document);

  // False when the batch is not running here.
  bool Cancel(std::int64_t id);
  bool IsActive(std::int64_t id) const;
  // Blocks until the batch has ended (tests, the CLI); false on timeout.
  bool WaitUntilEnded(std::int64_t id, double timeout_seconds) const;
  // Called (on the driver's or Shutdown's thread) once a batch's end is recorded and it is no
  // longer active; must not block.
  void AddEndedListener(DriveEndListeners::Listener listener) { ended_listeners_.Add(std::move(listener)); }

  // Idempotent: submits nothing more, records running batches as interrupted, joins the driver.
  // Call before RunManager::Shutdown.
  void Shutdown();

 private:
  struct ActiveBatch {
    std::int64_t id = 0;
    std::string name;  // the spec's: each member's run is named after it and its values
    nlohmann::json base;
    std::optional<std::string> preset;
    std::vector<BatchMember> members;
    std::map<std::size_t, PreparedRun> prepared;  // members prepared at Start, not yet submitted
    std::size_t next = 0;
    std::map<std::int64_t, std::size_t> in_flight;  // run id -> member index
    std::size_t max_parallel = 1;
    // Members submitted beyond max_parallel, waiting in the research queue: when max_parallel is
    // the worker count, a worker that finishes a member takes the next one at once instead of
    // idling while this driver prepares and records it (the RunManager still runs at most one
    // research run per worker, so no more run at once). 0 when max_parallel is below it; used
  // only while this is the one active batch.
    std::size_t submit_ahead = 0;
    bool cancelled = false;
    std::size_t failed_submissions = 0;
    RunManager::ResearchSlot slot;  // held while the batch is active
  };

  void DriverLoop();
  void Fill(ActiveBatch& batch);           // driver thread, mutex_ not held
  void FinishIfDone(ActiveBatch& batch);   // driver thread
  void OnRunFinished(std::int64_t run_id);

  ResearchStore& research_;
  RunManager& runs_;
  PresetLoader presets_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;  // driver wake-ups and WaitUntilEnded
  std::map<std::int64_t, std::shared_ptr<ActiveBatch>> active_;
  std::deque<std::int64_t> finished_runs_;  // notes for the driver
  std::map<std::int64_t, std::int64_t> run_to_batch_;
  std::set<std::int64_t> fill_requests_;    // batches to (re)fill or to cancel
  bool stopping_ = false;
  DriveEndListeners ended_listeners_;
  std::thread driver_;
};

// GET /api/batches/{id}: the record with progress (done, failed, running, queued, fraction,
// eta_seconds), statuses counted and, with `members`, one entry per member.
nlohmann::json BatchJson(const BatchRecord& batch, bool members);

}  // namespace wmrlab

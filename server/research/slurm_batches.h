#pragma once
// Batches a server runs on Slurm (POST /api/batches with "executor": "slurm"; docs/scale-out.md):
// the batch record is made at once (so the dashboard lists it), the shards are submitted as an
// sbatch array without a merge job (slurm_executor.h), and this class's one thread polls every
// few seconds: squeue for whether the array still runs, each shard's status file for whether it
// ended, and merges every shard that ended well into the server's store at once
// (server/storage/store_merge.h), so the batch fills in while the others run. Its message says
// "queued in Slurm" / "running: k of N shards ended, m merged"; it ends finished once every
// member is merged, interrupted naming each failed shard's task id and log, cancelled by
// Cancel (scancel). A server restart forgets the polling (the store marks the batch interrupted):
// `wmrlab merge --into <store> <work dir>/shard-*.db` then merges what the shards stored.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "server/research/slurm_executor.h"
#include "server/scenarios/scenario_source.h"
#include "server/storage/research_store.h"

namespace wmrlab {

struct SlurmBatchesOptions {
  std::string work_root;  // absolute; each batch's work directory goes below it
  std::string wmrlab;     // absolute path of the binary the shards run
  double poll_seconds = 2.0;
};

class SlurmBatches {
 public:
  SlurmBatches(ResearchStore& research, PresetLoader presets, SlurmBatchesOptions options);
  ~SlurmBatches();  // Shutdown()
  SlurmBatches(const SlurmBatches&) = delete;
  SlurmBatches& operator=(const SlurmBatches&) = delete;

  // True for a batch document that asks for an executor ("executor" at its top).
  static bool Wants(const nlohmann::json& document);

  struct Started {
    std::int64_t id = 0;
    std::size_t total = 0;
    std::string array_job;
    std::int64_t shards = 0;
  };
  // The document with "executor": "slurm", "shards" (1 to 1000, default 4), optionally
  // "partition", "time", "sbatch_args" (array of single-line sbatch options) and
  // "workers_per_shard" (1 to 256). ValidationError naming the field for a bad one or a bad
  // batch; std::runtime_error with sbatch's message when Slurm refuses.
  Started Start(const nlohmann::json& document);
  // scancel of the array; false when the batch is not one running here.
  bool Cancel(std::int64_t id);
  bool IsActive(std::int64_t id) const;
  void Shutdown();

 private:
  struct Active {
    std::int64_t id = 0;
    SlurmSubmission submission;
    int shards = 0;
    std::int64_t members = 0;
    std::set<int> merged;
    std::string last_message;
  };
  void PollLoop();
  void Poll(Active& batch);  // poll thread

  ResearchStore& research_;
  PresetLoader presets_;
  SlurmBatchesOptions options_;
  // Held through each round of polls and by Cancel, so that a cancel never lands in the middle of
  // a poll that would write the batch back to running. Taken before mutex_.
  std::mutex poll_mutex_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::int64_t, Active> active_;
  bool stopping_ = false;
  std::thread poller_;
};

}  // namespace wmrlab

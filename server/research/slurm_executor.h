#pragma once
// A batch on Slurm (`wmrlab batch SPEC --executor slurm`, docs/scale-out.md): writes into a work
// directory the batch document, an sbatch array script (one task per shard, each
// `wmrlab batch --shard k/N` into its own store file, batch_shard.h) and a merge script
// (`wmrlab merge`, server/storage/store_merge.h), submits the array, then the merge with
// --dependency=afterok:<array> --kill-on-invalid-dep=yes, so that a failed shard kills the merge
// instead of leaving it pending. No scheduler of our own: Slurm runs and orders the jobs.
//
// Without Slurm accounting (sacct) a task's exit status is not kept, so each task writes it to
// shard-<k>.exit beside its store file; a task killed (scancel, node failure, time limit) writes
// none. Waiting polls squeue until both jobs have left the queue, then reads those files.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace wmrlab {

struct SlurmOptions {
  int shards = 4;
  std::string partition;                // #SBATCH --partition, when set
  std::string time;                     // #SBATCH --time (e.g. 01:00:00), when set
  std::vector<std::string> sbatch_args;  // further #SBATCH lines, each one argument
  int workers_per_shard = 0;            // 0: $SLURM_CPUS_PER_TASK, else 1
  std::string work_dir;                 // absolute; scripts, shard files, logs/
  std::string database;                 // absolute; the store the merge writes
  std::string wmrlab;                   // absolute path of the binary the jobs run
  std::string controller_command;       // --controller-cmd of every shard ("" = none)
  std::string name = "batch";
  // false: no merge job (a server merges the shards itself as they end, slurm_batches.h).
  bool merge_job = true;
};

struct SlurmSubmission {
  std::string array_job;
  std::string merge_job;  // "" without one
  std::string work_dir;
};

// Writes the scripts and submits them (sbatch --parsable). std::runtime_error with sbatch's
// message when a submission fails.
SlurmSubmission SubmitBatchToSlurm(const nlohmann::json& document, const SlurmOptions& options);

// The script files of a work directory (for the messages that tell how to resubmit).
std::string ShardScriptPath(const std::string& work_dir);
std::string MergeScriptPath(const std::string& work_dir);
std::string ShardLogPath(const std::string& work_dir, int shard);

struct ShardFailure {
  int shard = 0;
  std::optional<int> exit_status;  // nullopt: killed before it could write one
  std::string log;
};

struct SlurmWaitResult {
  std::vector<ShardFailure> failed;
  bool merged = false;              // merge.exit says 0
  std::optional<int> merge_status;  // nullopt: the merge did not run (or was killed)
};

// Shards and merge as their status files say now (no squeue).
SlurmWaitResult ReadSlurmOutcome(const std::string& work_dir, int shards);
// Jobs of `job_ids` still in squeue (pending or running); nullopt when squeue failed.
std::optional<std::vector<std::string>> JobsInQueue(const std::vector<std::string>& job_ids);
// Polls squeue every `poll_seconds` until none of the jobs is queued, then ReadSlurmOutcome.
// `on_poll` is told how many shard status files exist so far.
SlurmWaitResult WaitForSlurm(const SlurmSubmission& submission, int shards, double poll_seconds,
                             const std::function<void(int shards_ended)>& on_poll);

// Runs argv (no shell), returns its exit status and stdout; stderr joins stdout.
struct ProgramResult {
  int status = -1;
  std::string output;
};
ProgramResult RunProgram(const std::vector<std::string>& argv);

}  // namespace wmrlab

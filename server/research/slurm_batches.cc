#include "server/research/slurm_batches.h"

#include <filesystem>
#include <vector>

#include "server/common/version.h"
#include "server/research/batch_plan.h"
#include "server/research/batch_shard.h"
#include "server/storage/store_merge.h"
#include "server/storage/stored_json.h"

namespace wmrlab {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr int kMaxServerShards = 1000;  // Slurm's default MaxArraySize is 1001

// The executor's fields, taken out of the document (the rest is the batch, as the shards read it).
SlurmOptions TakeExecutorFields(json& document, ValidationIssues& issues) {
  SlurmOptions options;
  const json executor = document["executor"];
  if (executor != "slurm") issues.Add("/executor", "must be \"slurm\"", &executor);
  auto take_string = [&](const char* field, std::string& into) {
    if (!document.contains(field)) return;
    const json& value = document[field];
    if (!value.is_string() || value.get<std::string>().empty() || value.get<std::string>().size() > 200 ||
        value.get<std::string>().find_first_of("\n\r") != std::string::npos)
      issues.Add(std::string("/") + field, "must be a non-empty one-line string of at most 200 characters", &value);
    else
      into = value.get<std::string>();
  };
  auto take_count = [&](const char* field, int low, int high, int& into) {
    if (!document.contains(field)) return;
    const json& value = document[field];
    if (!value.is_number_integer() || value.get<std::int64_t>() < low || value.get<std::int64_t>() > high)
      issues.Add(std::string("/") + field, "must be an integer from " + std::to_string(low) + " to " + std::to_string(high),
                 &value);
    else
      into = value.get<int>();
  };
  take_count("shards", 1, kMaxServerShards, options.shards);
  take_count("workers_per_shard", 1, 256, options.workers_per_shard);
  take_string("partition", options.partition);
  take_string("time", options.time);
  if (document.contains("sbatch_args")) {
    const json& args = document["sbatch_args"];
    if (!args.is_array() || args.size() > 32) {
      issues.Add("/sbatch_args", "must be an array of at most 32 sbatch options", &args);
    } else {
      for (std::size_t i = 0; i < args.size(); ++i) {
        const json& arg = args[i];
        if (!arg.is_string() || arg.get<std::string>().rfind("-", 0) != 0 || arg.get<std::string>().size() > 200 ||
            arg.get<std::string>().find_first_of("\n\r") != std::string::npos)
          issues.Add("/sbatch_args/" + std::to_string(i), "must be one sbatch option on one line, e.g. \"--mem=4G\"", &arg);
        else
          options.sbatch_args.push_back(arg.get<std::string>());
      }
    }
  }
  for (const char* field : {"executor", "shards", "workers_per_shard", "partition", "time", "sbatch_args"})
    document.erase(field);
  return options;
}

std::string ShardFile(const std::string& work_dir, int shard) {
  return work_dir + "/shard-" + std::to_string(shard) + ".db";
}

}  // namespace

SlurmBatches::SlurmBatches(ResearchStore& research, PresetLoader presets, SlurmBatchesOptions options)
    : research_(research), presets_(std::move(presets)), options_(std::move(options)) {
  poller_ = std::thread([this] { PollLoop(); });
}

SlurmBatches::~SlurmBatches() { Shutdown(); }

bool SlurmBatches::Wants(const json& document) { return document.is_object() && document.contains("executor"); }

SlurmBatches::Started SlurmBatches::Start(const json& posted) {
  json document = posted;
  ValidationIssues issues;
  SlurmOptions slurm = TakeExecutorFields(document, issues);
  issues.ThrowIfAny();
  const BatchSpec spec = CheckBatchDocument(document, presets_).spec;
  const std::vector<BatchMember> members = ExpandBatch(spec);
  json plan = json::array();
  for (const BatchMember& member : members) plan.push_back(member.ToJson());

  const std::string key = BatchKey(DumpForStorage(document));
  slurm.name = spec.name;
  slurm.work_dir = (fs::path(options_.work_root) / (spec.name.substr(0, 60) + "-" + key)).lexically_normal().string();
  slurm.database = research_.runs().path();
  slurm.wmrlab = options_.wmrlab;
  slurm.merge_job = false;
  const std::int64_t id = research_.CreateBatch(spec.name, document, plan);
  RegisterMergedBatch(research_.runs(), key, id, slurm.shards, CodeVersion());
  SlurmSubmission submission;
  try {
    submission = SubmitBatchToSlurm(document, slurm);
  } catch (const std::exception& e) {
    SetBatchState(research_.runs(), id, "interrupted", std::string("Slurm refused the shards: ") + e.what());
    throw;
  }
  SetBatchState(research_.runs(), id, "running",
                "in Slurm's queue: array job " + submission.array_job + ", " + std::to_string(slurm.shards) +
                    " shards, none ended yet");
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Active& active = active_[id];
    active.id = id;
    active.submission = submission;
    active.shards = slurm.shards;
    active.members = static_cast<std::int64_t>(members.size());
  }
  wake_.notify_all();
  return {id, members.size(), submission.array_job, slurm.shards};
}

bool SlurmBatches::Cancel(std::int64_t id) {
  std::lock_guard<std::mutex> polls(poll_mutex_);
  std::string array_job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = active_.find(id);
    if (it == active_.end()) return false;
    array_job = it->second.submission.array_job;
    active_.erase(it);
  }
  RunProgram({"scancel", array_job});
  SetBatchState(research_.runs(), id, "cancelled", "cancelled: scancel " + array_job + " (merged shards stay)");
  return true;
}

bool SlurmBatches::IsActive(std::int64_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return active_.count(id) > 0;
}

void SlurmBatches::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (poller_.joinable()) poller_.join();
}

void SlurmBatches::PollLoop() {
  for (;;) {
    std::vector<Active> batches;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, std::chrono::duration<double>(options_.poll_seconds), [&] { return stopping_; });
      if (stopping_) return;
      for (const auto& [id, active] : active_) batches.push_back(active);
    }
    std::lock_guard<std::mutex> polls(poll_mutex_);
    for (Active& batch : batches) {
      if (!IsActive(batch.id)) continue;  // cancelled since the copy
      try {
        Poll(batch);
      } catch (const std::exception& e) {
        // A full disk or a refused shard: said on the batch; tried again at the next poll.
        batch.last_message = std::string("merge failed (tried again): ") + e.what();
        try {
          SetBatchState(research_.runs(), batch.id, "running", batch.last_message);
        } catch (const std::exception&) {
          // The store cannot write either: the message waits for the next poll.
        }
      }
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = active_.find(batch.id);
      if (it == active_.end()) continue;  // cancelled meanwhile
      it->second.merged = batch.merged;
      it->second.last_message = batch.last_message;
      if (batch.shards == 0) active_.erase(it);  // ended (see Poll)
    }
  }
}

void SlurmBatches::Poll(Active& batch) {
  const auto queued = JobsInQueue({batch.submission.array_job});
  if (!queued) return;  // squeue failed this time
  const SlurmWaitResult outcome = ReadSlurmOutcome(batch.submission.work_dir, batch.shards);
  std::set<int> failed_or_running;
  for (const ShardFailure& failure : outcome.failed) failed_or_running.insert(failure.shard);
  std::string last_status = "running";
  for (int shard = 0; shard < batch.shards; ++shard) {
    if (failed_or_running.count(shard) || batch.merged.count(shard)) continue;
    const MergeResult merged = MergeShard(research_.runs().path(), ShardFile(batch.submission.work_dir, shard), {});
    batch.merged.insert(shard);
    last_status = merged.batch_status;
  }
  int ended = 0;
  for (int shard = 0; shard < batch.shards; ++shard)
    if (fs::exists(batch.submission.work_dir + "/shard-" + std::to_string(shard) + ".exit")) ++ended;
  const bool in_queue = !queued->empty();
  if (!in_queue) {
    std::string message;
    for (const ShardFailure& failure : outcome.failed)
      message += (message.empty() ? "" : "; ") + std::string("shard ") + std::to_string(failure.shard) + " (task " +
                 batch.submission.array_job + "_" + std::to_string(failure.shard) + ") " +
                 (failure.exit_status ? "failed with exit status " + std::to_string(*failure.exit_status)
                                      : std::string("was killed before it ended")) +
                 ", log " + failure.log;
    if (!outcome.failed.empty()) {
      SetBatchState(research_.runs(), batch.id, "interrupted",
                    message + "; rerun those tasks with sbatch --array=K " + ShardScriptPath(batch.submission.work_dir) +
                        ", then wmrlab merge --into " + research_.runs().path() + " " + batch.submission.work_dir +
                        "/shard-K.db");
    }  // else every shard merged: the last MergeShard set the batch finished

    batch.shards = 0;  // ended: PollLoop forgets it
    return;
  }
  const std::string message = ended == 0 ? "in Slurm's queue: array job " + batch.submission.array_job + ", " +
                                               std::to_string(batch.shards) + " shards, none ended yet"
                                         : "running: " + std::to_string(ended) + " of " + std::to_string(batch.shards) +
                                               " shards ended, " + std::to_string(batch.merged.size()) + " merged (array job " +
                                               batch.submission.array_job + ")";
  if (message != batch.last_message && last_status == "running") {
    SetBatchState(research_.runs(), batch.id, "running", message);
    batch.last_message = message;
  }
}

}  // namespace wmrlab

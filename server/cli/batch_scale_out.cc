#include "server/cli/batch_scale_out.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <vector>

#include "server/cli/run_command.h"
#include "server/live/run_manager.h"
#include "server/research/batch_plan.h"
#include "server/research/batch_shard.h"
#include "server/research/slurm_executor.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/presets.h"
#include "server/storage/research_store.h"
#include "server/storage/store.h"
#include "server/storage/store_merge.h"
#include "server/storage/store_writer.h"
#include "server/storage/stored_json.h"

namespace wmrlab {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr const char* kUsage =
    "usage: wmrlab batch <batch.json> --shard i/N --db FILE [--workers N] [--quiet]\n"
    "       wmrlab batch <batch.json> --executor slurm [--shards N] [--partition P] [--time T]\n"
    "                    [--sbatch-arg ARG]... [--workers N] [--work-dir DIR] [--db FILE | --data-dir D] [--wait]\n"
    "  --shard i/N       run the members whose index = i (mod N) into FILE (a new file, or this shard's to resume)\n"
    "  --executor slurm  submit N shards as an sbatch array and a merge job into the store (docs/scale-out.md)\n"
    "  --shards N        shards of the array (default 4, at most 1000: Slurm's default MaxArraySize is 1001)\n"
    "  --partition P     #SBATCH --partition\n"
    "  --time T          #SBATCH --time, e.g. 00:30:00 (each shard's limit)\n"
    "  --sbatch-arg ARG  another #SBATCH line for both scripts, e.g. --sbatch-arg=--cpus-per-task=8 (repeatable)\n"
    "  --workers N       simulation threads of each shard (default: $SLURM_CPUS_PER_TASK, else 1)\n"
    "  --work-dir DIR    scripts, shard files and logs (default <store dir>/shards/<name>-<key>)\n"
    "  --db FILE         the store merged into (default <data-dir>/wmrlab.db)\n"
    "  --controller-cmd \"CMD\"  the members' external controller, started once per member on the node\n"
    "  --wait            wait for the merge; exit 1 when a shard or the merge failed\n"
    "Exit status: 0 done (or submitted), 1 some members or shards did not end well, 2 bad input.\n";

constexpr int kMaxSlurmShards = 1000;

std::atomic<bool> g_cancel{false};
extern "C" void OnCancelSignal(int) { g_cancel.store(true); }

struct ScaleOutOptions {
  std::string file, data_dir = "data", database, shard, executor, partition, time, work_dir;
  std::string controller_command;  // --controller-cmd: each external member starts its own process
  std::vector<std::string> sbatch_args;
  int shards = 4, workers = 0;
  bool wait = false, quiet = false;
};

// Parses every option of both forms; std::invalid_argument naming the option otherwise.
ScaleOutOptions Parse(std::span<const std::string> args) {
  ScaleOutOptions options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string arg = args[i];
    std::optional<std::string> inline_value;
    if (const auto equals = arg.find('='); arg.rfind("--", 0) == 0 && equals != std::string::npos) {
      inline_value = arg.substr(equals + 1);
      arg.resize(equals);
    }
    auto value = [&]() -> std::string {
      if (inline_value) return *inline_value;
      if (i + 1 >= args.size()) throw std::invalid_argument(arg + " needs a value");
      return args[++i];
    };
    auto count = [&](int low, int high) {
      const std::string text = value();
      if (text.empty() || text.size() > 6 || text.find_first_not_of("0123456789") != std::string::npos ||
          std::stoi(text) < low || std::stoi(text) > high)
        throw std::invalid_argument(arg + " must be from " + std::to_string(low) + " to " + std::to_string(high) +
                                    ", got \"" + text + "\"");
      return std::stoi(text);
    };
    if (arg == "--shard") options.shard = value();
    else if (arg == "--executor") options.executor = value();
    else if (arg == "--shards") options.shards = count(1, kMaxSlurmShards);
    else if (arg == "--partition") options.partition = value();
    else if (arg == "--time") options.time = value();
    else if (arg == "--sbatch-arg") options.sbatch_args.push_back(value());
    else if (arg == "--work-dir") options.work_dir = value();
    else if (arg == "--db") options.database = value();
    else if (arg == "--data-dir") options.data_dir = value();
    else if (arg == "--workers") options.workers = count(1, 256);
    else if (arg == "--controller-cmd") options.controller_command = value();
    else if (arg == "--wait") options.wait = true;
    else if (arg == "--quiet") options.quiet = true;
    else if (!arg.empty() && arg.front() == '-') throw std::invalid_argument("unknown option " + arg);
    else if (options.file.empty()) options.file = arg;
    else throw std::invalid_argument("one batch file only (got " + options.file + " and " + arg + ")");
  }
  if (options.file.empty()) throw std::invalid_argument("no batch file");
  if (!options.shard.empty() && !options.executor.empty())
    throw std::invalid_argument("--shard runs one shard here, --executor submits them all: use one");
  if (!options.executor.empty() && options.executor != "slurm")
    throw std::invalid_argument("--executor must be slurm, got \"" + options.executor + "\" (Kubernetes: deploy/kubernetes/)");
  if (!options.shard.empty() && options.database.empty())
    throw std::invalid_argument("--shard needs --db FILE: each shard writes its own store file");
  for (const std::string& text : {options.partition, options.time})
    if (text.find_first_of("\n\r") != std::string::npos) throw std::invalid_argument("--partition and --time are one line each");
  for (const std::string& text : options.sbatch_args)
    if (text.rfind("-", 0) != 0 || text.find_first_of("\n\r") != std::string::npos)
      throw std::invalid_argument("--sbatch-arg must be one sbatch option on one line (e.g. --mem=4G), got \"" + text + "\"");
  return options;
}

int RunShard(const ScaleOutOptions& options, const json& document, std::ostream& out, std::ostream& err) {
  const ShardSelection shard = ParseShardSelection(options.shard);
  const fs::path path(options.database);
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  Store store(options.database);
  StoreWriter writer(store);
  RunManagerOptions run_options;
  run_options.workers = options.workers;
  run_options.keep_worker_for_interactive = false;
  run_options.controller_command = options.controller_command;
  RunManager runs(store, writer, run_options);
  ResearchStore research(store);
  auto presets = std::make_shared<const PresetLibrary>(FindPresetsDirectory());
  std::signal(SIGINT, OnCancelSignal);
  std::signal(SIGTERM, OnCancelSignal);  // scancel, a Slurm time limit: members stop, the file stays resumable
  const auto begin = std::chrono::steady_clock::now();
  int last_decile = -1;
  const std::string label = "shard " + options.shard;
  ShardOutcome outcome;
  try {
    outcome = RunBatchShard(document, shard, research, runs, MakePresetLoader(presets, &research),
                            [&](const ShardProgress& progress) {
                              if (options.quiet || progress.total == 0) return;
                              const std::size_t stored = progress.skipped + progress.ended;
                              const int decile = static_cast<int>(10 * stored / progress.total);
                              if (decile <= last_decile) return;
                              last_decile = decile;
                              err << label << ": " << stored << "/" << progress.total << " members stored ("
                                  << progress.skipped << " earlier, " << progress.not_finished << " not finished), "
                                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count()
                                  << " s\n";
                            },
                            g_cancel);
  } catch (const ValidationError& e) {
    for (const auto& issue : e.issues()) err << options.file << ": " << issue.Message() << "\n";
    return kExitBadInput;
  }
  runs.Shutdown();
  writer.Stop();
  std::size_t whole = 0;
  if (auto batch = research.GetBatch(outcome.batch_id, false))
    for (const BatchMemberRecord& member : batch->members)
      if (member.run_id && IsWholeRunStatus(member.run_status)) ++whole;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  out << json{{"shard", options.shard}, {"db", options.database}, {"batch_id", outcome.batch_id},
              {"members", outcome.progress.total}, {"skipped", outcome.progress.skipped},
              {"ran", outcome.progress.ended}, {"not_finished", outcome.progress.not_finished},
              {"stored_whole", whole}, {"cancelled", outcome.cancelled}, {"wall_seconds", seconds}}
             .dump()
      << "\n";
  return whole == outcome.progress.total ? kExitFinished : kExitRunEndedOtherwise;
}

// What a user types to rerun failed shards, then the merge (the first merge job was killed).
std::string RerunAdvice(const std::string& work_dir, const std::vector<ShardFailure>& failed) {
  std::string tasks;
  for (const ShardFailure& failure : failed) {
    if (!tasks.empty()) tasks += ",";
    tasks += std::to_string(failure.shard);
  }
  return "rerun: job=$(sbatch --parsable --array=" + tasks + " " + ShardScriptPath(work_dir) +
         ") && sbatch --parsable --dependency=afterok:$job --kill-on-invalid-dep=yes " + MergeScriptPath(work_dir) +
         "   (each shard resumes its file: members stored whole are not run again)";
}

int RunOnSlurm(const ScaleOutOptions& options, const json& document, std::ostream& out, std::ostream& err) {
  {
    // Checked here, so a typo is exit 2 now rather than N failed shards in the queue later.
    try {
      CheckBatchDocument(document, MakePresetLoader(std::make_shared<const PresetLibrary>(FindPresetsDirectory()), nullptr));
    } catch (const ValidationError& e) {
      for (const auto& issue : e.issues()) err << options.file << ": " << issue.Message() << "\n";
      return kExitBadInput;
    }
  }
  SlurmOptions slurm;
  slurm.shards = options.shards;
  slurm.partition = options.partition;
  slurm.time = options.time;
  slurm.sbatch_args = options.sbatch_args;
  slurm.workers_per_shard = options.workers;
  slurm.controller_command = options.controller_command;
  slurm.database = fs::absolute(options.database.empty() ? fs::path(options.data_dir) / "wmrlab.db"
                                                         : fs::path(options.database)).lexically_normal().string();
  slurm.name = document.value("name", std::string("batch"));
  const std::string key = BatchKey(DumpForStorage(document));
  slurm.work_dir = fs::absolute(options.work_dir.empty()
                                    ? fs::path(slurm.database).parent_path() / "shards" / (slurm.name + "-" + key)
                                    : fs::path(options.work_dir)).lexically_normal().string();
  slurm.wmrlab = fs::read_symlink("/proc/self/exe").string();
  fs::create_directories(fs::path(slurm.database).parent_path());
  const SlurmSubmission submission = SubmitBatchToSlurm(document, slurm);
  if (!options.quiet)
    err << "submitted " << slurm.shards << " shards as array job " << submission.array_job << " (tasks 0-"
        << slurm.shards - 1 << ") and the merge as job " << submission.merge_job << " (afterok:" << submission.array_job
        << ")\n  follow: squeue -j " << submission.array_job << "," << submission.merge_job << "   logs: "
        << submission.work_dir << "/logs/\n  merged into: " << slurm.database << "\n";
  json report = {{"array_job", submission.array_job}, {"merge_job", submission.merge_job},
                 {"shards", slurm.shards}, {"work_dir", submission.work_dir}, {"db", slurm.database}};
  if (!options.wait) {
    out << report.dump() << "\n";
    return kExitFinished;
  }
  int last = -1;
  const SlurmWaitResult result = WaitForSlurm(submission, slurm.shards, 1.0, [&](int ended) {
    if (options.quiet || ended == last) return;
    last = ended;
    err << ended << " of " << slurm.shards << " shards ended\n";
  });
  json failed = json::array();
  for (const ShardFailure& failure : result.failed) {
    const std::string task = submission.array_job + "_" + std::to_string(failure.shard);
    err << "shard " << failure.shard << " (task " << task << ") "
        << (failure.exit_status ? "failed with exit status " + std::to_string(*failure.exit_status)
                                : std::string("was killed before it ended"))
        << "; log: " << failure.log << "\n";
    failed.push_back({{"shard", failure.shard}, {"task", task},
                      {"exit_status", failure.exit_status ? json(*failure.exit_status) : json(nullptr)},
                      {"log", failure.log}});
  }
  report["failed"] = failed;
  report["merged"] = result.merged;
  if (!result.failed.empty()) err << RerunAdvice(submission.work_dir, result.failed) << "\n";
  else if (!result.merged)
    err << "the merge job " << submission.merge_job << " "
        << (result.merge_status ? "failed with exit status " + std::to_string(*result.merge_status)
                                : std::string("did not run"))
        << "; log: " << submission.work_dir << "/logs/merge.log; rerun: sbatch " << MergeScriptPath(submission.work_dir)
        << "\n";
  out << report.dump() << "\n";
  return result.failed.empty() && result.merged ? kExitFinished : kExitRunEndedOtherwise;
}

}  // namespace

std::optional<int> ScaleOutBatchCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  bool scaled = false;
  for (const std::string& arg : args)
    if (arg == "--shard" || arg.rfind("--shard=", 0) == 0 || arg == "--executor" || arg.rfind("--executor=", 0) == 0)
      scaled = true;
  if (!scaled) return std::nullopt;
  for (const std::string& arg : args)
    if (arg == "-h" || arg == "--help") {
      out << kUsage;
      return kExitFinished;
    }
  ScaleOutOptions options;
  try {
    options = Parse(args);
  } catch (const std::exception& e) {
    err << "wmrlab batch: " << e.what() << "\n" << kUsage;
    return kExitBadInput;
  }
  json document;
  try {
    document = ReadJsonFile(options.file);
  } catch (const std::exception& e) {
    err << "wmrlab batch: " << e.what() << "\n";
    return kExitBadInput;
  }
  try {
    return options.executor.empty() ? RunShard(options, document, out, err) : RunOnSlurm(options, document, out, err);
  } catch (const std::invalid_argument& e) {
    err << "wmrlab batch: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    err << "wmrlab batch: " << e.what() << "\n";
    return kExitRunEndedOtherwise;
  }
}

}  // namespace wmrlab

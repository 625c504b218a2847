#include "server/research/slurm_executor.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace wmrlab {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// Single quotes for bash: nothing inside is expanded.
std::string ShellQuote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// Slurm job names: no spaces or quotes, short.
std::string JobName(const std::string& name, const std::string& suffix) {
  std::string clean;
  for (char c : name)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') clean += c;
  if (clean.empty()) clean = "batch";
  return "wmrlab-" + clean.substr(0, 40) + "-" + suffix;
}

void WriteFile(const fs::path& path, const std::string& text, bool executable) {
  std::ofstream file(path, std::ios::trunc);
  file << text;
  file.close();
  if (!file) throw std::runtime_error("cannot write " + path.string());
  if (executable) fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
}

std::string Header(const SlurmOptions& options, const std::string& job_name, const std::string& output) {
  std::string text = "#!/bin/bash\n#SBATCH --job-name=" + job_name + "\n#SBATCH --output=" + output + "\n";
  if (!options.partition.empty()) text += "#SBATCH --partition=" + options.partition + "\n";
  if (!options.time.empty()) text += "#SBATCH --time=" + options.time + "\n";
  for (const std::string& arg : options.sbatch_args) text += "#SBATCH " + arg + "\n";
  return text;
}

// The array task: one shard into its own file, its exit status beside it. The shard count is
// written in, not read from SLURM_ARRAY_TASK_COUNT, so that `sbatch --array=K` reruns shard K of N.
std::string ShardScript(const SlurmOptions& options) {
  const std::string work = options.work_dir;
  std::string text = Header(options, JobName(options.name, "shards"), work + "/logs/shard-%a.log");
  text += "#SBATCH --array=0-" + std::to_string(options.shards - 1) + "\n";
  text += "# Written by wmrlab batch --executor slurm (docs/scale-out.md). Rerun one shard: sbatch --array=K " +
          ShardScriptPath(work) + "\n";
  text += "set -uo pipefail\nshard=\"$SLURM_ARRAY_TASK_ID\"\nwork=" + ShellQuote(work) + "\n";
  text += "rm -f \"$work/shard-$shard.exit\"\n";
  const std::string workers =
      options.workers_per_shard > 0 ? std::to_string(options.workers_per_shard) : std::string("\"${SLURM_CPUS_PER_TASK:-1}\"");
  text += ShellQuote(options.wmrlab) + " batch \"$work/batch.json\" --shard \"$shard/" + std::to_string(options.shards) +
          "\" --db \"$work/shard-$shard.db\" --workers " + workers +
          (options.controller_command.empty() ? std::string() : " --controller-cmd " + ShellQuote(options.controller_command)) +
          " --quiet\n";
  text += "status=$?\necho \"$status\" > \"$work/shard-$shard.exit\"\nexit \"$status\"\n";
  return text;
}

std::string MergeScript(const SlurmOptions& options) {
  const std::string work = options.work_dir;
  std::string text = Header(options, JobName(options.name, "merge"), work + "/logs/merge.log");
  text += "# Runs once every shard ended well (afterok); merging again later changes nothing.\n";
  text += "set -uo pipefail\nwork=" + ShellQuote(work) + "\nrm -f \"$work/merge.exit\"\n";
  text += ShellQuote(options.wmrlab) + " merge --into " + ShellQuote(options.database);
  for (int shard = 0; shard < options.shards; ++shard) text += " \"$work/shard-" + std::to_string(shard) + ".db\"";
  text += "\nstatus=$?\necho \"$status\" > \"$work/merge.exit\"\nexit \"$status\"\n";
  return text;
}

std::string Submit(std::vector<std::string> argv) {
  const ProgramResult result = RunProgram(argv);
  std::string id = result.output;
  while (!id.empty() && (id.back() == '\n' || id.back() == '\r' || id.back() == ' ')) id.pop_back();
  // --parsable prints "jobid" or "jobid;cluster".
  if (const auto semicolon = id.find(';'); semicolon != std::string::npos) id.resize(semicolon);
  if (result.status != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
    std::string line;
    for (const std::string& arg : argv) line += (line.empty() ? "" : " ") + arg;
    throw std::runtime_error(line + " failed (exit " + std::to_string(result.status) + "): " + result.output);
  }
  return id;
}

std::optional<int> ReadStatus(const fs::path& path) {
  std::ifstream file(path);
  int status = 0;
  if (file >> status) return status;
  return std::nullopt;
}

}  // namespace

std::string ShardScriptPath(const std::string& work_dir) { return work_dir + "/shard.sbatch"; }
std::string MergeScriptPath(const std::string& work_dir) { return work_dir + "/merge.sbatch"; }
std::string ShardLogPath(const std::string& work_dir, int shard) {
  return work_dir + "/logs/shard-" + std::to_string(shard) + ".log";
}

ProgramResult RunProgram(const std::vector<std::string>& argv) {
  int pipe_ends[2];
  if (argv.empty() || pipe(pipe_ends) != 0) return {};
  const pid_t child = fork();
  if (child < 0) {
    close(pipe_ends[0]);
    close(pipe_ends[1]);
    return {};
  }
  if (child == 0) {
    dup2(pipe_ends[1], STDOUT_FILENO);
    dup2(pipe_ends[1], STDERR_FILENO);
    close(pipe_ends[0]);
    close(pipe_ends[1]);
    std::vector<char*> args;
    for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  close(pipe_ends[1]);
  ProgramResult result;
  char buffer[4096];
  for (;;) {
    const ssize_t got = read(pipe_ends[0], buffer, sizeof buffer);
    if (got <= 0) break;
    result.output.append(buffer, static_cast<std::size_t>(got));
  }
  close(pipe_ends[0]);
  int status = 0;
  waitpid(child, &status, 0);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return result;
}

SlurmSubmission SubmitBatchToSlurm(const json& document, const SlurmOptions& options) {
  if (options.shards < 1) throw std::invalid_argument("--shards must be at least 1");
  const fs::path work(options.work_dir);
  fs::create_directories(work / "logs");
  // Status files of an earlier submission in this directory would read as this one's outcome.
  fs::remove(work / "merge.exit");
  for (int shard = 0; shard < options.shards; ++shard) fs::remove(work / ("shard-" + std::to_string(shard) + ".exit"));
  WriteFile(work / "batch.json", document.dump(2) + "\n", false);
  WriteFile(ShardScriptPath(options.work_dir), ShardScript(options), true);
  WriteFile(MergeScriptPath(options.work_dir), MergeScript(options), true);
  SlurmSubmission submission;
  submission.work_dir = options.work_dir;
  submission.array_job = Submit({"sbatch", "--parsable", ShardScriptPath(options.work_dir)});
  if (!options.merge_job) return submission;
  try {
    submission.merge_job = Submit({"sbatch", "--parsable", "--dependency=afterok:" + submission.array_job,
                                   "--kill-on-invalid-dep=yes", MergeScriptPath(options.work_dir)});
  } catch (const std::exception&) {
    RunProgram({"scancel", submission.array_job});  // no shards without their merge
    throw;
  }
  return submission;
}

SlurmWaitResult ReadSlurmOutcome(const std::string& work_dir, int shards) {
  SlurmWaitResult result;
  for (int shard = 0; shard < shards; ++shard) {
    const auto status = ReadStatus(fs::path(work_dir) / ("shard-" + std::to_string(shard) + ".exit"));
    if (!status || *status != 0) result.failed.push_back({shard, status, ShardLogPath(work_dir, shard)});
  }
  result.merge_status = ReadStatus(fs::path(work_dir) / "merge.exit");
  result.merged = result.merge_status == 0;
  return result;
}

std::optional<std::vector<std::string>> JobsInQueue(const std::vector<std::string>& job_ids) {
  std::string list;
  for (const std::string& id : job_ids) list += (list.empty() ? "" : ",") + id;
  // -r: one line per array task; %F is the array's job id (the id of a plain job). The states
  // are named: with -j, squeue would also list jobs ended less than MinJobAge ago.
  const ProgramResult result =
      RunProgram({"squeue", "-h", "-r", "-j", list, "-t", "pending,running,suspended,completing,configuring", "-o", "%F"});
  // Jobs gone from slurmctld's memory are an "Invalid job id": not queued any more.
  if (result.status != 0 && result.output.find("Invalid job id") == std::string::npos) return std::nullopt;
  std::vector<std::string> queued;
  std::istringstream lines(result.output);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty() && line.find_first_not_of("0123456789") == std::string::npos) queued.push_back(line);
  return queued;
}

SlurmWaitResult WaitForSlurm(const SlurmSubmission& submission, int shards, double poll_seconds,
                             const std::function<void(int shards_ended)>& on_poll) {
  int failures = 0;
  for (;;) {
    const auto queued = JobsInQueue({submission.array_job, submission.merge_job});
    // slurmctld busy or restarting: asked again, a few times, before giving up.
    if (!queued && ++failures > 20)
      throw std::runtime_error("squeue keeps failing; follow the jobs " + submission.array_job + " and " +
                               submission.merge_job + " with squeue");
    if (on_poll) {
      int ended = 0;
      for (int shard = 0; shard < shards; ++shard)
        if (fs::exists(fs::path(submission.work_dir) / ("shard-" + std::to_string(shard) + ".exit"))) ++ended;
      on_poll(ended);
    }
    if (queued) failures = 0;
    if (queued && queued->empty()) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_seconds));
  }
  return ReadSlurmOutcome(submission.work_dir, shards);
}

}  // namespace wmrlab

#include "server/cli/study_command.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>

#include "server/cli/run_command.h"
#include "server/live/run_manager.h"
#include "server/research/batch_manager.h"
#include "server/research/slurm_batches.h"
#include "server/research/study_report.h"
#include "server/research/study_runner.h"
#include "server/research/study_spec.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/presets.h"
#include "server/storage/research_store.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kUsage =
    "usage: wmrlab study --list [--studies-dir DIR] [--json]\n"
    "       wmrlab study NAME [--reduced] [--executor local|slurm] [--db FILE | --data-dir D] [--workers N]\n"
    "                   [--out DIR] [--quiet] [--json]\n"
    "  NAME              a study of studies/ (wmrlab study --list), or a path to a study .json file\n"
    "  --reduced         CI's version: the file's \"reduced\" keys replace its own (fewer seeds, a coarser grid)\n"
    "  --executor E      local (default: this machine's workers) or slurm (each group an sbatch array,\n"
    "                    merged into the store as its shards end; --shards N, --partition P, --time T, --work-dir DIR)\n"
    "  --data-dir DIR    the store <DIR>/wmrlab.db (default ./data, as wmrlab serve)\n"
    "  --db FILE         another store file\n"
    "  --workers N       simulation threads (default: the cores)\n"
    "  --out DIR         the report's directory (default reports/NAME)\n"
    "  --studies-dir DIR where the study files are (default: studies/ beside the presets)\n"
    "  --json            print report.json on stdout (default: one line per verdict)\n"
    "Exit status: 0 every verdict as expected, 3 a verdict differs, 2 bad input, 1 interrupted.\n"
    "The study format: docs/studies.md.\n";

std::atomic<bool> g_interrupted{false};
extern "C" void OnStudyInterrupt(int) { g_interrupted.store(true); }

struct Options {
  bool list = false, reduced = false, quiet = false, print_json = false;
  std::string name, executor = "local", data_dir = "data", database, out_dir, studies_dir, partition, time, work_dir;
  int workers = 0, shards = 4;
};

Options Parse(std::span<const std::string> args) {
  Options options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw std::invalid_argument(arg + " needs a value");
      return args[++i];
    };
    auto count = [&](int low, int high) {
      const std::string text = value();
      std::size_t used = 0;
      int parsed = 0;
      try {
        parsed = std::stoi(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != text.size() || parsed < low || parsed > high)
        throw std::invalid_argument(arg + " must be an integer from " + std::to_string(low) + " to " +
                                    std::to_string(high) + ", got \"" + text + "\"");
      return parsed;
    };
    if (arg == "--list") options.list = true;
    else if (arg == "--reduced") options.reduced = true;
    else if (arg == "--quiet") options.quiet = true;
    else if (arg == "--json") options.print_json = true;
    else if (arg == "--executor") options.executor = value();
    else if (arg == "--data-dir") options.data_dir = value();
    else if (arg == "--db") options.database = value();
    else if (arg == "--workers") options.workers = count(1, 256);
    else if (arg == "--shards") options.shards = count(1, 1000);
    else if (arg == "--partition") options.partition = value();
    else if (arg == "--time") options.time = value();
    else if (arg == "--work-dir") options.work_dir = value();
    else if (arg == "--out") options.out_dir = value();
    else if (arg == "--studies-dir") options.studies_dir = value();
    else if (!arg.empty() && arg.front() == '-') throw std::invalid_argument("unknown option " + arg);
    else if (options.name.empty()) options.name = arg;
    else throw std::invalid_argument("one study only (got " + options.name + " and " + arg + ")");
  }
  if (options.executor != "local" && options.executor != "slurm")
    throw std::invalid_argument("--executor must be local or slurm, got \"" + options.executor + "\"");
  if (!options.list && options.name.empty()) throw std::invalid_argument("no study named (wmrlab study --list shows them)");
  if (options.list && !options.name.empty()) throw std::invalid_argument("--list takes no study name");
  for (const std::string& text : {options.partition, options.time})
    if (text.find_first_of("\n\r") != std::string::npos) throw std::invalid_argument("--partition and --time are one line each");
  return options;
}

int List(const fs::path& directory, bool print_json, std::ostream& out, std::ostream& err) {
  const auto listings = ListStudies(directory);
  json list = json::array();
  int broken = 0;
  for (const auto& listing : listings) {
    if (!listing.study) {
      ++broken;
      err << listing.path.string() << ": " << listing.error << "\n";
      list.push_back({{"name", listing.name}, {"error", listing.error}});
      continue;
    }
    const Study& study = *listing.study;
    std::string expected;
    for (const auto& verdict : study.verdicts) {
      // Appended piece by piece: GCC 12's -Wrestrict misreads a chain of + on std::string here.
      if (!expected.empty()) expected.append(",");
      if (study.verdicts.size() > 1) expected.append(verdict.name).append("=");
      expected.append(verdict.expected);
    }
    list.push_back({{"name", study.name}, {"paper", study.paper}, {"where", study.where}, {"title", study.title},
                    {"expected", expected}});
    if (!print_json)
      out << study.name << "\tpaper " << study.paper << "\t" << study.where << "\t" << study.title << "\texpected "
          << expected << "\n";
  }
  if (print_json) out << list.dump(2) << "\n";
  if (listings.empty()) err << "wmrlab study: no study files in " << directory.string() << "\n";
  return broken ? kExitBadInput : kExitFinished;
}

}  // namespace

int StudyCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  for (const auto& arg : args)
    if (arg == "-h" || arg == "--help") {
      out << kUsage;
      return kExitFinished;
    }
  Options options;
  try {
    options = Parse(args);
  } catch (const std::exception& e) {
    err << "wmrlab study: " << e.what() << "\n" << kUsage;
    return kExitBadInput;
  }
  const fs::path studies = options.studies_dir.empty() ? FindStudiesDirectory() : fs::path(options.studies_dir);
  if (options.list) return List(studies, options.print_json, out, err);

  Study study;
  try {
    study = LoadStudy(studies, options.name, options.reduced);
  } catch (const ValidationError& e) {
    const std::string source = options.name.ends_with(".json") ? options.name : (studies / (options.name + ".json")).string();
    for (const auto& issue : e.issues()) err << source << ": " << issue.Message() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    err << "wmrlab study: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (options.database.empty()) options.database = (fs::path(options.data_dir) / "wmrlab.db").string();
  const fs::path out_dir = options.out_dir.empty() ? fs::path("reports") / study.name : fs::path(options.out_dir);
  try {
    const fs::path path(options.database);
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    Store store(options.database);
    StoreWriter writer(store);
    RunManagerOptions run_options;
    run_options.workers = options.workers;
    run_options.keep_worker_for_interactive = false;
    RunManager runs(store, writer, run_options);
    ResearchStore research(store);
    auto presets = std::make_shared<const PresetLibrary>(FindPresetsDirectory());
    BatchManager batches(research, runs, MakePresetLoader(presets, &research));
    std::unique_ptr<SlurmBatches> slurm;
    StudyExecutor executor;
    json extras = json::object();
    executor.name = options.executor;
    if (options.executor == "slurm") {
      SlurmBatchesOptions slurm_options;
      slurm_options.work_root = fs::absolute(options.work_dir.empty() ? fs::path(options.database).parent_path() / "shards"
                                                                      : fs::path(options.work_dir)).lexically_normal().string();
      slurm_options.wmrlab = fs::read_symlink("/proc/self/exe").string();
      slurm = std::make_unique<SlurmBatches>(research, MakePresetLoader(presets, &research), slurm_options);
      extras = {{"executor", "slurm"}, {"shards", options.shards}};
      if (!options.partition.empty()) extras["partition"] = options.partition;
      if (!options.time.empty()) extras["time"] = options.time;
      if (options.workers) extras["workers_per_shard"] = options.workers;
      executor.start = [&](const json& document) { return slurm->Start(document).id; };
      executor.is_active = [&](std::int64_t id) { return slurm->IsActive(id); };
      executor.cancel = [&](std::int64_t id) { slurm->Cancel(id); };
    } else {
      executor.start = [&](const json& document) { return batches.Start(document).id; };
      executor.is_active = [&](std::int64_t id) { return batches.IsActive(id); };
      executor.cancel = [&](std::int64_t id) { batches.Cancel(id); };
    }
    const std::int64_t started_ms = UnixMillisNow();
    const auto begin = std::chrono::steady_clock::now();
    std::vector<std::int64_t> batch_ids;
    try {
      batch_ids = StartStudyBatches(study, executor, extras);
    } catch (const ValidationError& e) {
      for (const auto& issue : e.issues()) err << study.name << ": " << issue.Message() << "\n";
      return kExitBadInput;
    }
    std::signal(SIGINT, OnStudyInterrupt);
    const bool terminal = isatty(STDERR_FILENO) == 1;
    int last_decile = -1;
    const bool completed = WaitForStudyBatches(
        research, executor, batch_ids,
        [&](const json& progress) {
          if (options.quiet) return;
          const double fraction = progress["fraction"];
          char line[200];
          std::snprintf(line, sizeof line, "%s: %5.1f %%  %lld/%lld runs  failed %lld  %.1f s", study.name.c_str(),
                        100 * fraction,
                        static_cast<long long>(progress["done"].get<std::int64_t>() + progress["failed"].get<std::int64_t>()),
                        static_cast<long long>(progress["total"].get<std::int64_t>()),
                        static_cast<long long>(progress["failed"].get<std::int64_t>()),
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
          if (terminal) {
            err << "\r" << line << std::flush;
          } else if (static_cast<int>(fraction * 10) > last_decile) {
            last_decile = static_cast<int>(fraction * 10);
            err << line << "\n";
          }
        },
        &g_interrupted, options.executor == "slurm" ? 1.0 : 0.1);
    if (!options.quiet && terminal) err << "\n";
    if (slurm) slurm->Shutdown();
    batches.Shutdown();
    runs.Shutdown();
    writer.Stop();
    if (!completed) {
      err << "wmrlab study: interrupted; its batches " << json(batch_ids).dump() << " are cancelled\n";
      return kExitRunEndedOtherwise;
    }
    StudyTiming timing;
    timing.started_at_ms = started_ms;
    timing.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
    timing.executor = options.executor;
    const json report = BuildStudyReport(study, CollectStudyResults(study, research, batch_ids), batch_ids, timing);
    WriteStudyReport(out_dir, StudyReportFiles(report));
    if (options.print_json) {
      out << report.dump(2) << "\n";
    } else {
      for (const auto& verdict : report["verdicts"])
      {
        out << study.name;
        if (study.verdicts.size() > 1) out << "/" << verdict["name"].get<std::string>();
        out << ": "
            << VerdictWords(verdict["verdict"]) << " (expected " << VerdictWords(verdict["expected"]) << ")"
            << (verdict["matches_expected"].get<bool>() ? "" : "  DIFFERS") << ": " << verdict["reason"].get<std::string>()
            << "\n";
      }
      out << "report: " << (out_dir / "report.md").string() << "\n";
    }
    return report["matches_expected"].get<bool>() ? kExitFinished : kExitVerdictDiffers;
  } catch (const std::exception& e) {
    err << "wmrlab study: " << e.what() << "\n";
    return kExitRunEndedOtherwise;
  }
}

}  // namespace wmrlab

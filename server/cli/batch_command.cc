#include "server/cli/batch_command.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "server/research/batch_manager.h"
#include "server/scenarios/preset_directory.h"
#include "server/storage/research_store.h"
#include "server/cli/run_command.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/scenarios/json_file.h"
#include "server/scenarios/presets.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

constexpr const char* kUsage =
    "usage: wmrlab batch <batch.json> [--data-dir ./data] [--db FILE] [--workers N] [--quiet]\n"
    "  <batch.json>      {\"base\": {\"preset\": ...}, \"mode\": grid|random|lhs|list, \"parameters\": [...], \"seeds\": ...}\n"
    "                    (docs/research-api.md)\n"
    "  --data-dir DIR    the store <DIR>/wmrlab.db (default ./data, as wmrlab serve)\n"
    "  --db FILE         another store file\n"
    "  --workers N       simulation threads (default: the cores)\n"
    "  --quiet           no progress output\n"
    "  --controller-cmd \"CMD\"  the command of the members' external controller: one process per member\n"
    "Exit status: 0 every member finished, 1 some did not, 2 bad input.\n";

std::atomic<bool> g_interrupted{false};
extern "C" void OnInterrupt(int) { g_interrupted.store(true); }

std::string Bar(double fraction, int width) {
  const int filled = static_cast<int>(fraction * width + 0.5);
  return std::string(static_cast<std::size_t>(filled), '#') + std::string(static_cast<std::size_t>(width - filled), '.');
}

}  // namespace

int BatchCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  std::string file, data_dir = "data", database, controller_command;
  int workers = 0;
  bool quiet = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw std::invalid_argument(arg + " needs a value");
      return args[++i];
    };
    try {
      if (arg == "-h" || arg == "--help") {
        out << kUsage;
        return kExitFinished;
      } else if (arg == "--data-dir") {
        data_dir = value();
      } else if (arg == "--db") {
        database = value();
      } else if (arg == "--workers") {
        workers = std::stoi(value());
        if (workers < 1 || workers > 256) throw std::invalid_argument("--workers must be from 1 to 256");
      } else if (arg == "--quiet") {
        quiet = true;
      } else if (arg == "--controller-cmd") {
        controller_command = value();
        if (controller_command.empty()) throw std::invalid_argument("--controller-cmd needs a command line");
      } else if (!arg.empty() && arg.front() == '-') {
        throw std::invalid_argument("unknown option " + arg);
      } else if (file.empty()) {
        file = arg;
      } else {
        throw std::invalid_argument("one batch file only (got " + file + " and " + arg + ")");
      }
    } catch (const std::exception& e) {
      err << "wmrlab batch: " << e.what() << "\n" << kUsage;
      return kExitBadInput;
    }
  }
  if (file.empty()) {
    err << "wmrlab batch: no batch file\n" << kUsage;
    return kExitBadInput;
  }
  json document;
  try {
    document = ReadJsonFile(file);
  } catch (const std::exception& e) {
    err << "wmrlab batch: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (database.empty()) database = (std::filesystem::path(data_dir) / "wmrlab.db").string();
  try {
    const std::filesystem::path path(database);
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
    Store store(database);
    StoreWriter writer(store);
    RunManagerOptions run_options;
    run_options.workers = workers;
    run_options.keep_worker_for_interactive = false;  // only the batch runs here
    run_options.controller_command = controller_command;  // each external member starts its own
    RunManager runs(store, writer, run_options);
    ResearchStore research(store);
    auto presets = std::make_shared<const PresetLibrary>(FindPresetsDirectory());
    BatchManager batches(research, runs, MakePresetLoader(presets, &research));
    BatchManager::Started started;
    try {
      started = batches.Start(document);
    } catch (const ValidationError& e) {
      for (const auto& issue : e.issues()) err << file << ": " << issue.Message() << "\n";
      return kExitBadInput;
    }
    std::signal(SIGINT, OnInterrupt);
    const bool terminal = isatty(STDERR_FILENO) == 1;
    int last_decile = -1;
    const auto begin = std::chrono::steady_clock::now();
    bool cancel_sent = false;
    json batch;
    for (;;) {
      const bool ended = batches.WaitUntilEnded(started.id, terminal ? 0.1 : 0.5);
      if (g_interrupted.load() && !cancel_sent) {
        batches.Cancel(started.id);
        cancel_sent = true;
      }
      batch = BatchJson(*research.GetBatch(started.id), false);
      const json& progress = batch["progress"];
      const double fraction = progress["fraction"];
      if (!quiet) {
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
        char line[200];
        std::snprintf(line, sizeof line, "[%s] %5.1f %%  %lld/%lld  running %lld  failed %lld  %.1f s  ETA %s",
                      Bar(fraction, 30).c_str(), 100.0 * fraction,
                      static_cast<long long>(progress["done"].get<std::int64_t>() + progress["failed"].get<std::int64_t>()),
                      static_cast<long long>(progress["total"].get<std::int64_t>()),
                      static_cast<long long>(progress["running"].get<std::int64_t>()),
                      static_cast<long long>(progress["failed"].get<std::int64_t>()), elapsed,
                      progress["eta_seconds"].is_number()
                          ? (std::to_string(static_cast<int>(progress["eta_seconds"].get<double>())) + " s").c_str()
                          : "?");
        if (terminal) {
          err << "\r" << line << std::flush;
        } else if (static_cast<int>(fraction * 10) > last_decile) {
          last_decile = static_cast<int>(fraction * 10);
          err << line << "\n";
        }
      }
      if (ended) break;
    }
    if (!quiet && terminal) err << "\n";
    batches.Shutdown();
    runs.Shutdown();
    writer.Stop();
    out << batch.dump(2) << "\n";
    const bool all_finished = batch["status"] == "finished" && batch["progress"]["failed"] == 0;
    return all_finished ? kExitFinished : kExitRunEndedOtherwise;
  } catch (const std::exception& e) {
    err << "wmrlab batch: " << e.what() << "\n";
    return kExitBadInput;
  }
}

}  // namespace wmrlab

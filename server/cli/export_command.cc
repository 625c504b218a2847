#include "server/cli/export_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>

#include "server/api/series_stream.h"
#include "server/cli/run_command.h"
#include "server/foxglove/mcap_export.h"
#include "server/storage/store.h"

namespace wmrlab {
namespace {

constexpr const char* kUsage =
    "usage: wmrlab export RUN_ID [--format mcap|json] [--data-dir ./data] [--db FILE] [--out FILE|-]\n"
    "  RUN_ID            the stored run (GET /api/runs lists them)\n"
    "  --format F        mcap (default; opens in Foxglove/Lichtblick, docs/foxglove.md) or json\n"
    "                    (the document of GET /api/runs/{id}/export)\n"
    "  --data-dir DIR    the store <DIR>/wmrlab.db (default ./data, as wmrlab serve)\n"
    "  --db FILE         another store file\n"
    "  --out FILE        where to write (default run-<id>.mcap or .json here); - for stdout\n"
    "Exit status: 0 written, 1 the export failed, 2 bad input.\n";

struct ExportOptions {
  std::int64_t run_id = 0;
  std::string format = "mcap", data_dir = "data", database, out_path;
};

std::int64_t ParsePositiveId(const std::string& text) {
  std::size_t used = 0;
  long long id = 0;
  try {
    id = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || id < 1) throw std::invalid_argument("RUN_ID must be a positive integer, got '" + text + "'");
  return id;
}

// Pieces from `next` into `sink` until it says the body is complete.
void Drain(const std::function<std::optional<std::string>()>& next, std::ostream& sink) {
  while (std::optional<std::string> piece = next()) {
    sink.write(piece->data(), static_cast<std::streamsize>(piece->size()));
    if (!sink) throw std::runtime_error("writing failed (disk full?)");
  }
  sink.flush();
  if (!sink) throw std::runtime_error("writing failed (disk full?)");
}

}  // namespace

int ExportCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  ExportOptions options;
  bool have_id = false;
  try {
    for (std::size_t i = 0; i < args.size(); ++i) {
      const std::string& arg = args[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.size()) throw std::invalid_argument(arg + " needs a value");
        return args[++i];
      };
      if (arg == "-h" || arg == "--help") {
        out << kUsage;
        return kExitFinished;
      } else if (arg == "--format") {
        options.format = value();
        if (options.format != "mcap" && options.format != "json")
          throw std::invalid_argument("--format must be mcap or json, got '" + options.format + "'");
      } else if (arg == "--data-dir") {
        options.data_dir = value();
      } else if (arg == "--db") {
        options.database = value();
      } else if (arg == "--out") {
        options.out_path = value();
      } else if (arg.size() > 1 && arg.front() == '-') {
        throw std::invalid_argument("unknown option " + arg);
      } else if (!have_id) {
        options.run_id = ParsePositiveId(arg);
        have_id = true;
      } else {
        throw std::invalid_argument("one RUN_ID only (got " + std::to_string(options.run_id) + " and " + arg + ")");
      }
    }
    if (!have_id) throw std::invalid_argument("no RUN_ID");
  } catch (const std::exception& e) {
    err << "wmrlab export: " << e.what() << "\n" << kUsage;
    return kExitBadInput;
  }
  if (options.database.empty()) options.database = (std::filesystem::path(options.data_dir) / "wmrlab.db").string();
  if (!std::filesystem::exists(options.database)) {
    err << "wmrlab export: no store at " << options.database << " (--db FILE or --data-dir DIR)\n";
    return kExitBadInput;
  }
  if (options.out_path.empty()) options.out_path = "run-" + std::to_string(options.run_id) + "." + options.format;

  std::filesystem::path partial;
  try {
    Store store(options.database);
    std::optional<RunRecord> run = store.GetRun(options.run_id);
    std::optional<SeriesPlan> plan = run ? store.PlanSeries(options.run_id, SeriesQuery{}) : std::nullopt;
    if (!run || !plan) {
      err << "wmrlab export: no run " << options.run_id << " in " << options.database << "\n";
      return kExitBadInput;
    }
    std::function<std::optional<std::string>()> next;
    std::shared_ptr<McapRunExport> mcap;
    std::shared_ptr<BodyProducer> json_body;
    if (options.format == "mcap") {
      mcap = std::make_shared<McapRunExport>(store, std::move(*run), std::move(*plan));
      next = [mcap] { return mcap->Next(); };
    } else {
      json_body = MakeExportProducer(store, std::move(*run), std::move(*plan));
      next = [json_body] { return json_body->Next(); };
    }
    if (options.out_path == "-") {
      Drain(next, out);
    } else {
      const std::filesystem::path target(options.out_path);
      partial = target;
      partial += ".partial";
      std::ofstream file(partial, std::ios::binary | std::ios::trunc);
      if (!file) throw std::runtime_error("cannot write " + partial.string());
      Drain(next, file);
      file.close();
      if (!file) throw std::runtime_error("writing " + partial.string() + " failed (disk full?)");
      std::filesystem::rename(partial, target);
      partial.clear();
      err << "wmrlab export: run " << options.run_id << " -> " << target.string() << " ("
          << std::filesystem::file_size(target) << " bytes";
      if (mcap) err << ", " << mcap->messages_written() << " messages";
      err << ")\n";
    }
  } catch (const std::exception& e) {
    std::error_code ignored;
    if (!partial.empty()) std::filesystem::remove(partial, ignored);
    err << "wmrlab export: " << e.what() << "\n";
    return kExitRunEndedOtherwise;
  }
  return kExitFinished;
}

}  // namespace wmrlab

#include "server/serve_command.h"

#include "server/batch_manager.h"
#include "server/research_store.h"
#include "server/tuning_manager.h"

#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>

#include "server/api_routes.h"
#include "server/catalog_json.h"
#include "server/preset_directory.h"
#include "server/run_manager.h"
#include "server/router.h"
#include "server/static_files.h"
#include "server/store.h"
#include "server/store_writer.h"
#include "server/version.h"

namespace wmrlab {
namespace {

constexpr const char* kUsage =
    "usage: wmrlab serve [--host 127.0.0.1] [--port 8080] [--data-dir ./data] [--web DIR] [--threads N]\n"
    "                    [--workers N] [--db FILE]\n"
    "  --host IP        address to listen on (default 127.0.0.1; others need WMRLAB_TOKEN); alias --address\n"
    "  --port N         TCP port, 0 for any free one (default 8080)\n"
    "  --data-dir DIR   where the run store <DIR>/wmrlab.db lives, created if missing (default ./data)\n"
    "  --db FILE        another store file instead of <data-dir>/wmrlab.db\n"
    "  --web DIR        dashboard files (default the source tree's web/)\n"
    "  --threads N      I/O threads (default 2)\n"
    "  --workers N      simulations run at once, the rest queue (default: one per core)\n"
    "  --max-connections N             live HTTP + WebSocket connections (default 256; lowered to fit\n"
    "                                  ulimit -n); beyond: 503 too_many_connections\n"
    "  --max-connections-per-client N  of them from one client address (default 32)\n"
    "environment: WMRLAB_HOST, WMRLAB_PORT, WMRLAB_DATA_DIR (defaults for the options above);\n"
    "             WMRLAB_TOKEN  token required by mutating routes and WebSocket upgrades\n"
    "             WMRLAB_MAX_CONNECTIONS, WMRLAB_MAX_CONNECTIONS_PER_CLIENT (the connection caps)\n";

long long ParseNumber(const std::string& option, const std::string& text, long long minimum, long long maximum) {
  long long value = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size() || value < minimum ||
      value > maximum)
    throw std::invalid_argument(option + " must be an integer from " + std::to_string(minimum) + " to " +
                                std::to_string(maximum) + ", got '" + text + "'");
  return value;
}

}  // namespace

ServeOptions ParseServeOptions(std::span<const std::string> args) {
  ServeOptions options;
  options.http.handle_signals = true;
  // About half a second of 30 Hz frames: a slow viewer loses old frames rather than lagging.
  options.http.websocket_send_buffer = std::size_t{32} << 10;
  if (const char* token = std::getenv("WMRLAB_TOKEN")) options.http.token = token;
  auto environment = [](const char* name) -> std::optional<std::string> {
    const char* value = std::getenv(name);
    if (!value || !*value) return std::nullopt;
    return std::string(value);
  };
  if (auto host = environment("WMRLAB_HOST")) options.http.address = *host;
  if (auto port = environment("WMRLAB_PORT"))
    options.http.port = static_cast<unsigned short>(ParseNumber("WMRLAB_PORT", *port, 0, 65535));
  if (auto dir = environment("WMRLAB_DATA_DIR")) options.data_dir = *dir;
  if (auto cap = environment("WMRLAB_MAX_CONNECTIONS"))
    options.http.max_connections = static_cast<std::size_t>(ParseNumber("WMRLAB_MAX_CONNECTIONS", *cap, 1, 1000000));
  if (auto cap = environment("WMRLAB_MAX_CONNECTIONS_PER_CLIENT"))
    options.http.max_connections_per_client =
        static_cast<std::size_t>(ParseNumber("WMRLAB_MAX_CONNECTIONS_PER_CLIENT", *cap, 1, 1000000));
  std::optional<std::string> database;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string option = args[i];
    std::string value;
    bool has_value = false;
    if (const std::size_t equals = option.find('='); option.rfind("--", 0) == 0 && equals != option.npos) {
      value = option.substr(equals + 1);
      option = option.substr(0, equals);
      has_value = true;
    }
    auto take_value = [&]() -> std::string {
      if (has_value) return value;
      if (i + 1 >= args.size()) throw std::invalid_argument(option + " needs a value");
      return args[++i];
    };
    if (option == "--db") database = take_value();
    else if (option == "--address" || option == "--host") options.http.address = take_value();
    else if (option == "--data-dir") options.data_dir = take_value();
    else if (option == "--workers") options.workers = static_cast<int>(ParseNumber(option, take_value(), 1, 256));
    else if (option == "--port") options.http.port = static_cast<unsigned short>(ParseNumber(option, take_value(), 0, 65535));
    else if (option == "--web") options.web_root = take_value();
    else if (option == "--threads") options.http.threads = static_cast<int>(ParseNumber(option, take_value(), 1, 64));
    else if (option == "--max-connections")
      options.http.max_connections = static_cast<std::size_t>(ParseNumber(option, take_value(), 1, 1000000));
    else if (option == "--max-connections-per-client")
      options.http.max_connections_per_client = static_cast<std::size_t>(ParseNumber(option, take_value(), 1, 1000000));
    else throw std::invalid_argument("unknown option '" + args[i] + "'");
  }
  if (options.data_dir.empty()) throw std::invalid_argument("--data-dir must not be empty");
  if (database && database->empty()) throw std::invalid_argument("--db must not be empty");
  options.database = database ? *database : (std::filesystem::path(options.data_dir) / "wmrlab.db").string();
  return options;
}

int ServeCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
  for (const auto& arg : args) {
    if (arg == "-h" || arg == "--help") {
      out << kUsage;
      return 0;
    }
  }
  ServeOptions options;
  try {
    options = ParseServeOptions(args);
  } catch (const std::invalid_argument& e) {
    err << "wmrlab serve: " << e.what() << "\n" << kUsage;
    return 2;
  }

  try {
    const std::filesystem::path database(options.database);
    if (database.has_parent_path()) std::filesystem::create_directories(database.parent_path());
    Store store(options.database);
    if (store.recovered_interrupted() > 0)
      out << "wmrlab serve: marked " << store.recovered_interrupted()
          << " run(s) left running by the previous server as interrupted\n";
    StoreWriter writer(store);
    RunManager runs(store, writer, RunManagerOptions{options.workers});
    ResearchStore research(store);
    auto presets = std::make_shared<const PresetLibrary>(FindPresetsDirectory());
    BatchManager batches(research, runs, MakePresetLoader(presets, &research));
    TuningManager tunings(research, runs, MakePresetLoader(presets, &research));

    auto context = std::make_shared<ApiContext>();
    context->store = &store;
    context->writer = &writer;
    context->catalog = [] { return BuiltInCatalog(); };
    context->version = CodeVersion();
    context->runs = &runs;
    context->presets = presets;
    context->research = &research;
    context->batches = &batches;
    context->tunings = &tunings;

    RouterOptions router_options;
    router_options.token = options.http.token;
    std::error_code ec;
    if (std::filesystem::is_directory(options.web_root, ec)) {
      router_options.static_files = std::make_shared<StaticFiles>(options.web_root);
    } else {
      err << "wmrlab serve: no dashboard directory at " << options.web_root << "; serving the API only\n";
    }
    auto router = std::make_shared<const Router>(ApiRoutes(context), ApiWebSocketRoutes(context), router_options);

    HttpServer server(options.http, router);
    server.Start();
    out << "wmrlab serve: listening on http://" << options.http.address << ":" << server.port() << "/ (store "
        << options.database << ")" << std::endl;
    out << "wmrlab serve: at most " << server.effective_max_connections() << " connections, "
        << options.http.max_connections_per_client << " per client address" << std::endl;
    server.Wait();  // until SIGINT/SIGTERM
    // Batches and tunings first (they would submit more), then the runs: running and queued
    // ones become interrupted; their samples so far are written.
    batches.Shutdown();
    tunings.Shutdown();
    runs.Shutdown();
    writer.Stop();
    const StoreWriterStats stats = writer.stats();
    out << "wmrlab serve: stopped (" << stats.samples_written << " samples written, " << stats.samples_dropped
        << " dropped, " << stats.failed_transactions << " failed transactions)" << std::endl;
    return 0;
  } catch (const std::exception& e) {
    err << "wmrlab serve: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace wmrlab

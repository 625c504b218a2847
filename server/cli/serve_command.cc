#include "server/cli/serve_command.h"

#include "server/research/batch_manager.h"
#include "server/research/slurm_batches.h"
#include "server/research/study_manager.h"
#include "server/storage/research_store.h"
#include "server/research/tuning_manager.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>

#include "server/api/api_routes.h"
#include "server/api/catalog_json.h"
#include "server/common/version.h"
#include "server/foxglove/foxglove_server.h"
#include "server/live/run_manager.h"
#include "server/scenarios/preset_directory.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/host_allowlist.h"
#include "server/transport/request_pool.h"
#include "server/transport/router.h"
#include "server/transport/static_files.h"

namespace wmrlab {
namespace {

constexpr const char* kUsage =
    "usage: wmrlab serve [--host 127.0.0.1] [--port 8080] [--data-dir ./data] [--web DIR] [--threads N]\n"
    "                    [--workers N] [--db FILE] [--max-queued-runs N]\n"
    "  --host IP        address to listen on (default 127.0.0.1; others need WMRLAB_TOKEN); alias --address\n"
    "  --port N         TCP port, 0 for any free one (default 8080)\n"
    "  --data-dir DIR   where the run store <DIR>/wmrlab.db lives, created if missing (default ./data)\n"
    "  --db FILE        another store file instead of <data-dir>/wmrlab.db\n"
    "  --web DIR        dashboard files (default the source tree's web/)\n"
    "  --threads N      I/O threads (default 2)\n"
    "  --workers N      batch and tuning runs at once (default: one per core); one more thread is\n"
    "                   kept for runs started by hand, so those never wait behind a sweep\n"
    "  --max-queued-runs N  interactive runs that may wait for a worker; beyond, 429 too_many_queued\n"
    "                   (default 1000; env WMRLAB_MAX_QUEUED_RUNS)\n"
    "  --max-samples-per-run N  refuse (400 over_budget) a run that would record more samples\n"
    "                   (default 20000000; 0 = no limit); env WMRLAB_MAX_SAMPLES_PER_RUN\n"
    "  --max-store-bytes N  at or above this store size new runs get 507 storage_full and running\n"
    "                   ones end storage_full (default 8589934592 = 8 GiB; 0 = no cap); env WMRLAB_MAX_STORE_BYTES\n"
    "  --run-time-limit S  wall-clock seconds a run may take before it ends as timeout\n"
    "                   (default 3600; 0 = none); env WMRLAB_RUN_TIME_LIMIT\n"
    "  --allowed-host NAME  another name[:port] the server answers to (repeatable; without a port: the\n"
    "                   bound one); others get 421 misdirected_host. Always: 127.0.0.1, localhost, [::1]\n"
    "  --allow-origin ORIGIN  a foreign web page (scheme://host[:port], e.g. https://app.foxglove.dev) whose\n"
    "                   WebSocket upgrades to /foxglove are taken (repeatable); every other foreign Origin\n"
    "                   gets 403 cross_origin, and REST routes never take it\n"
    "  --max-viewers-per-run N  live viewers of one run (default 16; beyond: 503 too_many_viewers)\n"
    "  --viewer-idle-timeout S  close a viewer with no message either way for S seconds (default 300; 0: never)\n"
    "  --max-connections N             live HTTP + WebSocket connections (default 256; lowered to fit\n"
    "                                  ulimit -n); beyond: 503 too_many_connections\n"
    "  --max-connections-per-client N  of them from one client address (default 32)\n"
    "  --allow-controller-command NAME=CMD  a command an external controller's scenario may name\n"
    "                   (/controller/params/command = NAME); the server starts CMD (under /bin/sh -c)\n"
    "                   for each such run, batch member and tuning trial (repeatable)\n"
    "environment: WMRLAB_HOST, WMRLAB_PORT, WMRLAB_DATA_DIR, WMRLAB_ALLOWED_HOSTS (comma-separated),\n"
    "             WMRLAB_MAX_VIEWERS_PER_RUN, WMRLAB_VIEWER_IDLE_TIMEOUT (defaults for the options above);\n"
    "             WMRLAB_MAX_CONNECTIONS, WMRLAB_MAX_CONNECTIONS_PER_CLIENT;\n"
    "             WMRLAB_TOKEN  token required on every route but /api/health and the dashboard's files\n";

// The largest figure a budget option takes (about 9.2e18; the budgets are 64-bit).
constexpr long long kMaxBudgetOption = std::numeric_limits<long long>::max();

long long ParseNumber(const std::string& option, const std::string& text, long long minimum, long long maximum) {
  long long value = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size() || value < minimum ||
      value > maximum)
    throw std::invalid_argument(option + " must be an integer from " + std::to_string(minimum) + " to " +
                                std::to_string(maximum) + ", got '" + text + "'");
  return value;
}

// "a.example, b.example:8080" -> {"a.example", "b.example:8080"}; empty items are skipped.
std::vector<std::string> SplitNames(const std::string& text) {
  std::vector<std::string> names;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    std::string name = text.substr(start, comma - start);
    name.erase(0, name.find_first_not_of(" \t"));
    name.erase(name.find_last_not_of(" \t") + 1);
    if (!name.empty()) names.push_back(std::move(name));
    start = comma + 1;
  }
  return names;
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
  if (auto queued = environment("WMRLAB_MAX_QUEUED_RUNS"))
    options.max_queued_runs = static_cast<std::size_t>(ParseNumber("WMRLAB_MAX_QUEUED_RUNS", *queued, 1, 1000000));
  if (auto value = environment("WMRLAB_MAX_SAMPLES_PER_RUN"))
    options.max_samples_per_run = static_cast<std::uint64_t>(ParseNumber("WMRLAB_MAX_SAMPLES_PER_RUN", *value, 0, kMaxBudgetOption));
  if (auto value = environment("WMRLAB_MAX_STORE_BYTES"))
    options.max_store_bytes = ParseNumber("WMRLAB_MAX_STORE_BYTES", *value, 0, kMaxBudgetOption);
  if (auto value = environment("WMRLAB_RUN_TIME_LIMIT"))
    options.run_time_limit_seconds = static_cast<double>(ParseNumber("WMRLAB_RUN_TIME_LIMIT", *value, 0, kMaxBudgetOption));
  if (auto hosts = environment("WMRLAB_ALLOWED_HOSTS")) options.allowed_hosts = SplitNames(*hosts);
  if (auto viewers = environment("WMRLAB_MAX_VIEWERS_PER_RUN"))
    options.max_viewers_per_run = static_cast<std::size_t>(ParseNumber("WMRLAB_MAX_VIEWERS_PER_RUN", *viewers, 1, 100000));
  if (auto idle = environment("WMRLAB_VIEWER_IDLE_TIMEOUT"))
    options.viewer_idle_timeout = std::chrono::seconds(ParseNumber("WMRLAB_VIEWER_IDLE_TIMEOUT", *idle, 0, 604800));
  bool allowed_hosts_given = false;  // the command line's names replace the environment's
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
    else if (option == "--max-queued-runs")
      options.max_queued_runs = static_cast<std::size_t>(ParseNumber(option, take_value(), 1, 1000000));
    else if (option == "--max-samples-per-run")
      options.max_samples_per_run = static_cast<std::uint64_t>(ParseNumber(option, take_value(), 0, kMaxBudgetOption));
    else if (option == "--max-store-bytes") options.max_store_bytes = ParseNumber(option, take_value(), 0, kMaxBudgetOption);
    else if (option == "--run-time-limit")
      options.run_time_limit_seconds = static_cast<double>(ParseNumber(option, take_value(), 0, kMaxBudgetOption));
    else if (option == "--allowed-host") {
      if (!allowed_hosts_given) options.allowed_hosts.clear();
      allowed_hosts_given = true;
      options.allowed_hosts.push_back(take_value());
    }
    else if (option == "--allow-origin") options.allowed_origins.push_back(take_value());
    else if (option == "--max-viewers-per-run")
      options.max_viewers_per_run = static_cast<std::size_t>(ParseNumber(option, take_value(), 1, 100000));
    else if (option == "--viewer-idle-timeout")
      options.viewer_idle_timeout = std::chrono::seconds(ParseNumber(option, take_value(), 0, 604800));
    else if (option == "--max-connections")
      options.http.max_connections = static_cast<std::size_t>(ParseNumber(option, take_value(), 1, 1000000));
    else if (option == "--max-connections-per-client")
      options.http.max_connections_per_client = static_cast<std::size_t>(ParseNumber(option, take_value(), 1, 1000000));
    else if (option == "--allow-controller-command") {
      const std::string assignment = take_value();
      const std::size_t equals = assignment.find('=');
      const std::string name = assignment.substr(0, std::min(equals, assignment.size()));
      bool plain = !name.empty() && name.size() <= 64;
      for (char c : name) plain = plain && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.');
      if (equals == std::string::npos || !plain || equals + 1 >= assignment.size())
        throw std::invalid_argument("--allow-controller-command must be NAME=CMD with NAME of [A-Za-z0-9_.-] (at most 64) "
                                    "and a command, got '" + assignment + "'");
      options.controller_commands[name] = assignment.substr(equals + 1);
    }
    else throw std::invalid_argument("unknown option '" + args[i] + "'");
  }
  HostAllowlist{options.allowed_hosts};  // throws std::invalid_argument naming a bad --allowed-host
  OriginAllowlist{options.allowed_origins};  // ... and a bad --allow-origin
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
    store.SetMaxBytes(options.max_store_bytes);
    if (store.recovered_interrupted() > 0)
      out << "wmrlab serve: marked " << store.recovered_interrupted()
          << " run(s) left running by the previous server as interrupted\n";
    StoreWriter writer(store);
    RunManagerOptions run_options;
    run_options.workers = options.workers;
    run_options.max_queued_runs = options.max_queued_runs;
    run_options.max_samples_per_run = options.max_samples_per_run;
    run_options.run_time_limit_seconds = options.run_time_limit_seconds;
    run_options.controller_commands = options.controller_commands;
    RunManager runs(store, writer, run_options);
    ResearchStore research(store);
    auto presets = std::make_shared<const PresetLibrary>(FindPresetsDirectory());
    BatchManager batches(research, runs, MakePresetLoader(presets, &research));
    TuningManager tunings(research, runs, MakePresetLoader(presets, &research));
    // POST /api/batches with "executor": "slurm" (docs/scale-out.md): shards in Slurm, merged here.
    SlurmBatches slurm_batches(research, MakePresetLoader(presets, nullptr),
                               {std::filesystem::absolute(std::filesystem::path(options.database).parent_path() / "shards")
                                    .lexically_normal()
                                    .string(),
                                std::filesystem::read_symlink("/proc/self/exe").string(), 2.0});

    // POST /api/studies (docs/studies.md): a study's groups run as batches of the managers above.
    StudyManager studies(research, batches, &slurm_batches, FindStudiesDirectory());
    // One thread sends stored runs to viewers (bounded: 16 waiting; beyond, the viewer is told
    // "busy"); destroyed before the store and the context it reads.
    RequestPool history_pool(1, 16);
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
    context->slurm_batches = &slurm_batches;
    context->studies = &studies;
    context->max_viewers_per_run = options.max_viewers_per_run;
    context->viewer_idle_timeout = options.viewer_idle_timeout;
    context->history_pool = &history_pool;

    RouterOptions router_options;
    router_options.token = options.http.token;
    router_options.allowed_hosts = options.allowed_hosts;
    router_options.allowed_origins = options.allowed_origins;
    std::error_code ec;
    if (std::filesystem::is_directory(options.web_root, ec)) {
      router_options.static_files = std::make_shared<StaticFiles>(options.web_root);
    } else {
      err << "wmrlab serve: no dashboard directory at " << options.web_root << "; serving the API only\n";
    }
    std::vector<WebSocketRoute> websocket_routes = ApiWebSocketRoutes(context);
    websocket_routes.push_back(FoxgloveWebSocketRoute({&runs, &store, MakeRunChannelSet, options.max_viewers_per_run,
                                                       options.viewer_idle_timeout, CodeVersion(), &history_pool}));
    auto router = std::make_shared<const Router>(ApiRoutes(context), std::move(websocket_routes), router_options);

    HttpServer server(options.http, router);
    server.Start();
    out << "wmrlab serve: listening on http://" << options.http.address << ":" << server.port() << "/ (store "
        << options.database << ")" << std::endl;
    out << "wmrlab serve: at most " << server.effective_max_connections() << " connections, "
        << options.http.max_connections_per_client << " per client address" << std::endl;
    server.Wait();  // until SIGINT/SIGTERM
    // Batches and tunings first (they would submit more), then the runs: running and queued
    // ones become interrupted; their samples so far are written.
    studies.Shutdown();
    batches.Shutdown();
    slurm_batches.Shutdown();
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

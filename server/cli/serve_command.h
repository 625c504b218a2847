#pragma once
// `wmrlab serve [--host 127.0.0.1] [--port 8080] [--data-dir ./data] [--web DIR] [--threads N]
//               [--workers N] [--db FILE]`
// Environment: WMRLAB_HOST, WMRLAB_PORT, WMRLAB_DATA_DIR (the command line wins over them).
// Budgets: --max-samples-per-run N, --max-store-bytes N, --run-time-limit S (env
// WMRLAB_MAX_SAMPLES_PER_RUN, WMRLAB_MAX_STORE_BYTES, WMRLAB_RUN_TIME_LIMIT).
// The store is <data-dir>/wmrlab.db unless --db names another file; --address is an alias of
// --host.
//
// Opens (or creates) the run store, marks runs a previous server left running as interrupted,
// starts the one store writer thread, the simulation workers (server/live/run_manager.h) and the HTTP +
// WebSocket server, and serves until SIGINT or SIGTERM, then stops gracefully: connections
// closed, running and queued runs recorded as interrupted, queued samples written.
// The token (required to listen on a non-loopback address; then needed on every route but
// /api/health and the dashboard's files) comes from the WMRLAB_TOKEN environment variable, never
// the command line, where other users could read it in the process list. The server answers
// only to 127.0.0.1, localhost, [::1], its bound address and --allowed-host names (421 else).
//
// Exit status: 0 after a signal-initiated stop, 1 when the store or server cannot start, 2 bad
// usage.

#include <cstdint>
#include <chrono>
#include <iosfwd>
#include <span>
#include <map>
#include <string>
#include <vector>

#include "server/transport/http_server.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {

struct ServeOptions {
  std::string data_dir = "data";
  std::string database = "data/wmrlab.db";  // <data_dir>/wmrlab.db unless --db
  int workers = 0;                          // 0: one per core
  std::size_t max_queued_runs = 1000;       // interactive runs waiting for a worker (beyond: 429)
  // Budgets (server/live/run_budget.h, server/storage/store.h, server/live/run_manager.h); 0 = none.
  std::uint64_t max_samples_per_run = 20'000'000;
  std::int64_t max_store_bytes = std::int64_t{8} << 30;
  double run_time_limit_seconds = 3600;
  std::string web_root = std::string(WMRLAB_SOURCE_DIR) + "/web";
  HttpServerOptions http;
  // Transport: names the server answers to beside the loopback ones (--allowed-host,
  // WMRLAB_ALLOWED_HOSTS), live viewers per run, idle viewer timeout (0: none).
  // --allow-controller-command NAME=CMD: commands an external controller's scenario may name
  // (/controller/params/command = NAME); the server starts CMD under /bin/sh -c, one per run.
  std::map<std::string, std::string> controller_commands;
  std::vector<std::string> allowed_hosts;
  std::size_t max_viewers_per_run = 16;
  std::chrono::seconds viewer_idle_timeout{300};
};

// `args` are the words after "serve". Shaped like the other entries of main.cc's subcommand
// table.
int ServeCommand(std::span<const std::string> args, std::ostream& out, std::ostream& err);

// Parses `args` into options (token from the environment); throws std::invalid_argument with a
// message naming the option on bad usage. Exposed for tests.
ServeOptions ParseServeOptions(std::span<const std::string> args);

}  // namespace wmrlab

// Batch and compare benchmarks, ending with one JSON line of the figures:
//
//   baseline  one rmpc-cascade run of the sweep's scenario built and run in-process without
//             sinks (the simulation alone), median of 3: the unit every ratio below uses
//   sweep     a grid batch of N members (default 1000) of that scenario (duration D, default 60
//             s; outer k1 x k2 varied) through BatchManager -> RunManager (2 workers) -> the
//             store, recording at 10 Hz: wall time, runs/s, each member's wall time (median,
//             p99) and the ratio wall / (N x baseline / workers), 1.0 = perfect scaling with no
//             store or scheduling overhead
//   compare   GET /api/compare?ids=<50 of the sweep's runs> over loopback, 50 times: latency
//             median and p99 (goal <= 200 ms)
//
// Usage: bench_batch [members (default 1000)] [duration s (default 60)] [workers (default 2)]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "server/api/api_routes.h"
#include "server/common/beast.h"
#include "server/live/run_manager.h"
#include "server/research/batch_manager.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/presets.h"
#include "server/storage/research_store.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/http_server.h"
#include "sim/simulator.h"
#include "tests/server/transport/loopback_clients.h"

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const std::size_t index = std::min(values.size() - 1, static_cast<std::size_t>(q * static_cast<double>(values.size() - 1) + 0.5));
  return values[index];
}

int GetStatus(unsigned short port, const std::string& target, std::string* body) {
  const auto response = wmrlab::testing::SendOnce(port, http::verb::get, target);
  if (body) *body = response.body();
  return static_cast<int>(response.result_int());
}

// The sweep's side of the house, owned in construction order and shut down in reverse: the store,
// its writer, a run manager whose workers all serve the sweep, the research tables and the batch
// manager (what `wmrlab batch` runs headless, here with the figures taken around it).
struct SweepStack {
  SweepStack(const std::string& database, int workers, const std::shared_ptr<const wmrlab::PresetLibrary>& presets)
      : store(database),
        writer(store),
        runs(store, writer, SweepRunOptions(workers)),
        research(store),
        batches(research, runs, wmrlab::MakePresetLoader(presets, &research)) {}
  ~SweepStack() {
    batches.Shutdown();
    runs.Shutdown();
    writer.Stop();
  }
  static wmrlab::RunManagerOptions SweepRunOptions(int workers) {
    wmrlab::RunManagerOptions options;
    options.workers = workers;
    options.keep_worker_for_interactive = false;  // only the sweep runs here
    return options;
  }

  wmrlab::Store store;
  wmrlab::StoreWriter writer;
  wmrlab::RunManager runs;
  wmrlab::ResearchStore research;
  wmrlab::BatchManager batches;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace wmrlab;
  const int members = argc > 1 ? std::atoi(argv[1]) : 1000;
  const double duration = argc > 2 ? std::atof(argv[2]) : 60.0;
  const int workers = argc > 3 ? std::atoi(argv[3]) : 2;
  if (members < 50 || duration <= 0 || workers < 1) {
    std::fprintf(stderr, "usage: bench_batch [members >= 50] [duration s] [workers]\n");
    return 2;
  }
  auto presets = std::make_shared<const PresetLibrary>(FindPresetsDirectory());
  json scenario = presets->Load("rmpc-cascade");
  scenario["duration"] = duration;
  scenario["record"]["rate"] = 10;

  // Baseline: the simulation alone.
  std::vector<double> single;
  for (int i = 0; i < 3; ++i) {
    const auto start = Clock::now();
    auto simulation = PrepareRun(scenario).simulation;
    simulation->Run({});
    single.push_back(Seconds(start));
  }
  const double baseline = Quantile(single, 0.5);
  std::fprintf(stderr, "baseline: one %.0f s rmpc-cascade run in %.3f s (median of 3)\n", duration, baseline);

  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("bench_batch_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  json figures;
  {
    SweepStack stack((dir / "wmrlab.db").string(), workers, presets);
    Store& store = stack.store;
    RunManager& runs = stack.runs;
    ResearchStore& research = stack.research;
    BatchManager& batches = stack.batches;

    // A grid as square as the member count allows.
    int rows = 1;
    for (int r = 1; r * r <= members; ++r)
      if (members % r == 0) rows = r;
    const int columns = members / rows;
    json document = {{"name", "bench sweep"},
                     {"base", {{"scenario", scenario}}},
                     {"mode", "grid"},
                     {"parameters", {{{"pointer", "/controller/params/outer/params/k1"}, {"min", 0.8}, {"max", 1.6}, {"steps", rows}},
                                     {{"pointer", "/controller/params/outer/params/k2"}, {"min", 0.8}, {"max", 1.6}, {"steps", columns}}}}};
    const auto start = Clock::now();
    const auto started = batches.Start(document);
    int last = -1;
    while (!batches.WaitUntilEnded(started.id, 5.0)) {
      const json progress = BatchJson(*research.GetBatch(started.id, true), false)["progress"];
      const int percent = static_cast<int>(progress["fraction"].get<double>() * 100);
      if (percent / 10 != last / 10) std::fprintf(stderr, "sweep: %d %% after %.0f s\n", percent, Seconds(start));
      last = percent;
    }
    const double wall = Seconds(start);
    const BatchRecord record = *research.GetBatch(started.id);
    std::vector<double> member_seconds;
    std::vector<std::int64_t> ids;
    int finished = 0;
    for (const auto& member : record.members) {
      if (member.wall_seconds) member_seconds.push_back(*member.wall_seconds);
      if (member.run_status == "finished") ++finished;
      if (member.run_id) ids.push_back(*member.run_id);
    }
    const double ideal = members * baseline / workers;
    std::fprintf(stderr, "sweep: %d members (%d finished) in %.1f s = %.2f runs/s; member wall median %.3f s p99 %.3f s; "
                 "wall / ideal %.2f\n", members, finished, wall, members / wall, Quantile(member_seconds, 0.5),
                 Quantile(member_seconds, 0.99), wall / ideal);
    // The store's size per member: pages in use (the free list not counted) plus the WAL.
    const double store_bytes = static_cast<double>(store.MeasureSize());
    std::fprintf(stderr, "store: %.1f MB for %d members = %.1f kB per run (recorded at %g Hz)\n", store_bytes / 1e6,
                 members, store_bytes / members / 1e3, scenario["record"]["rate"].get<double>());
    figures["store_bytes"] = store_bytes;
    figures["store_bytes_per_run"] = store_bytes / members;
    figures["sweep"] = {{"members", members}, {"finished", finished}, {"duration_s", duration}, {"workers", workers},
                        {"wall_s", wall}, {"runs_per_s", members / wall},
                        {"member_wall_median_s", Quantile(member_seconds, 0.5)},
                        {"member_wall_p99_s", Quantile(member_seconds, 0.99)},
                        {"member_over_baseline_median", Quantile(member_seconds, 0.5) / baseline},
                        {"wall_over_ideal", wall / ideal}};

    // Compare latency for 50 runs.
    auto context = std::make_shared<ApiContext>();
    context->store = &store;
    context->version = "bench";
    context->runs = &runs;
    context->presets = presets;
    context->research = &research;
    auto router = std::make_shared<const Router>(ApiRoutes(context), ApiWebSocketRoutes(context), RouterOptions{});
    HttpServerOptions options;
    options.port = 0;
    HttpServer server(options, router);
    server.Start();
    std::string target = "/api/compare?ids=";
    for (int i = 0; i < 50; ++i) target += (i ? "," : "") + std::to_string(ids[static_cast<std::size_t>(i)]);
    std::vector<double> latencies;
    std::string body;
    for (int i = 0; i < 50; ++i) {
      const auto request_start = Clock::now();
      if (GetStatus(server.port(), target, &body) != 200) {
        std::fprintf(stderr, "compare failed: %s\n", body.substr(0, 300).c_str());
        return 1;
      }
      latencies.push_back(Seconds(request_start) * 1000);
    }
    std::fprintf(stderr, "compare 50 runs: median %.1f ms, p99 %.1f ms (%zu bytes), = %.3f baseline runs\n",
                 Quantile(latencies, 0.5), Quantile(latencies, 0.99), body.size(), Quantile(latencies, 0.5) / 1000 / baseline);
    figures["compare_50"] = {{"median_ms", Quantile(latencies, 0.5)}, {"p99_ms", Quantile(latencies, 0.99)},
                             {"bytes", body.size()}, {"goal_ms", 200}};
    server.Stop();
    server.Wait();
  }
  figures["baseline_single_run_s"] = baseline;
  std::filesystem::remove_all(dir);
  std::printf("%s\n", figures.dump().c_str());
  return 0;
}

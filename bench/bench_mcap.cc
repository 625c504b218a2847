// MCAP export benchmark: a real stored run (preset kanayama-circle run through the RunManager into
// a scratch store, its duration stretched to the samples asked for) exported with
// McapRunExport (server/foxglove/mcap_export.h) as GET /api/runs/{id}/export?format=mcap and
// `wmrlab export` do, repeated: throughput in samples/s (median and p99 over the repeats; p99 is
// the slowest repeat's rate at these counts) and bytes, against the SQLite store's size for the
// same run, both per million samples. Ends with one JSON line of the figures.
//
// Usage: bench_mcap [samples (default 200000)] [repeats (default 7)] [preset (default kanayama-circle)]

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/foxglove/mcap_export.h"
#include "server/live/run_manager.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/presets.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"

namespace {

using Clock = std::chrono::steady_clock;

double Quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const auto index = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size()))) - 1;
  return values[std::min(index, values.size() - 1)];
}

std::uintmax_t SizeOr0(const std::filesystem::path& path) {
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  return error ? 0 : size;
}

}  // namespace

int main(int argc, char** argv) {
  const double wanted = argc > 1 ? std::atof(argv[1]) : 200000;
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 7;
  const std::string preset = argc > 3 ? argv[3] : "kanayama-circle";
  const auto dir = std::filesystem::temp_directory_path() / ("bench_mcap_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "wmrlab.db").string();

  std::int64_t run_id = 0;
  wmrlab::RunRecord run;
  {
    wmrlab::Store store(db);
    wmrlab::StoreWriter writer(store);
    wmrlab::RunManagerOptions options;
    options.workers = 1;
    options.keep_worker_for_interactive = false;
    wmrlab::RunManager runs(store, writer, options);
    nlohmann::json scenario = wmrlab::PresetLibrary(wmrlab::FindPresetsDirectory()).Load(preset);
    const double dt = scenario.value("dt", 0.001);
    const double rate = scenario.contains("record") ? scenario["record"].value("rate", 0.0) : 0.0;
    const double period = rate > 0 ? std::max(1.0 / rate, dt) : dt;
    scenario["duration"] = std::min(86400.0, wanted * period);
    scenario["realtime_factor"] = 0;
    run_id = runs.Submit(scenario, preset).id;
    while (runs.IsActive(run_id)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    for (;;) {  // the writer's last commit
      run = *store.GetRun(run_id);
      if (run.status != wmrlab::kStatusRunning && run.status != wmrlab::kStatusQueued) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    runs.Shutdown();
  }
  wmrlab::Store store(db);  // reopened: the WAL checkpointed into the file
  run = *store.GetRun(run_id);
  const auto samples = static_cast<double>(run.sample_count);
  const std::uintmax_t store_bytes = SizeOr0(db) + SizeOr0(db + "-wal");

  std::vector<double> rates, seconds;
  std::uint64_t mcap_bytes = 0, messages = 0;
  std::size_t peak = 0;
  for (int r = 0; r < repeats; ++r) {
    const auto begin = Clock::now();
    wmrlab::McapRunExport mcap(store, run, *store.PlanSeries(run_id, wmrlab::SeriesQuery{}));
    std::uint64_t bytes = 0;
    while (auto piece = mcap.Next()) bytes += piece->size();
    const double s = std::chrono::duration<double>(Clock::now() - begin).count();
    seconds.push_back(s);
    rates.push_back(samples / s);
    mcap_bytes = bytes;
    messages = mcap.messages_written();
    peak = std::max(peak, mcap.peak_bytes());
  }
  const double median_rate = Quantile(rates, 0.5);
  const double p99_rate = Quantile(rates, 0.01);  // the slow tail: the 1st percentile of the rates
  const double per_million = 1e6 / samples;
  std::printf("run: preset %s, %.0f samples x %zu channels, %llu messages, store %ju bytes\n", preset.c_str(), samples,
              run.channels.size(), static_cast<unsigned long long>(messages), store_bytes);
  std::printf("MCAP export throughput: median %.0f samples/s, p99 (slow tail) %.0f samples/s over %d repeats "
              "(median %.3f s per export)\n",
              median_rate, p99_rate, repeats, Quantile(seconds, 0.5));
  std::printf("size per million samples: MCAP %.1f MB, SQLite store %.1f MB (MCAP / store = %.1f x)\n",
              static_cast<double>(mcap_bytes) * per_million / 1e6, static_cast<double>(store_bytes) * per_million / 1e6,
              static_cast<double>(mcap_bytes) / static_cast<double>(std::max<std::uintmax_t>(store_bytes, 1)));
  std::printf("peak bytes held by one export: %.1f MB\n", static_cast<double>(peak) / 1e6);
  nlohmann::json out = {{"bench", "mcap"},
                        {"preset", preset},
                        {"samples", run.sample_count},
                        {"channels", run.channels.size()},
                        {"messages", messages},
                        {"repeats", repeats},
                        {"export_samples_per_s", {{"median", median_rate}, {"p99", p99_rate}}},
                        {"mcap_bytes", mcap_bytes},
                        {"store_bytes", store_bytes},
                        {"mcap_bytes_per_million_samples", static_cast<double>(mcap_bytes) * per_million},
                        {"store_bytes_per_million_samples", static_cast<double>(store_bytes) * per_million},
                        {"peak_bytes", peak}};
  std::printf("%s\n", out.dump().c_str());
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
  return 0;
}

// Store benchmark: ingest rate and series read time for the two sample layouts considered.
//
//   chunked  the Store's layout (server/storage/store.h): per (run, channel, chunk of 1000 samples) one
//            row with the channel's float64 values as a blob. Ingest goes end to end: a
//            StoreSink on this thread, the StoreWriter thread, batched transactions.
//   rows     one row per sample (run_id, seq, t, values blob of every channel), written in
//            transactions of 10 000 rows with one prepared statement: the straightforward
//            alternative, measured here with the same SQLite settings (WAL, synchronous=NORMAL).
//
// Read: a 100 000-sample series of 3 channels (t, x, y), repeated; median and p99 in ms. Also
// the whole GET /api/runs/{id}/series handler for it (store read + JSON text), without sockets:
// joined into one body (as a test or the CLI calls it) and streamed (as the HTTP session pulls
// its pieces, server/transport/streamed_body.h); and the f64 form.
// Ends with one JSON line of the figures.
//
// Usage: bench_store [samples_for_ingest (default 500000)] [channels (default 31)] [--ingest-only]
//   --ingest-only: the chunked ingest alone, repeated 3 times (for a profiler).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/api/api_routes.h"
#include "server/storage/sqlite_handle.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/streamed_body.h"

namespace {

using Clock = std::chrono::steady_clock;
using wmrlab::Database;
using wmrlab::Statement;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

struct Percentiles {
  double median_ms = 0, p99_ms = 0;
  double cpu_median_ms = 0;  // CPU time of the calling thread: what a shared machine's load does not inflate
};

// CPU seconds used so far by this thread, or by the whole process (every thread: the writer too).
double CpuSeconds(clockid_t clock) {
  timespec now{};
  clock_gettime(clock, &now);
  return static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
}

Percentiles Summarise(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  auto at = [&](double q) {
    const auto index = static_cast<std::size_t>(std::ceil(q * static_cast<double>(ms.size()))) - 1;
    return ms[std::min(index, ms.size() - 1)];
  };
  return {at(0.5), at(0.99)};
}

std::vector<std::string> ChannelNames(std::size_t channels) {
  std::vector<std::string> names = {"t", "x", "y"};
  while (names.size() < channels) {
    std::string name = "c";  // appended, not "c" + ...: GCC 12 -O3 warns falsely (-Wrestrict) on the latter
    name += std::to_string(names.size());
    names.push_back(std::move(name));
  }
  names.resize(channels);
  return names;
}

void FillSample(std::vector<double>& values, std::size_t seq) {
  const double t = static_cast<double>(seq) * 1e-3;
  values[0] = t;
  // Cheap, distinct values: the bench times the store, not a producer's arithmetic.
  for (std::size_t c = 1; c < values.size(); ++c) values[c] = t * static_cast<double>(c) + 0.5;
}

// CPU seconds (all threads: producer and writer) of the last IngestChunked.
double last_ingest_cpu_seconds = 0;

// Chunked layout through the real writer path, from the first sample to the last commit (the
// Flush after the finish). Returns samples/s.
double IngestChunked(wmrlab::Store& store, std::size_t samples, std::size_t channels, std::int64_t& run_id) {
  // The writer as the server makes it (default options): its queue is bounded, and the producer
  // waits when it is full (a stored run keeps every sample), so the producer's pace is the
  // store's and its buffers are the writer's recycled ones.
  wmrlab::StoreWriter writer(store);
  run_id = store.CreateRun({"bench", std::nullopt, "bench", nlohmann::json::object(), "bench"});
  wmrlab::StoreSink sink(writer, run_id, /*batch_samples=*/1000);
  std::vector<double> values(channels);
  const auto start = Clock::now();
  const double cpu_start = CpuSeconds(CLOCK_PROCESS_CPUTIME_ID);
  sink.OnStart(wmrlab::ChannelLayout{ChannelNames(channels)});
  for (std::size_t i = 0; i < samples; ++i) {
    FillSample(values, i);
    sink.OnSample(wmrlab::Sample{i, values[0], values, {}});
  }
  wmrlab::RunOutcome outcome;
  outcome.samples = samples;
  sink.OnFinish(outcome);
  writer.Flush();
  const auto end = Clock::now();
  const auto stats = writer.stats();
  if (stats.samples_written != samples || stats.failed_transactions != 0) {
    std::fprintf(stderr, "bench_store: wrote %llu of %zu samples (%s)\n",
                 static_cast<unsigned long long>(stats.samples_written), samples, stats.last_error.c_str());
    std::exit(1);
  }
  last_ingest_cpu_seconds = CpuSeconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
  return static_cast<double>(samples) / Seconds(start, end);
}

void ConfigureLikeStore(Database& db) {
  db.SetBusyTimeout(wmrlab::kStoreBusyTimeoutMs);
  db.QueryText("PRAGMA journal_mode=WAL");
  db.Execute("PRAGMA synchronous=NORMAL");
}

double IngestRows(Database& db, std::size_t samples, std::size_t channels, std::int64_t run_id) {
  std::vector<double> values(channels);
  Statement insert(db, "INSERT INTO sample_rows (run_id, seq, t, data) VALUES (?1, ?2, ?3, ?4)");
  const auto start = Clock::now();
  constexpr std::size_t kRowsPerTransaction = 10000;
  for (std::size_t begin = 0; begin < samples; begin += kRowsPerTransaction) {
    wmrlab::WriteTransaction transaction(db);
    for (std::size_t i = begin; i < std::min(samples, begin + kRowsPerTransaction); ++i) {
      FillSample(values, i);
      insert.Reset();
      insert.Bind(1, run_id)
          .Bind(2, static_cast<std::int64_t>(i))
          .Bind(3, values[0])
          .BindBlob(4, std::as_bytes(std::span<const double>(values)))
          .Run();
    }
    transaction.Commit();
  }
  return static_cast<double>(samples) / Seconds(start, Clock::now());
}

// Reads channels {0, 1, 2} of every row in seq order into three columns.
std::size_t ReadRows(Database& db, std::int64_t run_id, std::size_t channels) {
  Statement select(db, "SELECT data FROM sample_rows WHERE run_id = ?1 ORDER BY seq");
  select.Bind(1, run_id);
  std::vector<std::vector<double>> columns(3);
  while (select.Step()) {
    const auto blob = select.Blob(0);
    if (blob.size() != channels * sizeof(double)) std::exit(1);
    for (std::size_t c = 0; c < 3; ++c) {
      double v;
      std::memcpy(&v, blob.data() + c * sizeof(double), sizeof v);
      columns[c].push_back(v);
    }
  }
  return columns[0].size();
}

template <typename Read>
Percentiles TimeReads(int repeats, std::size_t expected, Read read) {
  std::vector<double> ms, cpu_ms;
  for (int r = 0; r < repeats + 2; ++r) {
    const auto start = Clock::now();
    const double cpu_start = CpuSeconds(CLOCK_THREAD_CPUTIME_ID);
    const std::size_t got = read();
    const double elapsed = Seconds(start, Clock::now()) * 1e3;
    if (r >= 2) cpu_ms.push_back((CpuSeconds(CLOCK_THREAD_CPUTIME_ID) - cpu_start) * 1e3);
    if (got != expected) {
      std::fprintf(stderr, "bench_store: read %zu samples, expected %zu\n", got, expected);
      std::exit(1);
    }
    if (r >= 2) ms.push_back(elapsed);  // the first two warm the page cache
  }
  Percentiles result = Summarise(ms);
  result.cpu_median_ms = Summarise(cpu_ms).median_ms;
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t ingest_samples = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 500000;
  const std::size_t channels = argc > 2 ? std::max<std::size_t>(3, std::strtoull(argv[2], nullptr, 10)) : 31;
  constexpr std::size_t kSeriesSamples = 100000;
  constexpr int kRepeats = 50;

  std::random_device random;
  const auto dir = std::filesystem::temp_directory_path() / ("wmrlab_bench_store_" + std::to_string(random()));
  std::filesystem::create_directories(dir);

  if (argc > 3 && std::string(argv[3]) == "--ingest-only") {
    for (int repeat = 0; repeat < 3; ++repeat) {
      wmrlab::Store store((dir / ("ingest" + std::to_string(repeat) + ".db")).string());
      std::int64_t run = 0;
      const double r = IngestChunked(store, ingest_samples, channels, run);
      std::error_code no_wal;
      const auto wal = std::filesystem::file_size(store.path() + "-wal", no_wal);
      std::printf("chunked ingest: %.0f samples/s, %.2f CPU s (WAL %.1f MB after)\n", r, last_ingest_cpu_seconds,
                  no_wal ? 0.0 : static_cast<double>(wal) / 1e6);
    }
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
    return 0;
  }
  nlohmann::json out = {{"bench", "store"}, {"channels", channels}, {"ingest_samples", ingest_samples},
                        {"series_samples", kSeriesSamples}, {"series_channels", 3}};
  {
    wmrlab::Store store((dir / "chunked.db").string());
    std::int64_t big = 0, series_run = 0;
    const double rate = IngestChunked(store, ingest_samples, channels, big);
    const double ingest_cpu = last_ingest_cpu_seconds;
    std::printf("chunked ingest, first sample to last commit: %.0f samples/s (%zu samples x %zu channels, StoreSink -> "
                "StoreWriter); %.2f CPU s = %.0f samples per CPU second\n",
                rate, ingest_samples, channels, ingest_cpu, static_cast<double>(ingest_samples) / ingest_cpu);
    IngestChunked(store, kSeriesSamples, channels, series_run);
    wmrlab::SeriesQuery query;
    query.channels = {"x", "y"};
    const auto read = TimeReads(kRepeats, kSeriesSamples, [&] { return store.GetSeries(series_run, query)->columns[0].size(); });
    std::printf("chunked series read (100k samples, t/x/y): median %.2f ms, p99 %.2f ms\n", read.median_ms,
                read.p99_ms);
    query.channels = {};
    const auto all = TimeReads(10, kSeriesSamples, [&] { return store.GetSeries(series_run, query)->columns[0].size(); });
    std::printf("chunked series read (100k samples, all %zu channels): median %.2f ms, p99 %.2f ms\n", channels,
                all.median_ms, all.p99_ms);
    query.channels = {"x", "y"};
    query.max_points = 2000;
    const auto reduced = TimeReads(kRepeats, kSeriesSamples, [&] {
      return store.GetSeries(series_run, query)->window_samples;
    });
    std::printf("chunked series read, min/max downsampled to 2000 points: median %.2f ms, p99 %.2f ms\n",
                reduced.median_ms, reduced.p99_ms);
    wmrlab::ApiContext context;
    context.store = &store;
    context.version = "bench";
    wmrlab::Request request{wmrlab::http::verb::get, "/api/runs/" + std::to_string(series_run) + "/series", 11};
    std::size_t body_bytes = 0;
    const auto handler = TimeReads(kRepeats, kSeriesSamples, [&] {
      const wmrlab::Response response = wmrlab::HandleGetSeries(
          context, wmrlab::RouteRequest{request, "", {{"id", std::to_string(series_run)}}, {{"channels", "x,y"}}});
      body_bytes = response.body().size();
      return response.result() == wmrlab::http::status::ok ? kSeriesSamples : 0;
    });
    std::printf("series handler, JSON response (100k samples, t/x/y, %zu bytes): median %.2f ms, p99 %.2f ms "
                "(CPU median %.2f ms)\n",
                body_bytes, handler.median_ms, handler.p99_ms, handler.cpu_median_ms);
    // The same answer as the HTTP session takes it: the handler inside a StreamedBodyScope hands
    // over a producer, whose pieces (one chunk each on the wire) are pulled here without a socket.
    std::size_t streamed_bytes = 0, streamed_pieces = 0;
    const auto streamed = TimeReads(kRepeats, kSeriesSamples, [&] {
      wmrlab::StreamedBodyScope scope;
      const wmrlab::Response head = wmrlab::HandleGetSeries(
          context, wmrlab::RouteRequest{request, "", {{"id", std::to_string(series_run)}}, {{"channels", "x,y"}}});
      const auto producer = scope.TakeProducer();
      if (!producer || head.result() != wmrlab::http::status::ok) return std::size_t{0};
      streamed_bytes = streamed_pieces = 0;
      while (auto piece = producer->Next()) {
        streamed_bytes += piece->size();
        ++streamed_pieces;
      }
      return kSeriesSamples;
    });
    if (streamed_bytes != body_bytes) {
      std::fprintf(stderr, "bench_store: streamed %zu bytes, whole body %zu\n", streamed_bytes, body_bytes);
      return 1;
    }
    std::printf("series handler, JSON streamed (100k samples, t/x/y, %zu pieces): median %.2f ms, p99 %.2f ms "
                "(CPU median %.2f ms)\n",
                streamed_pieces, streamed.median_ms, streamed.p99_ms, streamed.cpu_median_ms);
    std::size_t binary_bytes = 0;
    const auto binary = TimeReads(kRepeats, kSeriesSamples, [&] {
      const wmrlab::Response response = wmrlab::HandleGetSeries(
          context, wmrlab::RouteRequest{request, "", {{"id", std::to_string(series_run)}}, {{"channels", "x,y"}, {"format", "f64"}}});
      binary_bytes = response.body().size();
      return response.result() == wmrlab::http::status::ok ? kSeriesSamples : 0;
    });
    std::printf("series handler, f64 response (100k samples, t/x/y, %zu bytes): median %.2f ms, p99 %.2f ms "
                "(CPU median %.2f ms; JSON / f64 %.2f)\n",
                binary_bytes, binary.median_ms, binary.p99_ms, binary.cpu_median_ms, handler.median_ms / binary.median_ms);
    out["chunked"] = {{"ingest_samples_per_s", std::round(rate)},
                      {"ingest_samples_per_cpu_s", std::round(static_cast<double>(ingest_samples) / ingest_cpu)},
                      {"series_handler_json_ms", {{"median", handler.median_ms}, {"p99", handler.p99_ms}, {"cpu_median", handler.cpu_median_ms}}},
                      {"series_handler_json_bytes", body_bytes},
                      {"series_json_streamed_ms", {{"median", streamed.median_ms}, {"p99", streamed.p99_ms}, {"cpu_median", streamed.cpu_median_ms}}},
                      {"series_handler_f64_ms", {{"median", binary.median_ms}, {"p99", binary.p99_ms}, {"cpu_median", binary.cpu_median_ms}}},
                      {"series_handler_f64_bytes", binary_bytes},
                      {"series_read_ms", {{"median", read.median_ms}, {"p99", read.p99_ms}}},
                      {"series_read_all_channels_ms", {{"median", all.median_ms}, {"p99", all.p99_ms}}},
                      {"series_read_2000_points_ms", {{"median", reduced.median_ms}, {"p99", reduced.p99_ms}}},
                      {"file_bytes", std::filesystem::file_size(dir / "chunked.db")}};
  }
  {
    Database db((dir / "rows.db").string(), true);
    ConfigureLikeStore(db);
    db.Execute("CREATE TABLE sample_rows (run_id INTEGER NOT NULL, seq INTEGER NOT NULL, t REAL NOT NULL, "
               "data BLOB NOT NULL, PRIMARY KEY (run_id, seq))");
    const double rate = IngestRows(db, ingest_samples, channels, 1);
    std::printf("row-per-sample ingest: %.0f samples/s\n", rate);
    IngestRows(db, kSeriesSamples, channels, 2);
    const auto read = TimeReads(kRepeats, kSeriesSamples, [&] { return ReadRows(db, 2, channels); });
    std::printf("row-per-sample series read (100k samples, t/x/y): median %.2f ms, p99 %.2f ms\n", read.median_ms,
                read.p99_ms);
    db.Execute("PRAGMA wal_checkpoint(TRUNCATE)");
    out["rows"] = {{"ingest_samples_per_s", std::round(rate)},
                   {"series_read_ms", {{"median", read.median_ms}, {"p99", read.p99_ms}}},
                   {"file_bytes", std::filesystem::file_size(dir / "rows.db")}};
  }
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

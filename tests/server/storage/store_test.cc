#include "server/storage/store.h"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <future>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "controllers/assembly/simulation_builder.h"
#include "server/storage/store_writer.h"
#include "server/scenarios/presets.h"
#include "tests/server/scratch_directory.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;

// A database file in a fresh temporary directory, removed with the fixture.
class TempDatabase {
 public:
  std::string path() const { return (dir_ / "runs.db").string(); }

 private:
  testing::ScratchDirectory dir_{"wmrlab_store_test"};
};

NewRun MakeRun(const std::string& name, const std::string& controller = "rmpc",
               std::optional<std::string> preset = std::nullopt) {
  return NewRun{name, std::move(preset), controller, json{{"name", name}, {"duration", 1.0}}, "test-1"};
}

// Feeds `count` samples of layout {t, x, y} through a StoreSink: t = seq * dt, x = sin t, y = seq.
void RecordRun(StoreWriter& writer, std::int64_t run_id, std::size_t count, double dt = 0.01,
               RunStatus status = RunStatus::kFinished, bool finish = true) {
  StoreSink sink(writer, run_id, /*batch_samples=*/128);
  sink.OnStart(ChannelLayout{{"t", "x", "y"}});
  std::vector<double> values(3);
  for (std::size_t i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) * dt;
    values = {t, std::sin(t), static_cast<double>(i)};
    sink.OnSample(Sample{i, t, values, {}});
  }
  if (finish) {
    RunOutcome outcome;
    outcome.status = status;
    outcome.message = "done";
    outcome.end_time = static_cast<double>(count) * dt;
    outcome.samples = count;
    outcome.steps = count * 10;
    outcome.metrics = json{{"errors", {{"x_e", {{"rms", 0.25}}}}}};
    sink.OnFinish(outcome);
  }
  writer.Flush();
}

TEST(StoreTest, FreshDatabaseHasCurrentSchemaAndPassesIntegrityCheck) {
  TempDatabase db;
  Store store(db.path());
  EXPECT_EQ(store.schema_version(), kStoreSchemaVersion);
  EXPECT_EQ(store.IntegrityCheck(), "ok");
  EXPECT_EQ(store.recovered_interrupted(), 0);
}

TEST(StoreTest, RefusesDatabaseFromNewerSchema) {
  TempDatabase db;
  { Store store(db.path()); }
  {
    Database raw(db.path(), false);
    raw.Execute("PRAGMA user_version = 99");
  }
  try {
    Store store(db.path());
    FAIL() << "opened a newer schema";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 99"), std::string::npos) << e.what();
  }
}

TEST(StoreTest, SqliteErrorsCarrySqliteMessage) {
  TempDatabase db;
  Database raw(db.path(), true);
  try {
    raw.Execute("SELECT * FROM no_such_table");
    FAIL();
  } catch (const SqliteError& e) {
    EXPECT_NE(std::string(e.what()).find("no such table: no_such_table"), std::string::npos) << e.what();
    EXPECT_EQ(e.code(), SQLITE_ERROR);
  }
  EXPECT_THROW(Database("/nonexistent-dir/x.db", true), SqliteError);
}

TEST(StoreTest, CreateRecordAndGetRun) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun(MakeRun("circle", "rmpc", "circle-preset"));
  auto queued = store.GetRun(id);
  ASSERT_TRUE(queued);
  EXPECT_EQ(queued->status, "queued");
  EXPECT_EQ(queued->preset, "circle-preset");
  EXPECT_EQ(queued->scenario["name"], "circle");

  RecordRun(writer, id, 2500);
  auto run = store.GetRun(id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, "finished");
  EXPECT_EQ(run->message, "done");
  EXPECT_EQ(run->sample_count, 2500);
  EXPECT_EQ(run->samples_dropped, 0);
  EXPECT_EQ(run->channels, (std::vector<std::string>{"t", "x", "y"}));
  ASSERT_TRUE(run->end_time);
  EXPECT_DOUBLE_EQ(*run->end_time, 25.0);
  EXPECT_EQ(run->steps, 25000);
  EXPECT_TRUE(run->started_at_ms);
  EXPECT_TRUE(run->ended_at_ms);
  EXPECT_DOUBLE_EQ(run->metrics["errors"]["x_e"]["rms"].get<double>(), 0.25);
  EXPECT_FALSE(store.GetRun(id + 100));
  EXPECT_EQ(writer.stats().samples_written, 2500u);
  EXPECT_EQ(writer.stats().failed_transactions, 0u);
}

TEST(StoreTest, SeriesRoundTripsEverySampleAcrossChunks) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun(MakeRun("a"));
  const std::size_t count = 2 * kSamplesPerChunk + 345;  // two full chunks and a partial one
  RecordRun(writer, id, count);
  auto series = store.GetSeries(id, SeriesQuery{{"y", "x"}, {}, {}, {}});
  ASSERT_TRUE(series);
  EXPECT_EQ(series->channels, (std::vector<std::string>{"t", "y", "x"}));
  ASSERT_EQ(series->columns.size(), 3u);
  ASSERT_EQ(series->columns[0].size(), count);
  EXPECT_FALSE(series->downsampled);
  for (std::size_t i = 0; i < count; ++i) {
    ASSERT_EQ(series->columns[1][i], static_cast<double>(i));
    ASSERT_EQ(series->columns[2][i], std::sin(static_cast<double>(i) * 0.01));
  }
  EXPECT_FALSE(store.GetSeries(id + 1, {}));
}

TEST(StoreTest, SeriesWindowTrimsOnTime) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun(MakeRun("a"));
  RecordRun(writer, id, 3000, 0.01);
  auto series = store.GetSeries(id, SeriesQuery{{"y"}, 9.995, 20.005, {}});
  ASSERT_TRUE(series);
  ASSERT_EQ(series->columns[1].size(), 1001u);  // samples 1000 .. 2000
  EXPECT_EQ(series->columns[1].front(), 1000.0);
  EXPECT_EQ(series->columns[1].back(), 2000.0);
  EXPECT_EQ(series->window_samples, 1001u);
  EXPECT_EQ(series->total_samples, 3000);
}

TEST(StoreTest, DownsamplingKeepsMinMaxPerBucketAndPeaks) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun(MakeRun("spiky"));
  // x is zero except one spike at sample 4321 (+5) and one dip at 7777 (-3); a stride would
  // miss both.
  StoreSink sink(writer, id);
  sink.OnStart(ChannelLayout{{"t", "x"}});
  const std::size_t count = 10000;
  std::vector<double> values(2);
  for (std::size_t i = 0; i < count; ++i) {
    values = {static_cast<double>(i) * 0.001, i == 4321 ? 5.0 : (i == 7777 ? -3.0 : 0.0)};
    sink.OnSample(Sample{i, values[0], values, {}});
  }
  RunOutcome outcome;
  outcome.samples = count;
  sink.OnFinish(outcome);
  writer.Flush();

  auto series = store.GetSeries(id, SeriesQuery{{"x"}, {}, {}, 100});
  ASSERT_TRUE(series);
  EXPECT_TRUE(series->downsampled);
  ASSERT_EQ(series->columns[0].size(), 100u);
  ASSERT_EQ(series->columns[1].size(), 100u);
  const auto& x = series->columns[1];
  EXPECT_EQ(*std::max_element(x.begin(), x.end()), 5.0);
  EXPECT_EQ(*std::min_element(x.begin(), x.end()), -3.0);
  // Bucket times: first and last sample of each bucket of 200, increasing.
  const auto& t = series->columns[0];
  EXPECT_DOUBLE_EQ(t[0], 0.0);
  EXPECT_DOUBLE_EQ(t[1], 0.199);
  EXPECT_DOUBLE_EQ(t[99], 9.999);
  EXPECT_TRUE(std::is_sorted(t.begin(), t.end()));
  // The spike sits in bucket 21 (samples 4200..4399): one of its two rows holds 5.
  EXPECT_TRUE(x[42] == 5.0 || x[43] == 5.0);

  // Fewer samples than max_points: returned as they are.
  auto full = store.GetSeries(id, SeriesQuery{{"x"}, {}, {}, 20000});
  EXPECT_FALSE(full->downsampled);
  EXPECT_EQ(full->columns[1].size(), count);
}

TEST(StoreTest, UnknownChannelNamesTheAvailableOnes) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun(MakeRun("a"));
  RecordRun(writer, id, 10);
  try {
    store.GetSeries(id, SeriesQuery{{"x", "nope"}, {}, {}, {}});
    FAIL();
  } catch (const UnknownChannelError& e) {
    EXPECT_EQ(e.channel(), "nope");
    EXPECT_EQ(e.available(), (std::vector<std::string>{"t", "x", "y"}));
  }
}

TEST(StoreTest, RunsLeftRunningBecomeInterruptedAndKeepTheirSamples) {
  TempDatabase db;
  std::int64_t running = 0, queued = 0, finished = 0;
  {
    Store store(db.path());
    StoreWriter writer(store);
    running = store.CreateRun(MakeRun("running"));
    queued = store.CreateRun(MakeRun("queued"));
    finished = store.CreateRun(MakeRun("finished"));
    RecordRun(writer, finished, 100);
    // The server "dies" mid-run after 12 batches of 128 reached the writer.
    RecordRun(writer, running, 1536, 0.01, RunStatus::kFinished, /*finish=*/false);
  }
  Store reopened(db.path());
  EXPECT_EQ(reopened.recovered_interrupted(), 2);
  auto run = reopened.GetRun(running);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, "interrupted");
  EXPECT_NE(run->message.find("while this run was running"), std::string::npos);
  EXPECT_EQ(run->sample_count, 1536);
  ASSERT_TRUE(run->end_time);
  EXPECT_DOUBLE_EQ(*run->end_time, 15.35);  // last stored sample
  auto series = reopened.GetSeries(running, SeriesQuery{{"y"}, {}, {}, {}});
  ASSERT_EQ(series->columns[1].size(), 1536u);
  EXPECT_EQ(series->columns[1].back(), 1535.0);
  EXPECT_EQ(reopened.GetRun(queued)->status, "interrupted");
  EXPECT_EQ(reopened.GetRun(finished)->status, "finished");
  EXPECT_EQ(reopened.IntegrityCheck(), "ok");
}

TEST(StoreTest, DeleteRemovesSamplesMetricsAndEvents) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t keep = store.CreateRun(MakeRun("keep"));
  const std::int64_t gone = store.CreateRun(MakeRun("gone"));
  RecordRun(writer, keep, 1200);
  {
    StoreSink sink(writer, gone);
    sink.OnStart(ChannelLayout{{"t", "x"}});
    std::vector<double> values = {0.0, 1.0};
    sink.OnSample(Sample{0, 0.0, values, {}});
    sink.OnEvent(RunEvent{0.5, "params_changed", json{{"k1", 2}}});
    RunOutcome outcome;
    outcome.samples = 1;
    outcome.metrics = json{{"a", 1}};
    sink.OnFinish(outcome);
    writer.Flush();
  }
  ASSERT_EQ(store.ListEvents(gone, std::nullopt, 10, 0).size(), 1u);
  EXPECT_EQ(store.DeleteRun(gone), Store::DeleteResult::kDeleted);
  EXPECT_EQ(store.DeleteRun(gone), Store::DeleteResult::kNotFound);
  EXPECT_FALSE(store.GetRun(gone));

  Database raw(db.path(), false);
  for (const char* table : {"samples", "metrics", "events"}) {
    EXPECT_EQ(raw.QueryInteger(std::string("SELECT COUNT(*) FROM ") + table + " WHERE run_id = " + std::to_string(gone)), 0)
        << table;
  }
  EXPECT_GT(raw.QueryInteger("SELECT COUNT(*) FROM samples WHERE run_id = " + std::to_string(keep)), 0);
  EXPECT_EQ(store.GetSeries(keep, {})->columns[0].size(), 1200u);
  EXPECT_EQ(store.IntegrityCheck(), "ok");
}

TEST(StoreTest, DeleteRefusesActiveRuns) {
  TempDatabase db;
  Store store(db.path());
  const std::int64_t id = store.CreateRun(MakeRun("queued"));
  EXPECT_EQ(store.DeleteRun(id), Store::DeleteResult::kActive);
  EXPECT_TRUE(store.GetRun(id));
}

TEST(StoreTest, ListRunsPagesNewestFirstAndFilters) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 7; ++i) {
    const std::string controller = i % 2 ? "kanayama" : "rmpc";
    ids.push_back(store.CreateRun(MakeRun("run " + std::to_string(i) + (i == 3 ? " 100%_x" : ""), controller,
                                          i < 2 ? std::optional<std::string>("circle") : std::nullopt)));
  }
  RecordRun(writer, ids[0], 5, 0.01, RunStatus::kDiverged);
  RecordRun(writer, ids[1], 5, 0.01, RunStatus::kFinished);

  RunQuery query;
  query.limit = 3;
  RunPage page = store.ListRuns(query);
  EXPECT_EQ(page.total, 7);
  ASSERT_EQ(page.runs.size(), 3u);
  EXPECT_EQ(page.runs[0].id, ids[6]);
  EXPECT_EQ(page.runs[2].id, ids[4]);
  query.offset = 6;
  page = store.ListRuns(query);
  ASSERT_EQ(page.runs.size(), 1u);
  EXPECT_EQ(page.runs[0].id, ids[0]);

  RunQuery by_status;
  by_status.statuses = {"diverged", "finished"};
  page = store.ListRuns(by_status);
  ASSERT_EQ(page.total, 2);
  EXPECT_EQ(page.runs[0].id, ids[1]);
  EXPECT_EQ(page.runs[1].status, "diverged");

  RunQuery by_controller;
  by_controller.controller = "kanayama";
  EXPECT_EQ(store.ListRuns(by_controller).total, 3);

  RunQuery by_preset;
  by_preset.preset = "circle";
  EXPECT_EQ(store.ListRuns(by_preset).total, 2);

  RunQuery by_name;
  by_name.name_contains = "RUN 3";  // case-insensitive
  EXPECT_EQ(store.ListRuns(by_name).total, 1);
  by_name.name_contains = "%_";  // LIKE wildcards match literally
  page = store.ListRuns(by_name);
  ASSERT_EQ(page.total, 1);
  EXPECT_EQ(page.runs[0].id, ids[3]);
}

// Back-pressure: a queue far smaller than the run (and a writer that would otherwise wait a
// minute between commits) makes the producer wait for the writer instead of dropping: every
// sample is stored and the run ends finished.
TEST(StoreTest, FullQueueMakesTheProducerWaitAndKeepsEverySample) {
  TempDatabase db;
  Store store(db.path());
  StoreWriterOptions options;
  options.capacity_values = 300;  // 100 samples of 3 channels
  options.batch_values = 1u << 30;
  options.flush_interval = std::chrono::milliseconds(60000);  // only a waiting producer wakes it
  StoreWriter writer(store, options);
  const std::int64_t id = store.CreateRun(MakeRun("slow writer"));
  StoreSink sink(writer, id, /*batch_samples=*/50, std::chrono::milliseconds(60000));
  sink.OnStart(ChannelLayout{{"t", "x", "y"}});
  std::vector<double> values(3);
  constexpr std::size_t kSamples = 5000;
  for (std::size_t i = 0; i < kSamples; ++i) {
    values = {static_cast<double>(i), 0.5 * static_cast<double>(i), 0.0};
    sink.OnSample(Sample{i, values[0], values, {}});
  }
  RunOutcome outcome;
  outcome.samples = kSamples;
  sink.OnFinish(outcome);
  writer.Flush();
  auto run = store.GetRun(id);
  EXPECT_EQ(run->sample_count, static_cast<std::int64_t>(kSamples));
  EXPECT_EQ(run->samples_dropped, 0);
  EXPECT_EQ(run->status, "finished");
  EXPECT_EQ(sink.batches_dropped(), 0u);
  const StoreWriterStats stats = writer.stats();
  EXPECT_EQ(stats.samples_dropped, 0u);
  EXPECT_EQ(stats.samples_written, kSamples);
  EXPECT_GT(stats.producer_waits, 0u);  // it did wait: the queue holds 100 of the 5000 samples
  auto series = store.GetSeries(id, {});
  ASSERT_EQ(series->columns[0].size(), kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) ASSERT_EQ(series->columns[1][i], 0.5 * static_cast<double>(i)) << i;
}

// A stop releases a producer waiting for room: while the writer thread cannot commit (the test
// holds the store's write connection through Store::Write), the producer waits on the full queue;
// Cancel() (what RunManager calls on a stop) lets it return at once, its batches queued beyond
// the bound rather than dropped, and they are all stored once the writer can write again.
TEST(StoreTest, CancelReleasesAProducerWaitingForAFullQueue) {
  TempDatabase db;
  Store store(db.path());
  StoreWriterOptions options;
  options.capacity_values = 30;
  StoreWriter writer(store, options);
  const std::int64_t id = store.CreateRun(MakeRun("stopped while waiting"));
  StoreSink sink(writer, id, /*batch_samples=*/10, std::chrono::milliseconds(60000));
  sink.OnStart(ChannelLayout{{"t", "x", "y"}});
  writer.Flush();
  std::promise<void> entered, release;
  std::shared_future<void> released = release.get_future().share();
  // Holds the write connection: the writer thread blocks at its next BEGIN until released.
  std::thread holder([&] {
    store.Write([&](Database&) {
      entered.set_value();
      released.wait();
    });
  });
  entered.get_future().wait();
  std::atomic<bool> pushed_all{false};
  std::thread producer([&] {
    std::vector<double> values(3);
    for (std::size_t i = 0; i < 100; ++i) {
      values = {static_cast<double>(i), 0.0, 0.0};
      sink.OnSample(Sample{i, values[0], values, {}});
    }
    pushed_all = true;
  });
  // The writer is stuck, so the producer must be waiting for room by now.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (writer.stats().producer_waits == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(pushed_all.load());
  sink.Cancel();
  producer.join();  // returns while the writer is still stuck
  EXPECT_TRUE(pushed_all.load());
  release.set_value();
  holder.join();
  RunOutcome outcome;
  outcome.status = RunStatus::kStopped;
  outcome.samples = 100;
  sink.OnFinish(outcome);
  writer.Flush();
  auto run = store.GetRun(id);
  EXPECT_EQ(run->sample_count, 100);  // nothing was dropped
  EXPECT_EQ(run->status, "stopped");
}

// A run whose samples did not all reach the store never ends `finished`.
TEST(StoreTest, ARunMissingSamplesEndsStorageFull) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun(MakeRun("gap"));
  writer.RunStarted(id, ChannelLayout{{"t", "x"}});
  SampleBatch first{0, 2, {0.0, 1.0, 0.1, 1.1}};
  SampleBatch after_gap{5, 2, {0.5, 1.5}};
  writer.PushSamples(id, std::move(first));
  writer.PushSamples(id, std::move(after_gap));
  RunOutcome outcome;
  outcome.samples = 6;
  writer.RunFinished(id, outcome);
  writer.Flush();
  auto run = store.GetRun(id);
  EXPECT_EQ(run->status, "storage_full");
  EXPECT_EQ(run->sample_count, 3);
  EXPECT_EQ(run->samples_dropped, 3);
  EXPECT_NE(run->message.find("3 of 6 samples stored"), std::string::npos) << run->message;
}

TEST(StoreTest, NonFiniteValuesAndInvalidUtf8AreStoredSafely) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  NewRun run = MakeRun(std::string("bad \xff utf8"));
  run.scenario = json{{"name", std::string("\xc3\x28")}};
  const std::int64_t id = store.CreateRun(run);
  StoreSink sink(writer, id);
  sink.OnStart(ChannelLayout{{"t", "x"}});
  std::vector<double> values = {0.0, std::numeric_limits<double>::quiet_NaN()};
  sink.OnSample(Sample{0, 0.0, values, {}});
  RunOutcome outcome;
  outcome.status = RunStatus::kDiverged;
  outcome.samples = 1;
  outcome.end_time = std::numeric_limits<double>::infinity();
  outcome.metrics = json{{"rms", std::numeric_limits<double>::quiet_NaN()}};
  sink.OnFinish(outcome);
  writer.Flush();
  EXPECT_EQ(writer.stats().failed_transactions, 0u) << writer.stats().last_error;
  auto stored = store.GetRun(id);
  EXPECT_EQ(stored->status, "diverged");
  EXPECT_FALSE(stored->end_time);
  EXPECT_EQ(stored->metrics["rms"], "NaN");  // stored as the API writes it, not as null (docs/research-api.md)
  EXPECT_TRUE(std::isnan(store.GetSeries(id, {})->columns[1][0]));
  EXPECT_EQ(stored->scenario["name"], "\xef\xbf\xbd(");  // U+FFFD replacement
}

// A real simulation (the shipped kanayama-circle preset, shortened) recorded through StoreSink:
// what the run manager will do, minus the threads.
TEST(StoreTest, RecordsARealSimulationThroughTheSink) {
  TempDatabase db;
  Store store(db.path());
  StoreWriter writer(store);
  json scenario = PresetLibrary(std::string(WMRLAB_SOURCE_DIR) + "/presets").Load("kanayama-circle");
  scenario["duration"] = 2.0;
  const Scenario parsed = ParseScenario(scenario);
  auto simulation = BuildSimulation(parsed);
  const std::int64_t id = store.CreateRun({"kanayama circle", "kanayama-circle", "kanayama", scenario, "test"});
  StoreSink sink(writer, id);
  SampleSink* sinks[] = {&sink};
  const RunOutcome outcome = simulation->Run(sinks);
  writer.Flush();

  auto run = store.GetRun(id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, ToString(outcome.status));
  EXPECT_GT(outcome.samples, 0u);
  EXPECT_EQ(run->sample_count, static_cast<std::int64_t>(outcome.samples));
  EXPECT_EQ(run->samples_dropped, 0);
  EXPECT_EQ(run->channels, simulation->layout().names);
  EXPECT_EQ(run->metrics, json::parse(outcome.metrics.dump(-1, ' ', false, json::error_handler_t::replace)));
  auto series = store.GetSeries(id, SeriesQuery{{"x"}, {}, {}, {}});
  ASSERT_TRUE(series);
  ASSERT_EQ(series->columns[0].size(), outcome.samples);
  EXPECT_TRUE(std::is_sorted(series->columns[0].begin(), series->columns[0].end()));
  EXPECT_NEAR(series->columns[0].back(), outcome.end_time, 0.1);
  EXPECT_EQ(store.IntegrityCheck(), "ok");
}

}  // namespace
}  // namespace wmrlab

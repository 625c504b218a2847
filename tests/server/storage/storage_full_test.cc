// A store that cannot write (defect 2 of issue 10): a run's record counts only the samples that
// were committed, the run ends `storage_full` rather than `finished` or `running` forever, write
// routes answer 507 while reads, stop and delete keep working, and new runs are accepted again
// once there is room.
//
// Two ways to make SQLite's writes fail with SQLITE_FULL: PRAGMA max_page_count on the write
// connection (anyone can run that one), and a real full file system, a small tmpfs (needs root
// to mount; CI runs as root, elsewhere the test says why it skips).

#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/transport/http_server.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "tests/server/transport/loopback_clients.h"
#include "tests/server/scratch_directory.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;
using testing::SendOnce;
using Clock = std::chrono::steady_clock;

// Samples of `run_id` the store really holds (channel 0 = t of every stored sample).
std::int64_t StoredSamples(Store& store, std::int64_t run_id) {
  std::int64_t stored = 0;
  store.Read([&](Database& db) {
    Statement count(db, "SELECT COALESCE(SUM(count), 0) FROM samples WHERE run_id = ?1 AND channel = 0");
    count.Bind(1, run_id);
    count.Step();
    stored = count.Integer(0);
  });
  return stored;
}

SampleBatch Batch(std::uint64_t first_seq, std::size_t count, std::size_t width) {
  SampleBatch batch;
  batch.first_seq = first_seq;
  batch.width = width;
  for (std::size_t i = 0; i < count; ++i) {
    batch.values.push_back(static_cast<double>(first_seq + i) * 1e-3);  // t
    for (std::size_t c = 1; c < width; ++c) batch.values.push_back(static_cast<double>(c) + static_cast<double>(i));
  }
  return batch;
}

std::string RunStatusOf(Store& store, std::int64_t id) {
  auto run = store.GetRun(id);
  return run ? run->status : "missing";
}

bool IsActive(const std::string& status) { return status == "queued" || status == "running"; }

// The writer's counters advance only with a commit: a transaction that fails on a full store
// leaves the run's record at what was committed, and the run's record says it lost samples.
TEST(StorageFullTest, RecordCountsOnlyCommittedSamplesWhenATransactionFailsFull) {
  testing::ScratchDirectory dir("wmrlab_storage_full_test");
  Store store((dir / "wmrlab.db").string());
  StoreWriter writer(store);
  const std::int64_t id = store.CreateRun({"full", std::nullopt, "kanayama", json::object(), "test"});
  constexpr std::size_t kWidth = 4;
  writer.RunStarted(id, ChannelLayout{{"t", "a", "b", "c"}});
  writer.PushSamples(id, Batch(0, 500, kWidth));
  writer.Flush();
  ASSERT_EQ(StoredSamples(store, id), 500);

  // No page may be added from now on: the next chunks cannot be written.
  store.Write([](Database& db) {
    const std::int64_t pages = db.QueryInteger("PRAGMA page_count");
    db.QueryInteger("PRAGMA max_page_count = " + std::to_string(pages));
  });
  writer.PushSamples(id, Batch(500, 50000, kWidth));
  writer.Flush();
  RunOutcome outcome;
  outcome.status = RunStatus::kFinished;
  outcome.samples = 50500;
  outcome.end_time = 50.5;
  writer.RunFinished(id, outcome);
  writer.Flush();

  // The finish record may wait for the store's next retry (at most every kProbeInterval).
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (IsActive(RunStatusOf(store, id)) && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const RunRecord run = *store.GetRun(id);
  const std::int64_t stored = StoredSamples(store, id);
  std::printf("max_page_count full: status %s, sample_count %lld, samples_dropped %lld, stored %lld of 50500\n",
              run.status.c_str(), static_cast<long long>(run.sample_count), static_cast<long long>(run.samples_dropped),
              static_cast<long long>(stored));
  EXPECT_GE(writer.stats().failed_transactions, 1u);
  EXPECT_EQ(run.sample_count, stored);
  EXPECT_EQ(run.sample_count + run.samples_dropped, 50500);
  EXPECT_EQ(run.status, "storage_full") << run.message;
  EXPECT_EQ(store.IntegrityCheck(), "ok");

  // Room again: once the store's probe has seen it, a new run is written whole.
  store.Write([](Database& db) { db.QueryInteger("PRAGMA max_page_count = 1073741823"); });
  for (int i = 0; i < 200 && store.WriteRefusal(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_FALSE(store.WriteRefusal().has_value());
  const std::int64_t next = store.CreateRun({"after", std::nullopt, "kanayama", json::object(), "test"});
  writer.RunStarted(next, ChannelLayout{{"t", "a", "b", "c"}});
  writer.PushSamples(next, Batch(0, 3000, kWidth));
  RunOutcome done;
  done.status = RunStatus::kFinished;
  done.samples = 3000;
  writer.RunFinished(next, done);
  const auto later = Clock::now() + std::chrono::seconds(20);
  while (IsActive(RunStatusOf(store, next)) && Clock::now() < later) {
    writer.Flush();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const RunRecord after = *store.GetRun(next);
  EXPECT_EQ(after.status, "finished");
  EXPECT_EQ(after.sample_count, 3000);
  EXPECT_EQ(StoredSamples(store, next), 3000);
}

// A tmpfs of a few MiB, mounted for the test and unmounted after (root only).
class SmallFileSystem {
 public:
  explicit SmallFileSystem(const std::string& size) {
    std::random_device random;
    path_ = "/tmp/storage-full-" + std::to_string(random()) + std::to_string(random());
    std::filesystem::create_directories(path_);
    const std::string options = "size=" + size;
    mounted_ = ::mount("tmpfs", path_.c_str(), "tmpfs", 0, options.c_str()) == 0;
    if (!mounted_) error_ = std::strerror(errno);
  }
  ~SmallFileSystem() {
    if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  bool mounted_ = false;
  std::string error_;
};

// Fills the file system but for `leave` bytes.
void FillAllBut(const std::string& file, const std::string& directory, std::uintmax_t leave) {
  const std::uintmax_t available = std::filesystem::space(directory).available;
  if (available <= leave) return;
  std::ofstream out(file, std::ios::binary);
  const std::string block(64 << 10, 'x');
  for (std::uintmax_t written = 0; written + block.size() <= available - leave; written += block.size()) out << block;
}

TEST(StorageFullTest, FullDiskEndsTheRunStorageFullRefusesWritesKeepsReadsAndRecovers) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to mount a small tmpfs (CI runs as root)";
  SmallFileSystem disk("8m");
  if (!disk.mounted()) GTEST_SKIP() << "could not mount a tmpfs at " << disk.path() << ": " << disk.error();

  Store store(disk.path() + "/wmrlab.db");
  StoreWriter writer(store);
  RunManager runs(store, writer, RunManagerOptions{2});
  auto context = std::make_shared<ApiContext>();
  context->store = &store;
  context->writer = &writer;
  context->version = "test";
  context->runs = &runs;
  context->presets = std::make_shared<const PresetLibrary>(std::string(WMRLAB_SOURCE_DIR) + "/presets");
  auto router = std::make_shared<const Router>(ApiRoutes(context), ApiWebSocketRoutes(context), RouterOptions{});
  HttpServerOptions options;
  options.port = 0;
  HttpServer server(options, router);
  server.Start();
  const unsigned short port = server.port();
  auto get = [&](const std::string& target) {
    auto response = SendOnce(port, http::verb::get, target);
    EXPECT_EQ(response.result_int(), 200) << target << ": " << response.body();
    return json::parse(response.body(), nullptr, false);
  };

  const std::string filler = disk.path() + "/filler";
  FillAllBut(filler, disk.path(), std::uintmax_t{2} << 20);
  // Every control tick recorded at dt = 1e-4: 300,001 samples of ~20 channels, ~48 MB.
  const json heavy = {{"preset", "kanayama-circle"},
                      {"overrides", {{"/duration", 30}, {"/dt", 1e-4}, {"/controller/params/period", 0}}}};
  auto created = SendOnce(port, http::verb::post, "/api/runs", heavy.dump());
  ASSERT_EQ(created.result_int(), 201) << created.body();
  const std::int64_t id = json::parse(created.body())["id"];

  std::string status = "running";
  for (int i = 0; i < 600 && (status == "running" || status == "queued"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    status = get("/api/runs/" + std::to_string(id))["status"];
  }
  const json run = get("/api/runs/" + std::to_string(id));
  const std::int64_t stored = StoredSamples(store, id);
  std::printf("full tmpfs: status %s, sample_count %lld, samples_dropped %lld, stored %lld (%s)\n", status.c_str(),
              static_cast<long long>(run.value("sample_count", -1)), static_cast<long long>(run.value("samples_dropped", -1)),
              static_cast<long long>(stored), run.value("message", "").c_str());
  EXPECT_EQ(status, "storage_full");
  EXPECT_EQ(run["sample_count"].get<std::int64_t>(), stored);
  EXPECT_LT(stored, 300001);

  // Writes are refused with the house error; reads keep working.
  const json small = {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 0.5}}}};
  auto refused = SendOnce(port, http::verb::post, "/api/runs", small.dump());
  std::printf("POST /api/runs on the full disk: %d %s\n", refused.result_int(), refused.body().c_str());
  EXPECT_EQ(refused.result_int(), 507);
  const json refusal = json::parse(refused.body(), nullptr, false);
  EXPECT_EQ(refusal.value(json::json_pointer("/error/code"), std::string()), "storage_full");
  EXPECT_EQ(get("/api/health")["store"]["state"], "storage_full");
  EXPECT_TRUE(get("/api/runs").contains("runs"));
  auto series = SendOnce(port, http::verb::get, "/api/runs/" + std::to_string(id) + "/series?channels=x&max_points=100");
  EXPECT_EQ(series.result_int(), 200) << series.body();

  // Deleting the run works on the full disk; with space back, new runs are accepted again.
  auto deleted = SendOnce(port, http::verb::delete_, "/api/runs/" + std::to_string(id));
  EXPECT_EQ(deleted.result_int(), 200) << deleted.body();
  std::filesystem::remove(filler);
  int accepted_status = 0;
  for (int i = 0; i < 100 && accepted_status != 201; ++i) {
    accepted_status = SendOnce(port, http::verb::post, "/api/runs", small.dump()).result_int();
    if (accepted_status != 201) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(accepted_status, 201);
  EXPECT_EQ(get("/api/health")["store"]["state"], "ok");

  server.Stop();
  server.Wait();
  runs.Shutdown();
  writer.Stop();
  EXPECT_EQ(store.IntegrityCheck(), "ok");
}

}  // namespace
}  // namespace wmrlab

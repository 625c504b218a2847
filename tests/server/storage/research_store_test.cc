// Schema version 2: a version-1 store (as issue 3 shipped it) migrates in place, keeping its
// runs; the research tables work; batches and tunings left running are marked interrupted.

#include <gtest/gtest.h>

#include "server/storage/research_store.h"
#include "server/storage/sqlite_handle.h"
#include "server/storage/store.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// The version-1 schema, verbatim from the first migration.
void CreateVersionOneStore(const std::string& path) {
  Database db(path, /*create=*/true);
  db.Execute(R"sql(
    CREATE TABLE runs (
      id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL, preset TEXT, controller TEXT NOT NULL,
      scenario TEXT NOT NULL, status TEXT NOT NULL, message TEXT NOT NULL DEFAULT '',
      created_at INTEGER NOT NULL, started_at INTEGER, ended_at INTEGER, code_version TEXT NOT NULL,
      end_time REAL, channels TEXT NOT NULL DEFAULT '[]', sample_count INTEGER NOT NULL DEFAULT 0,
      samples_dropped INTEGER NOT NULL DEFAULT 0, steps INTEGER, wall_seconds REAL);
    CREATE INDEX runs_by_status ON runs(status);
    CREATE INDEX runs_by_controller ON runs(controller);
    CREATE INDEX runs_by_preset ON runs(preset);
    CREATE TABLE samples (
      run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE, channel INTEGER NOT NULL,
      chunk INTEGER NOT NULL, first_seq INTEGER NOT NULL, count INTEGER NOT NULL,
      t_first REAL NOT NULL, t_last REAL NOT NULL, data BLOB NOT NULL);
    CREATE UNIQUE INDEX samples_by_run ON samples(run_id, channel, chunk);
    CREATE TABLE metrics (run_id INTEGER PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE, data TEXT NOT NULL);
    CREATE TABLE events (
      id INTEGER PRIMARY KEY, run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
      t REAL NOT NULL, kind TEXT NOT NULL, data TEXT NOT NULL);
    CREATE INDEX events_by_run ON events(run_id, t);
    INSERT INTO runs (name, preset, controller, scenario, status, created_at, code_version, end_time)
      VALUES ('old', 'kanayama-circle', 'kanayama', '{"seed": 3}', 'finished', 1, '0.1.0+old', 20.0);
    INSERT INTO metrics (run_id, data) VALUES (1, '{"effort": 2.5}');
    PRAGMA user_version = 1;
  )sql");
}

TEST(ResearchStoreTest, MigratesAVersionOneStoreKeepingItsRuns) {
  testing::ScratchDirectory dir;
  const std::string path = (dir / "v1.db").string();
  CreateVersionOneStore(path);
  Store store(path);
  EXPECT_EQ(store.schema_version(), kStoreSchemaVersion);
  EXPECT_EQ(store.IntegrityCheck(), "ok");
  auto run = store.GetRun(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->name, "old");
  EXPECT_EQ(run->metrics["effort"], 2.5);
  EXPECT_TRUE(run->manifest.is_null());  // made before manifests existed
  ResearchStore research(store);
  research.SetGolden("kanayama-circle", 1);
  EXPECT_EQ(research.Golden("kanayama-circle")->run_id, 1);
  // A new run carries its manifest.
  NewRun fresh{"new", std::nullopt, "kanayama", json{{"seed", 1}}, "v"};
  const auto id = store.CreateRun(fresh, json{{"scenario_hash", "abc"}});
  EXPECT_EQ(store.GetRun(id)->manifest["scenario_hash"], "abc");
}

TEST(ResearchStoreTest, GoldenBatchesTuningsAndPromotedPresets) {
  testing::ScratchDirectory dir;
  const std::string path = (dir / "store.db").string();
  std::int64_t batch_id = 0, tuning_id = 0;
  {
    Store store(path);
    ResearchStore research(store);
    const auto run = store.CreateRun({"r", std::string("p"), "kanayama", json::object(), "v"});
    research.SetGolden("p", run);
    research.SetGolden("p", run);  // replacing is fine
    EXPECT_EQ(research.ListGolden().size(), 1u);
    EXPECT_TRUE(research.ClearGolden("p"));
    EXPECT_FALSE(research.ClearGolden("p"));

    batch_id = research.CreateBatch("b", json{{"mode", "grid"}}, json::array({json::object(), json::object()}));
    research.AddBatchMember(batch_id, 1, run);
    auto batch = research.GetBatch(batch_id);
    ASSERT_TRUE(batch);
    EXPECT_EQ(batch->plan.size(), 2u);
    ASSERT_EQ(batch->members.size(), 1u);
    EXPECT_EQ(batch->members[0].index, 1);
    EXPECT_EQ(batch->members[0].run_status, "queued");

    tuning_id = research.CreateTuning("t", json{{"request", json::object()}});
    research.AddTrial(tuning_id, {0, json{{"/k", 1.0}}, 3.5, "finished", {run}});
    research.AddTrial(tuning_id, {1, json{{"/k", 2.0}}, std::nullopt, "diverged", {}});
    auto tuning = research.GetTuning(tuning_id);
    ASSERT_EQ(tuning->trials.size(), 2u);
    EXPECT_EQ(*tuning->trials[0].objective, 3.5);
    EXPECT_FALSE(tuning->trials[1].objective);

    EXPECT_TRUE(research.AddPromotedPreset("mine", json{{"name", "mine"}}, run));
    EXPECT_FALSE(research.AddPromotedPreset("mine", json{{"name", "other"}}, run));
    EXPECT_EQ(research.PromotedPreset("mine")->at("name"), "mine");
    EXPECT_EQ(research.PromotedPresetNames(), std::vector<std::string>{"mine"});
  }
  // Reopened: what was left running is interrupted, runs and batches alike.
  Store store(path);
  ResearchStore research(store);
  EXPECT_EQ(research.GetBatch(batch_id)->status, "interrupted");
  EXPECT_EQ(research.GetTuning(tuning_id)->status, "interrupted");
  EXPECT_EQ(research.GetBatch(batch_id)->members[0].run_status, "interrupted");
}

}  // namespace
}  // namespace wmrlab

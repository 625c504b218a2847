// One parse and one build per submitted run (issue 11, "prepare once"): a RunManager given
// catalogs that wrap the built-in factories with counters takes a plain preset, a formation
// (whose controller owns a worker pool) and an event replay from submission to their end, and
// each run's scenario is resolved once and every component made once. Also: a viewer told
// "finished" finds the run finished, with its metrics, in the store.

#include <atomic>
#include <chrono>
#include <limits>
#include <mutex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "controllers/assembly/simulation_builder.h"
#include "server/live/run_manager.h"
#include "server/scenarios/presets.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "tests/server/scratch_directory.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;

struct Counts {
  std::atomic<int> parses{0};  // plant specs resolved: once per ParseScenario-equivalent pass
  std::atomic<int> plants{0}, references{0}, controllers{0}, disturbances{0};
};

// Copies `from` into `to` with every make counted in `builds` and, when `resolves` is given,
// every resolve counted there.
template <typename Product, typename Declaration, typename... Context>
void CountInto(const FactoryTable<Product, Declaration, Context...>& from, FactoryTable<Product, Declaration, Context...>& to, std::atomic<int>& builds,
               std::atomic<int>* resolves = nullptr) {
  for (const auto& [name, original] : from.entries()) {
    auto entry = original;
    entry.make = [&builds, make = original.make](const json& params, Context... context) {
      ++builds;
      return make(params, context...);
    };
    if (resolves) {
      entry.resolve = [resolves, resolve = original.resolve, schema = original.schema](
                          const json& params, const std::string& pointer, ValidationIssues& issues) {
        ++*resolves;
        return resolve ? resolve(params, pointer, issues) : schema.Resolve(params, pointer, issues);
      };
    }
    to.Add(std::move(entry));
  }
}

struct CountingCatalogs {
  CountingCatalogs() {
    const SimulationCatalogs built_in = BuiltInCatalogs();
    CountInto(built_in.plants, plants, counts.plants, &counts.parses);
    CountInto(built_in.references, references, counts.references);
    CountInto(built_in.controllers, controllers, counts.controllers);
    CountInto(built_in.disturbances, disturbances, counts.disturbances);
  }
  Counts counts;
  PlantCatalog plants;
  ReferenceCatalog references;
  ControllerCatalog controllers;
  DisturbanceCatalog disturbances;
  SimulationCatalogs view{plants, references, disturbances, controllers};
};

json Preset(const std::string& name, const json& overrides) {
  json scenario = PresetLibrary(std::string(WMRLAB_SOURCE_DIR) + "/presets").Load(name);
  for (const auto& [pointer, value] : overrides.items()) scenario[json::json_pointer(pointer)] = value;
  return scenario;
}

class PrepareOnceTest : public ::testing::Test {
 protected:
  PrepareOnceTest() : store_((dir_ / "wmrlab.db").string()), writer_(store_) {}
  ~PrepareOnceTest() override {
    runs_.reset();
    writer_.Stop();
  }
  void Start() {
    RunManagerOptions options;
    options.workers = 1;
    options.catalogs = &catalogs_.view;
    runs_ = std::make_unique<RunManager>(store_, writer_, options);
  }
  std::string WaitEnded(std::int64_t id) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (runs_->IsActive(id) && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    auto run = store_.GetRun(id);
    return run ? run->status : "missing";
  }
  // Components made for one run with `disturbance_count` disturbances, once each.
  void ExpectBuiltOnce(std::size_t disturbance_count) {
    EXPECT_EQ(catalogs_.counts.parses.load(), 1);
    EXPECT_EQ(catalogs_.counts.plants.load(), 1);
    EXPECT_EQ(catalogs_.counts.references.load(), 1);
    EXPECT_EQ(catalogs_.counts.controllers.load(), 1);
    EXPECT_EQ(catalogs_.counts.disturbances.load(), static_cast<int>(disturbance_count));
  }

  testing::ScratchDirectory dir_{"wmrlab_prepare_once"};
  Store store_;
  StoreWriter writer_;
  CountingCatalogs catalogs_;
  std::unique_ptr<RunManager> runs_;
};

TEST_F(PrepareOnceTest, APlainPresetIsParsedAndBuiltOnce) {
  Start();
  const json scenario = Preset("kanayama-circle", {{"/duration", 0.5}, {"/realtime_factor", 0}});
  const auto submitted = runs_->Submit(scenario, std::string("kanayama-circle"));
  EXPECT_EQ(WaitEnded(submitted.id), "finished");
  ExpectBuiltOnce(scenario.value("disturbances", json::array()).size());
}

TEST_F(PrepareOnceTest, AFormationIsParsedAndBuiltOnce) {
  Start();
  const json scenario = Preset("formation-line", {{"/duration", 0.2}});
  const auto submitted = runs_->Submit(scenario, std::string("formation-line"));
  EXPECT_EQ(WaitEnded(submitted.id), "finished");
  ExpectBuiltOnce(scenario.value("disturbances", json::array()).size());
}

TEST_F(PrepareOnceTest, AReplayIsParsedAndBuiltOnce) {
  Start();
  const json scenario = Preset("kanayama-circle", {{"/duration", 0.5}, {"/realtime_factor", 0}});
  RunManager::SubmitOptions options;
  options.scheduled_changes = {{0.2, {{"k1", 2.0}}}};
  options.replayed_from = 1;
  const auto submitted = runs_->Submit(scenario, std::move(options));
  EXPECT_EQ(WaitEnded(submitted.id), "finished");
  ExpectBuiltOnce(scenario.value("disturbances", json::array()).size());
  EXPECT_EQ(store_.ListEvents(submitted.id, std::string("params_changed"), 10, 0).size(), 1u);
}

TEST_F(PrepareOnceTest, ARefusedScenarioReportsEveryIssueAndStoresNothing) {
  Start();
  // A model-based law on a kinematic plant (only a built controller knows it) and a bad dt.
  json scenario = Preset("kanayama-circle", {{"/dt", -1}});
  scenario["controller"] = {{"type", "computed-torque"}, {"params", json::object()}};
  try {
    runs_->Submit(scenario, std::nullopt);
    ADD_FAILURE() << "accepted";
  } catch (const ValidationError& error) {
    bool dt = false;
    for (const auto& issue : error.issues()) dt = dt || issue.pointer == "/dt";
    // The dt and the controller's refusal of the plant, reported together.
    EXPECT_TRUE(dt) << error.what();
    EXPECT_GE(error.issues().size(), 2u) << error.what();
  }
  EXPECT_EQ(catalogs_.counts.parses.load(), 1);
  EXPECT_TRUE(store_.ListRuns(RunQuery{}).runs.empty());
}

TEST_F(PrepareOnceTest, AViewerToldFinishedFindsTheRunFinishedInTheStore) {
  Start();
  // Paced, so the viewer joins while the run is live (a quarter of a second).
  const json scenario = Preset("kanayama-circle", {{"/duration", 1.0}, {"/realtime_factor", 4}});
  const auto submitted = runs_->Submit(scenario, std::nullopt);
  std::mutex mutex;
  std::string stored_status;
  bool stored_metrics = false, told = false;
  ViewerHandle viewer;
  viewer.key = &mutex;
  viewer.send = [&](Frame frame) {
    const json parsed = json::parse(*frame, nullptr, false);
    if (!parsed.is_object() || parsed.value("type", "") != "status") return;
    // What GET /api/runs/{id} would answer at this very moment.
    const auto run = store_.GetRun(submitted.id);
    std::lock_guard<std::mutex> lock(mutex);
    told = true;
    stored_status = run ? run->status : "missing";
    stored_metrics = run && run->metrics.is_object() && !run->metrics.empty();
  };
  viewer.close = [] {};
  auto broadcaster = runs_->Broadcaster(submitted.id);
  ASSERT_TRUE(broadcaster);
  ASSERT_TRUE(broadcaster->Join(viewer, 30, json{{"id", submitted.id}}));
  EXPECT_EQ(WaitEnded(submitted.id), "finished");
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_TRUE(told);
  EXPECT_EQ(stored_status, "finished");
  EXPECT_TRUE(stored_metrics);
}

}  // namespace
}  // namespace wmrlab

// The run query (server/research/run_query.h) over a store seeded directly
// (tests/server/research/seed_runs.h), and the run labels (server/storage/run_metadata.h).

#include "server/research/run_query.h"

#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "server/storage/run_metadata.h"
#include "tests/server/research/seed_runs.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

class RunQueryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::ScratchDirectory("wmrlab_run_query_test");
    store_ = new Store((*dir_ / "runs.db").string());
    testing::SeedRuns(*store_, 1000);
  }
  static void TearDownTestSuite() {
    delete store_;
    delete dir_;
  }
  static RunListPage List(const std::string& filter, int limit = 500) {
    RunListRequest request;
    request.filter = filter;
    request.limit = limit;
    return ListRunsByQuery(*store_, request);
  }
  static std::size_t ErrorAt(const std::string& filter) {
    try {
      List(filter);
    } catch (const QueryError& e) {
      return e.position();
    }
    ADD_FAILURE() << "no error for " << filter;
    return 0;
  }
  static testing::ScratchDirectory* dir_;
  static Store* store_;
};
testing::ScratchDirectory* RunQueryTest::dir_ = nullptr;
Store* RunQueryTest::store_ = nullptr;

TEST_F(RunQueryTest, FieldsTagsMetricsAndParamsSelectTheRightCounts) {
  EXPECT_EQ(List("").total, 1000);
  EXPECT_EQ(List("controller = rmpc").total, 250);
  EXPECT_EQ(List("tag = thesis").total, 100);
  EXPECT_EQ(List("tag = 'batch:7'").total, 20);
  EXPECT_EQ(List("tag = batch:7 and tag = thesis").total, 20);  // every 50th is also a 10th
  EXPECT_EQ(List("tag != thesis").total, 900);
  EXPECT_EQ(List("tag ~ BATCH").total, 20);
  EXPECT_EQ(List("preset = kanayama-circle").total, 500);
  EXPECT_EQ(List("preset != kanayama-circle").total, 500);  // a run of no preset is not kanayama-circle
  // rms = (i % 1000) / 10000 < 0.005 for i < 50, less the NaN at i = 0: 49 runs.
  EXPECT_EQ(List("metrics.errors.position_error.rms < 0.005").total, 49);
  // "NaN" passes neither side of a numeric comparison; != holds for it.
  EXPECT_EQ(List("metrics.errors.position_error.rms >= 0").total, 1000 - 11);  // 11 multiples of 97 below 1000
  EXPECT_EQ(List("metrics.errors.position_error.rms != 0.5").total, 1000);
  EXPECT_EQ(List("metrics.errors.position_error.rms = NaN").total, 11);
  EXPECT_EQ(List("params.controller.params.k1 = 2").total, 100);  // i % 10 == 4
  EXPECT_EQ(List("controller = rmpc and (params.controller.params.k1 = 0 or params.controller.params.k1 = 1)").total,
            100);  // i % 4 == 0 with i % 10 == 0 (i % 20 == 0: 50) or i % 10 == 2 (i % 20 == 12: 50)
  EXPECT_EQ(List("name ~ 'RUN 99'").total, 11);  // run 99, run 990..999
  EXPECT_EQ(List("note = 'a note'").total, 334);
  EXPECT_EQ(List("created >= 1765000990000").total, 10);
  EXPECT_EQ(List("created < 2025-12-06T05:46:50Z").total, 10);  // 1765000010000 ms
  EXPECT_EQ(List("id <= 5 or id > 995").total, 10);
}

TEST_F(RunQueryTest, ValuesAreBoundNeverPasted) {
  EXPECT_EQ(List("name = \"x' OR 1=1 --\"").total, 0);
  EXPECT_EQ(List("name = 'run 1\" OR \"1\"=\"1'").total, 0);
  EXPECT_EQ(List("params.controller.params.k1 = '1) OR (1=1'").total, 0);
  EXPECT_EQ(List("name ~ '%'").total, 0);  // LIKE's wildcards are literal
  EXPECT_EQ(List("name ~ _").total, 0);
}

TEST_F(RunQueryTest, BadQueriesNameTheCharacterAndWhatWasExpected) {
  EXPECT_EQ(ErrorAt("controller = rmpc and"), 21u);
  EXPECT_EQ(ErrorAt("controler = rmpc"), 0u);
  EXPECT_EQ(ErrorAt("controller rmpc"), 11u);
  EXPECT_EQ(ErrorAt("controller = "), 13u);
  EXPECT_EQ(ErrorAt("(tag = a"), 8u);
  EXPECT_EQ(ErrorAt("tag = a)"), 7u);
  EXPECT_EQ(ErrorAt("tag < a"), 4u);
  EXPECT_EQ(ErrorAt("name = 'open"), 7u);
  EXPECT_EQ(ErrorAt("created > yesterday"), 10u);
  EXPECT_EQ(ErrorAt("metrics. < 1"), 0u);
  EXPECT_EQ(ErrorAt("name = a ; drop"), 9u);
  try {
    List("controller = rmpc and");
  } catch (const QueryError& e) {
    EXPECT_NE(std::string(e.what()).find("at character 22: expected a field"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ErrorAt(std::string(kMaxQueryChars + 1, ' ')), kMaxQueryChars);
  EXPECT_EQ(ErrorAt(std::string(kMaxQueryDepth + 1, '(') + "id = 1" + std::string(kMaxQueryDepth + 1, ')')),
            static_cast<std::size_t>(kMaxQueryDepth));
  std::string many = "id = 1";
  for (int i = 0; i < kMaxQueryComparisons; ++i) many += " or id = 1";
  EXPECT_GT(ErrorAt(many), 0u);
}

TEST_F(RunQueryTest, SortsByAnyFieldOrMetricWithNaNLastAndReturnsTheMetricsAsked) {
  RunListRequest request;
  request.filter = "tag = thesis";
  request.sort = "/errors/position_error/rms";
  request.ascending = true;
  request.metrics = {"/errors/position_error/rms", "errors.position_error.e_max", "params.controller.params.k1"};
  request.limit = 500;
  RunListPage page = ListRunsByQuery(*store_, request);
  ASSERT_EQ(page.rows.size(), 100u);
  EXPECT_EQ(page.total, 100);
  // i = 0 and i = 970 are tagged thesis and have a NaN rms: the last two, whichever the order.
  double previous = -1;
  for (std::size_t i = 0; i < page.rows.size(); ++i) {
    const json& value = page.rows[i].metric_values["/errors/position_error/rms"];
    if (i + 2 < page.rows.size()) {
      ASSERT_TRUE(value.is_number()) << i;
      EXPECT_GE(value.get<double>(), previous);
      previous = value.get<double>();
    } else {
      EXPECT_EQ(value, "NaN") << i;
    }
    EXPECT_TRUE(page.rows[i].metric_values["params.controller.params.k1"].is_number());
    EXPECT_TRUE(std::count(page.rows[i].run.tags.begin(), page.rows[i].run.tags.end(), "thesis"));
  }
  request.ascending = false;
  page = ListRunsByQuery(*store_, request);
  EXPECT_EQ(page.rows.back().metric_values["/errors/position_error/rms"], "NaN");
  EXPECT_GE(page.rows.front().metric_values["/errors/position_error/rms"].get<double>(),
            page.rows[1].metric_values["/errors/position_error/rms"].get<double>());

  request = RunListRequest{};
  request.sort = "name";
  request.ascending = true;
  request.limit = 3;
  request.offset = 1;
  page = ListRunsByQuery(*store_, request);
  ASSERT_EQ(page.rows.size(), 3u);
  EXPECT_EQ(page.rows[0].run.name, "run 1");
  EXPECT_EQ(page.rows[1].run.name, "run 10");
  EXPECT_EQ(page.total, 1000);

  request.sort = "nonsense";
  EXPECT_THROW(ListRunsByQuery(*store_, request), std::invalid_argument);
  request.sort.reset();
  request.metrics = {"/bad key"};
  EXPECT_THROW(ListRunsByQuery(*store_, request), std::invalid_argument);
}

TEST(RunLabels, BoundsNameTheFieldValueAndRule) {
  RunLabels labels;
  EXPECT_FALSE(ParseRunLabels(json{{"name", "k1 sweep #17 k1=2"}, {"tags", {"thesis", "batch:7"}}, {"note", "x"}}, labels));
  EXPECT_EQ(*labels.name, "k1 sweep #17 k1=2");
  EXPECT_EQ(labels.tags->size(), 2u);
  auto problem = [](const json& body) {
    RunLabels ignored;
    auto found = ParseRunLabels(body, ignored);
    return found ? found->field : std::string("none");
  };
  EXPECT_EQ(problem({{"name", ""}}), "/name");
  EXPECT_EQ(problem({{"name", std::string(201, 'a')}}), "/name");
  EXPECT_EQ(problem({{"name", 5}}), "/name");
  EXPECT_EQ(problem({{"tags", "thesis"}}), "/tags");
  EXPECT_EQ(problem({{"tags", json::array({"ok", "has space"})}}), "/tags/1");
  EXPECT_EQ(problem({{"tags", json::array({"a", "a"})}}), "/tags/1");
  EXPECT_EQ(problem({{"tags", json::array({std::string(65, 'a')})}}), "/tags/0");
  json many = json::array();
  for (int i = 0; i < 33; ++i) many.push_back(std::string("t").append(std::to_string(i)));  // not "t" + ...: GCC 12 -Wrestrict
  EXPECT_EQ(problem({{"tags", many}}), "/tags");
  EXPECT_EQ(problem({{"note", std::string(10001, 'n')}}), "/note");
  EXPECT_EQ(problem({{"note", std::string(10000, 'n')}}), "none");
  RunLabels bad;
  auto found = ParseRunLabels(json{{"tags", json::array({"a b"})}}, bad);
  ASSERT_TRUE(found);
  EXPECT_NE(found->message.find("\"a b\""), std::string::npos);
  EXPECT_NE(found->rule.find("A-Z a-z 0-9 _ . : -"), std::string::npos);
}

TEST(RunLabels, StoredAtCreationEditedLaterAndGoneWithTheRun) {
  testing::ScratchDirectory dir("wmrlab_run_labels_test");
  Store store((dir / "runs.db").string());
  NewRun run{"first", std::nullopt, "kanayama", json{{"name", "first"}}, "test", "a note", {"thesis", "ch3"}};
  const std::int64_t id = store.CreateRun(run);
  auto stored = store.GetRun(id);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->note, "a note");
  EXPECT_EQ(stored->tags, (std::vector<std::string>{"ch3", "thesis"}));
  RunLabels change;
  change.name = "renamed";
  change.tags = std::vector<std::string>{"final"};
  EXPECT_TRUE(UpdateRunLabels(store, id, change));
  EXPECT_FALSE(UpdateRunLabels(store, id + 100, change));
  stored = store.GetRun(id);
  EXPECT_EQ(stored->name, "renamed");
  EXPECT_EQ(stored->note, "a note");  // not in the change: kept
  EXPECT_EQ(stored->tags, std::vector<std::string>{"final"});
  RunListRequest request;
  request.filter = "tag = final";
  EXPECT_EQ(ListRunsByQuery(store, request).total, 1);
  // A run that ended can be deleted; its tags go with it (ON DELETE CASCADE).
  store.Write([&](Database& db) {
    Statement end(db, "UPDATE runs SET status = 'finished' WHERE id = ?1");
    end.Bind(1, id).Run();
  });
  EXPECT_EQ(store.DeleteRun(id), Store::DeleteResult::kDeleted);
  EXPECT_EQ(ListRunsByQuery(store, request).total, 0);
  store.Read([&](Database& db) { EXPECT_EQ(db.QueryInteger("SELECT COUNT(*) FROM run_tags"), 0); });
}

}  // namespace
}  // namespace wmrlab

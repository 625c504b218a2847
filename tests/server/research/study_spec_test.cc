// Study files (server/research/study_spec.h): every problem named with its JSON pointer, the
// reduced version's keys replacing the study's; and the verdict rules (study_verdict.h) judged
// on made-up member values.

#include <cmath>
#include <limits>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/research/study_spec.h"
#include "server/research/study_verdict.h"
#include "wmrlab_source_dir.h"

namespace wmrlab {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using json = nlohmann::json;

json Minimal() {
  return json::parse(R"({
    "paper": "000", "title": "t", "claim": "c", "where": "Fig. 1",
    "runs": [{"label": "a", "base": {"preset": "kanayama-circle"}, "seeds": {"first": 1, "count": 3}},
             {"label": "b", "base": {"preset": "kanayama-circle"}, "seeds": {"first": 1, "count": 3}}],
    "metrics": [{"name": "rms", "pointer": "/errors/position_error/rms", "unit": "m"}],
    "verdict": {"rule": "paired_difference", "a": "a", "b": "b", "metric": "rms", "expect": "a<b"},
    "expected_verdict": "reproduced"
  })");
}

std::vector<std::string> Pointers(const json& document, bool reduced = false) {
  ValidationIssues issues;
  ParseStudy(document, "x", reduced, issues);
  std::vector<std::string> pointers;
  for (const auto& issue : issues.issues()) pointers.push_back(issue.pointer);
  return pointers;
}

TEST(StudySpecTest, AMinimalStudyParses) {
  ValidationIssues issues;
  const Study study = ParseStudy(Minimal(), "x", false, issues);
  ASSERT_TRUE(issues.empty()) << issues.Message();
  ASSERT_EQ(study.groups.size(), 2u);
  EXPECT_EQ(study.groups[0].members, 3u);
  EXPECT_FALSE(study.groups[0].batch.contains("label"));  // a batch document again
  ASSERT_EQ(study.verdicts.size(), 1u);
  EXPECT_EQ(study.verdicts[0].expected, "reproduced");
}

TEST(StudySpecTest, EveryProblemIsNamedWithItsPointer) {
  json document = Minimal();
  document["runs"][1]["label"] = "a";                  // duplicate
  document["runs"][0]["seeds"]["count"] = 0;           // a batch problem, under /runs/0
  document["metrics"][0]["pointer"] = "no-slash";
  document["verdict"]["metric"] = "nope";
  document["verdict"]["expect"] = "a=b";
  document["expected_verdict"] = "maybe";
  document["surprise"] = 1;
  const auto pointers = Pointers(document);
  for (const char* expected : {"/runs/1/label", "/runs/0/seeds/count", "/metrics/0/pointer", "/verdict/metric",
                               "/verdict/expect", "/expected_verdict", "/surprise"})
    EXPECT_NE(std::find(pointers.begin(), pointers.end(), expected), pointers.end()) << expected;
}

TEST(StudySpecTest, PairedGroupsMustHaveEqualPlans) {
  json document = Minimal();
  document["runs"][1]["seeds"]["count"] = 4;
  const auto pointers = Pointers(document);
  EXPECT_NE(std::find(pointers.begin(), pointers.end(), "/verdict/b"), pointers.end());
}

TEST(StudySpecTest, TheReducedKeysReplaceTheStudysAndReportUnderReduced) {
  json document = Minimal();
  document["reduced"] = {{"runs", {{{"label", "a"}, {"base", {{"preset", "kanayama-circle"}}}, {"seeds", {{"first", 1}, {"count", 2}}}},
                                   {{"label", "b"}, {"base", {{"preset", "kanayama-circle"}}}, {"seeds", {{"first", 1}, {"count", 2}}}}}},
                         {"note", "2 seeds"}};
  document["expected_verdict_reduced"] = "not_reproduced";
  ValidationIssues issues;
  const Study reduced = ParseStudy(document, "x", true, issues);
  ASSERT_TRUE(issues.empty()) << issues.Message();
  EXPECT_EQ(reduced.groups[0].members, 2u);
  EXPECT_EQ(reduced.verdicts[0].expected, "not_reproduced");
  EXPECT_EQ(reduced.reduced_note, "2 seeds");
  document["reduced"]["runs"][0]["seeds"]["count"] = -1;
  const auto pointers = Pointers(document, true);
  EXPECT_NE(std::find(pointers.begin(), pointers.end(), "/reduced/runs/0/seeds/count"), pointers.end());
}

TEST(StudySpecTest, VerdictsListNeedsNamesAndExpectations) {
  json document = Minimal();
  document.erase("verdict");
  document.erase("expected_verdict");
  document["verdicts"] = json::array({{{"name", "one"}, {"rule", "unverifiable"}, {"reason", "no data"}, {"expected", "unverifiable"}},
                                      {{"name", "one"}, {"rule", "threshold"}, {"group", "zz"}, {"metric", "rms"}, {"op", "<"},
                                       {"value", 1}}});
  const auto pointers = Pointers(document);
  for (const char* expected : {"/verdicts/1/name", "/verdicts/1/group", "/verdicts/1/expected"})
    EXPECT_NE(std::find(pointers.begin(), pointers.end(), expected), pointers.end()) << expected;
}

TEST(StudySpecTest, TheFixturesAndTheShippedStudiesLoad) {
  for (const char* folder : {"tests/server/research/studies", "studies"}) {
    const auto directory = std::filesystem::path(WMRLAB_SOURCE_DIR) / folder;
    for (const auto& listing : ListStudies(directory)) {
      EXPECT_TRUE(listing.study.has_value()) << listing.path << ": " << listing.error;
      if (listing.study && listing.study->has_reduced) {
        EXPECT_NO_THROW(LoadStudy(directory, listing.path.string(), true)) << listing.path;
      }
    }
  }
}

// Groups "a" and "b" with the given values of the study's one metric.
std::vector<StudyGroupResult> Groups(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<StudyGroupResult> groups(2);
  groups[0].label = "a";
  groups[1].label = "b";
  for (std::size_t i = 0; i < a.size(); ++i) groups[0].members.push_back({i, 1, "finished", json::object(), i, {a[i]}});
  for (std::size_t i = 0; i < b.size(); ++i) groups[1].members.push_back({i, 2, "finished", json::object(), i, {b[i]}});
  return groups;
}

TEST(StudyVerdictTest, ThresholdRankingAndPairedDifference) {
  ValidationIssues issues;
  const Study study = ParseStudy(Minimal(), "x", false, issues);
  const auto groups = Groups({1, 2, 3}, {2, 3, 4.5});
  EXPECT_EQ(JudgeRule(study, {{"rule", "threshold"}, {"group", "a"}, {"metric", "rms"}, {"op", "<="}, {"value", 3}, {"aggregate", "max"}},
                      groups)["verdict"], "reproduced");
  EXPECT_EQ(JudgeRule(study, {{"rule", "threshold"}, {"group", "a"}, {"metric", "rms"}, {"op", "<"}, {"value", 3}, {"aggregate", "all"}},
                      groups)["verdict"], "not_reproduced");
  EXPECT_EQ(JudgeRule(study, {{"rule", "ranking"}, {"metric", "rms"}, {"order", {"a", "b"}}}, groups)["verdict"], "reproduced");
  const json wrong = JudgeRule(study, {{"rule", "ranking"}, {"metric", "rms"}, {"order", {"b", "a"}}}, groups);
  EXPECT_EQ(wrong["verdict"], "not_reproduced");
  EXPECT_EQ(wrong["observed_order"], json({"a", "b"}));
  const json paired = JudgeRule(study, study.verdicts[0].rule, groups);
  EXPECT_EQ(paired["verdict"], "reproduced") << paired.dump();
  EXPECT_EQ(paired["n"], 3);
  EXPECT_NE(paired["reason"].get<std::string>().find("p = "), std::string::npos);
}

TEST(StudyVerdictTest, AFailedRunIsNaNAndSatisfiesNoThreshold) {
  ValidationIssues issues;
  const Study study = ParseStudy(Minimal(), "x", false, issues);
  const auto groups = Groups({1, kNaN, 1}, {2, 3, 4});
  const json judged = JudgeRule(study, {{"rule", "threshold"}, {"group", "a"}, {"metric", "rms"}, {"op", "<"}, {"value", 5}}, groups);
  EXPECT_EQ(judged["verdict"], "not_reproduced");
  EXPECT_EQ(judged["failed"], 1);
  EXPECT_NE(judged["reason"].get<std::string>().find("1 of 3 runs"), std::string::npos) << judged["reason"];
}

TEST(StudyVerdictTest, WhereRestrictsAVariedGroupToOneGridPoint) {
  ValidationIssues issues;
  const Study study = ParseStudy(Minimal(), "x", false, issues);
  auto groups = Groups({1, 10, 1}, {2, 3, 4});
  for (std::size_t i = 0; i < 3; ++i) groups[0].members[i].values = {{"/x", i == 1 ? 2 : 1}};
  json rule = {{"rule", "threshold"}, {"group", "a"}, {"metric", "rms"}, {"op", "<"}, {"value", 5}, {"aggregate", "all"}};
  EXPECT_EQ(JudgeRule(study, rule, groups)["verdict"], "not_reproduced");
  rule["where"] = {{"/x", 1}};
  const json judged = JudgeRule(study, rule, groups);
  EXPECT_EQ(judged["verdict"], "reproduced");
  EXPECT_EQ(judged["n"], 2);
}

TEST(StudyVerdictTest, CombiningVerdicts) {
  EXPECT_EQ(CombineVerdicts({"reproduced", "reproduced"}), "reproduced");
  EXPECT_EQ(CombineVerdicts({"reproduced", "unverifiable"}), "unverifiable");
  EXPECT_EQ(CombineVerdicts({"unverifiable", "not_reproduced"}), "not_reproduced");
}

}  // namespace
}  // namespace wmrlab

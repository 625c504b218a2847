// The rules of server/scenarios/scenario_overrides.h, one by one: what a pointer may replace, add and
// append, what it is refused (with the pointer's field and the rule), and that a refusal leaves
// the document as it was and never grows an array to a client's index.

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/research/batch_plan.h"
#include "server/scenarios/scenario_overrides.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using ::testing::HasSubstr;

json Document() {
  return json::parse(R"({"duration": 20, "controller": {"type": "kanayama", "params": {"k1": 1}},
                         "disturbances": [{"type": "sine"}], "record": {"channels": []}, "a/b": {"~": 1}})");
}

TEST(ScenarioOverrides, ReplacesAddsAKeyAndAppendsAtTheEnd) {
  json document = Document();
  EXPECT_EQ(ApplyPointerOverride(document, "/duration", 5), std::nullopt);
  EXPECT_EQ(ApplyPointerOverride(document, "/controller/params/k2", 3), std::nullopt);  // a new key of an object
  EXPECT_EQ(ApplyPointerOverride(document, "/disturbances/0/type", "step"), std::nullopt);
  EXPECT_EQ(ApplyPointerOverride(document, "/disturbances/1", json{{"type", "sine"}}), std::nullopt);  // at size
  EXPECT_EQ(ApplyPointerOverride(document, "/disturbances/-", json{{"type", "gust"}}), std::nullopt);  // "-"
  EXPECT_EQ(ApplyPointerOverride(document, "/record/channels/0", "x"), std::nullopt);
  EXPECT_EQ(ApplyPointerOverride(document, "/a~1b/~0", 2), std::nullopt);  // escapes
  EXPECT_EQ(document["duration"], 5);
  EXPECT_EQ(document["controller"]["params"], json({{"k1", 1}, {"k2", 3}}));
  EXPECT_EQ(document["disturbances"].size(), 3u);
  EXPECT_EQ(document["disturbances"][0]["type"], "step");
  EXPECT_EQ(document["disturbances"][2]["type"], "gust");
  EXPECT_EQ(document["record"]["channels"], json({"x"}));
  EXPECT_EQ(document["a/b"]["~"], 2);
}

TEST(ScenarioOverrides, RefusesWhatWouldCreateOrResizeAndLeavesTheDocumentAlone) {
  struct Case {
    std::string pointer;
    std::string rule_part;
  };
  const std::vector<Case> cases = {
      {"/disturbances/100000000", "an array of 1 elements: an override replaces an element at 0..0 or appends one at 1"},
      {"/disturbances/2", "not at \"2\""},
      {"/disturbances/1/type", "not at \"1\""},          // appending is for the last token only
      {"/disturbances/-/type", "not at \"-\""},
      {"/disturbances/01", "not an index"},             // leading zero
      {"/disturbances/x", "not an index"},
      {"/disturbances/-1", "not an index"},
      {"/disturbances/9999999999", "not an index"},     // more than 9 digits
      {"/duration/x", "/duration is a number, not an object or array"},
      {"/controller/type/x", "/controller/type is a string"},
      {"/plant/params/k", "the scenario has no key \"plant\""},  // parents must exist
      {"/controller/gains/k1", "/controller has no key \"gains\""},
      {"duration", "must be a JSON pointer starting with /"},
      {"", "must be a JSON pointer starting with /"},
      {"/a~2", "'~' must be followed by 0"},
      {"/a~", "'~' must be followed by 0"},
      {"/" + std::string(kMaxOverridePointerLength, 'k'), "at most 512 characters"},
  };
  const json before = Document();
  for (const Case& c : cases) {
    json document = before;
    const auto rule = ApplyPointerOverride(document, c.pointer, 1);
    ASSERT_TRUE(rule.has_value()) << c.pointer;
    EXPECT_THAT(*rule, HasSubstr(c.rule_part)) << c.pointer;
    EXPECT_EQ(document, before) << c.pointer;
  }
}

TEST(ScenarioOverrides, ApplyOverridesNamesEachRefusedPointerAsItsFieldInTheBody) {
  json scenario = Document();
  ValidationIssues issues;
  const json overrides = {{"/disturbances/100000000", 1}, {"/duration", 3}, {"/duration/x", 1}};
  EXPECT_FALSE(ApplyOverrides(scenario, overrides, "/base/overrides", issues));
  ASSERT_EQ(issues.size(), 2u);
  EXPECT_EQ(issues.issues()[0].pointer, "/base/overrides/~1disturbances~1100000000");
  EXPECT_EQ(issues.issues()[0].got, "\"/disturbances/100000000\"");
  EXPECT_EQ(issues.issues()[1].pointer, "/base/overrides/~1duration~1x");
  EXPECT_EQ(scenario["disturbances"].size(), 1u);  // nothing grew
  EXPECT_EQ(scenario["duration"], 3);
}

TEST(ScenarioOverrides, CapsTheNumberOfOverridesPerRequest) {
  json overrides = json::object();
  for (std::size_t i = 0; i <= kMaxOverridesPerRequest; ++i) overrides["/k" + std::to_string(i)] = 1;
  json scenario = Document();
  ValidationIssues issues;
  EXPECT_FALSE(ApplyOverrides(scenario, overrides, "/overrides", issues));
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues.issues()[0].pointer, "/overrides");
  EXPECT_THAT(issues.issues()[0].rule, HasSubstr("at most 256 overrides"));
  EXPECT_FALSE(scenario.contains("k0"));
}

TEST(ScenarioOverrides, FindAtPointerOnlyFindsExistingValues) {
  const json document = Document();
  std::string rule;
  ASSERT_NE(FindAtPointer(document, "/controller/params/k1", rule), nullptr);
  EXPECT_EQ(*FindAtPointer(document, "/disturbances/0/type", rule), "sine");
  EXPECT_EQ(FindAtPointer(document, "/disturbances/1", rule), nullptr);
  EXPECT_THAT(rule, HasSubstr("has no element \"1\""));
  EXPECT_EQ(FindAtPointer(document, "/disturbances/-", rule), nullptr);
  EXPECT_EQ(FindAtPointer(document, "/controller/params/k9", rule), nullptr);
  EXPECT_THAT(rule, HasSubstr("/controller/params has no key \"k9\""));
}

TEST(ScenarioOverrides, BatchAxesAndPointsAreCheckedAgainstTheBaseAtTheirPlaceInTheDocument) {
  ValidationIssues issues;
  const json document = json::parse(R"({"base": {"preset": "x"}, "mode": "list",
      "points": [{"/disturbances/100000000": 1, "/duration": 2}]})");
  const BatchSpec spec = ParseBatchSpec(document, issues);
  ASSERT_TRUE(issues.empty()) << issues.Message();
  CheckPointersInBase(spec, Document(), issues);
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues.issues()[0].pointer, "/points/0/~1disturbances~1100000000");

  ValidationIssues grid_issues;
  const BatchSpec grid = ParseBatchSpec(
      json::parse(R"({"base": {"preset": "x"}, "parameters": [{"pointer": "/controller/params/k1", "values": [1, 2]},
                     {"pointer": "/controller/gains/k", "values": [1]}]})"),
      grid_issues);
  ASSERT_TRUE(grid_issues.empty()) << grid_issues.Message();
  CheckPointersInBase(grid, Document(), grid_issues);
  ASSERT_EQ(grid_issues.size(), 1u);
  EXPECT_EQ(grid_issues.issues()[0].pointer, "/parameters/1/pointer");
}

TEST(ScenarioOverrides, BatchesBoundParametersAndValuesAndRefuseControlCharactersInNames) {
  json parameters = json::array();
  for (std::size_t i = 0; i <= kMaxBatchParameters; ++i)
    parameters.push_back({{"pointer", "/k" + std::to_string(i)}, {"values", {1}}});
  ValidationIssues issues;
  ParseBatchSpec({{"base", {{"preset", "x"}}}, {"parameters", parameters}}, issues);
  ASSERT_FALSE(issues.empty());
  EXPECT_EQ(issues.issues()[0].pointer, "/parameters");

  // 10 000 LHS samples of 20 parameters: 200 000 values, over the cap.
  json sampled = json::array();
  for (int i = 0; i < 20; ++i) sampled.push_back({{"pointer", "/k" + std::to_string(i)}, {"min", 0}, {"max", 1}});
  ValidationIssues lhs_issues;
  ParseBatchSpec({{"base", {{"preset", "x"}}}, {"mode", "lhs"}, {"samples", 10000}, {"parameters", sampled}}, lhs_issues);
  ASSERT_EQ(lhs_issues.size(), 1u) << lhs_issues.Message();
  EXPECT_EQ(lhs_issues.issues()[0].pointer, "/parameters");
  EXPECT_THAT(lhs_issues.issues()[0].rule, HasSubstr("at most 100000 values"));

  for (const std::string& name : std::vector<std::string>{"a\r\nSet-Cookie: x", "tab\there", std::string("nul\0x", 5), ""}) {
    ValidationIssues name_issues;
    ParseBatchSpec({{"name", name}, {"base", {{"preset", "x"}}}, {"seeds", {1}}}, name_issues);
    ASSERT_EQ(name_issues.size(), 1u) << name;
    EXPECT_EQ(name_issues.issues()[0].pointer, "/name");
  }
}

}  // namespace
}  // namespace wmrlab

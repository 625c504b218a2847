// Batch documents: parsing with every problem named by pointer, and the expansion of grids,
// random and Latin-hypercube samples, lists and Monte Carlo seeds.

#include <set>

#include <gtest/gtest.h>

#include "server/research/batch_plan.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

BatchSpec ParseOk(const json& document) {
  ValidationIssues issues;
  BatchSpec spec = ParseBatchSpec(document, issues);
  EXPECT_TRUE(issues.empty()) << issues.Message();
  return spec;
}

std::set<std::string> Pointers(const json& document) {
  ValidationIssues issues;
  ParseBatchSpec(document, issues);
  std::set<std::string> pointers;
  for (const auto& issue : issues.issues()) pointers.insert(issue.pointer);
  return pointers;
}

const json kBase = {{"preset", "kanayama-circle"}};

TEST(BatchPlanTest, GridIsTheCartesianProductWithTheLastParameterFastest) {
  const BatchSpec spec = ParseOk({{"base", kBase},
                                  {"mode", "grid"},
                                  {"parameters",
                                   {{{"pointer", "/controller/params/k1"}, {"values", {1, 2}}},
                                    {{"pointer", "/controller/params/k2"}, {"min", 1.0}, {"max", 4.0}, {"steps", 3}}}}});
  const auto members = ExpandBatch(spec);
  ASSERT_EQ(members.size(), 6u);
  EXPECT_EQ(members[0].values, json({{"/controller/params/k1", 1}, {"/controller/params/k2", 1.0}}));
  EXPECT_EQ(members[1].values["/controller/params/k2"], 2.5);
  EXPECT_EQ(members[2].values["/controller/params/k2"], 4.0);
  EXPECT_EQ(members[3].values["/controller/params/k1"], 2);
  EXPECT_FALSE(members[0].seed.has_value());
}

TEST(BatchPlanTest, LogScaleAndIntegerRounding) {
  const BatchSpec spec = ParseOk({{"base", kBase},
                                  {"parameters",
                                   {{{"pointer", "/a"}, {"min", 1.0}, {"max", 100.0}, {"steps", 3}, {"scale", "log"}},
                                    {{"pointer", "/b"}, {"min", 0.0}, {"max", 3.0}, {"steps", 2}, {"integer", true}}}}});
  const auto members = ExpandBatch(spec);
  ASSERT_EQ(members.size(), 6u);
  EXPECT_NEAR(members[2].values["/a"].get<double>(), 10.0, 1e-12);
  EXPECT_TRUE(members[1].values["/b"].is_number_integer());
  EXPECT_EQ(members[1].values["/b"], 3);
}

TEST(BatchPlanTest, RandomSamplesAreDeterministicAndInRange) {
  const json document = {{"base", kBase},
                         {"mode", "random"},
                         {"samples", 50},
                         {"seed", 7},
                         {"parameters", {{{"pointer", "/x"}, {"min", -1.0}, {"max", 2.0}}}}};
  const auto first = ExpandBatch(ParseOk(document));
  const auto second = ExpandBatch(ParseOk(document));
  ASSERT_EQ(first.size(), 50u);
  std::set<double> distinct;
  for (std::size_t i = 0; i < first.size(); ++i) {
    const double x = first[i].values["/x"];
    EXPECT_GE(x, -1.0);
    EXPECT_LE(x, 2.0);
    EXPECT_EQ(first[i].values, second[i].values);
    distinct.insert(x);
  }
  EXPECT_EQ(distinct.size(), 50u);
  json other = document;
  other["seed"] = 8;
  EXPECT_NE(ExpandBatch(ParseOk(other))[0].values, first[0].values);
}

TEST(BatchPlanTest, LatinHypercubePutsOnePointInEveryStratumOfEveryAxis) {
  const int n = 20;
  const auto members = ExpandBatch(ParseOk({{"base", kBase},
                                            {"mode", "lhs"},
                                            {"samples", n},
                                            {"parameters",
                                             {{{"pointer", "/x"}, {"min", 0.0}, {"max", 1.0}},
                                              {{"pointer", "/y"}, {"min", 10.0}, {"max", 30.0}}}}}));
  ASSERT_EQ(members.size(), static_cast<std::size_t>(n));
  std::set<int> x_strata, y_strata;
  for (const auto& member : members) {
    x_strata.insert(static_cast<int>(member.values["/x"].get<double>() * n));
    y_strata.insert(static_cast<int>((member.values["/y"].get<double>() - 10.0) / 20.0 * n));
  }
  EXPECT_EQ(x_strata.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(y_strata.size(), static_cast<std::size_t>(n));
}

TEST(BatchPlanTest, ListTimesSeedsIsMonteCarlo) {
  const auto members = ExpandBatch(ParseOk({{"base", kBase},
                                            {"mode", "list"},
                                            {"points", {{{"/controller/params/k1", 1}}, {{"/controller/params/k1", 2}}}},
                                            {"seeds", {{"first", 5}, {"count", 3}}}}));
  ASSERT_EQ(members.size(), 6u);
  EXPECT_EQ(*members[0].seed, 5u);
  EXPECT_EQ(*members[2].seed, 7u);
  EXPECT_EQ(members[3].values["/controller/params/k1"], 2);
  // Seeds alone: a Monte Carlo batch of the base.
  EXPECT_EQ(ExpandBatch(ParseOk({{"base", kBase}, {"seeds", {1, 2, 3, 4}}})).size(), 4u);
}

TEST(BatchPlanTest, EveryProblemIsNamedByItsPointer) {
  const auto pointers = Pointers({{"mode", "grid"},
                                  {"colour", "red"},
                                  {"parameters",
                                   {{{"pointer", "k1"}, {"values", {1}}},
                                    {{"pointer", "/k2"}, {"min", 3.0}, {"max", 1.0}},
                                    {{"pointer", "/k3"}, {"min", -1.0}, {"max", 1.0}, {"steps", 2}, {"scale", "log"}}}},
                                  {"seeds", {1, -2}}});
  for (const char* expected :
       {"/base", "/colour", "/parameters/0/pointer", "/parameters/1/max", "/parameters/1/steps", "/parameters/2/min",
        "/seeds/1"})
    EXPECT_TRUE(pointers.count(expected)) << expected;
  EXPECT_TRUE(Pointers({{"base", kBase}, {"mode", "random"}, {"parameters", {{{"pointer", "/x"}, {"values", {1}}}}}})
                  .count("/samples"));
  EXPECT_TRUE(Pointers({{"base", kBase}, {"mode", "sweep"}}).count("/mode"));
}

TEST(BatchPlanTest, RefusesTooManyMembersBeforeExpanding) {
  const auto pointers = Pointers({{"base", kBase},
                                  {"parameters",
                                   {{{"pointer", "/a"}, {"min", 0.0}, {"max", 1.0}, {"steps", 1000}},
                                    {{"pointer", "/b"}, {"min", 0.0}, {"max", 1.0}, {"steps", 1000}}}}});
  EXPECT_TRUE(pointers.count("/parameters"));
}

TEST(BatchPlanTest, MemberScenarioSetsExistingFieldsAndNamesTyposByMember) {
  const json base = {{"seed", 1}, {"controller", {{"params", {{"k1", 1.0}}}}}};
  BatchMember member;
  member.values = {{"/controller/params/k1", 3.0}};
  member.seed = 9;
  const json scenario = MemberScenario(base, member, 4);
  EXPECT_EQ(scenario["controller"]["params"]["k1"], 3.0);
  EXPECT_EQ(scenario["seed"], 9);
  member.values = {{"/controller/params/kk1", 3.0}};
  try {
    MemberScenario(base, member, 4);
    FAIL() << "a pointer to nowhere must be refused";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.issues().front().pointer, "/members/4/controller/params/kk1");
  }
}

}  // namespace
}  // namespace wmrlab

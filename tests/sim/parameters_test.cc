#include "sim/parameters.h"

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

const ParameterSchema kSchema{
    Tunable(Positive(Real("k1", 1.2, "1/s", "gain"))),
    AtLeast(Integer("horizon", 10, "steps"), 1),
    Choice("mode", "hard", {"hard", "soft"}, "terminal constraint"),
    RealArray("pose", {0, 0, 0}, 3, "m, m, rad", "start"),
    Boolean("flag", false, "a switch"),
};

std::vector<std::string> Messages(const ValidationIssues& issues) {
  std::vector<std::string> out;
  for (const auto& issue : issues.issues()) out.push_back(issue.Message());
  return out;
}

TEST(ParameterSchema, FillsDefaults) {
  ValidationIssues issues;
  const nlohmann::json resolved = kSchema.Resolve(nullptr, "/p", issues);
  EXPECT_TRUE(issues.empty());
  EXPECT_EQ(resolved["k1"], 1.2);
  EXPECT_EQ(resolved["horizon"], 10);
  EXPECT_EQ(resolved["mode"], "hard");
}

TEST(ParameterSchema, ListsEveryProblemWithPointerRuleAndValue) {
  ValidationIssues issues;
  kSchema.Resolve({{"k1", -2},
                   {"horizon", 0.01},
                   {"mode", "firm"},
                   {"pose", {1, 2}},
                   {"flag", "yes"},
                   {"extra", 1}},
                  "/controller/params", issues);
  const auto messages = Messages(issues);
  const std::vector<std::string> expected = {
      "/controller/params/extra: is not a known parameter (known: k1, horizon, mode, pose, flag)",
      "/controller/params/flag: must be true or false, got \"yes\"",
      "/controller/params/horizon: must be an integer, got 0.01",
      "/controller/params/k1: must be > 0, got -2",
      "/controller/params/mode: must be one of: hard, soft, got \"firm\"",
      "/controller/params/pose: must have exactly 3 elements, got [1,2]",
  };
  EXPECT_EQ(messages, expected);
}

TEST(ParameterSchema, ChecksTypesBeforeConverting) {
  ValidationIssues issues;
  kSchema.Resolve({{"k1", "3"}, {"horizon", -5}, {"pose", {0, "a", 0}}}, "/p", issues);
  const auto messages = Messages(issues);
  ASSERT_EQ(messages.size(), 3u);
  EXPECT_EQ(messages[0], "/p/horizon: must be >= 1, got -5");
  EXPECT_EQ(messages[1], "/p/k1: must be a finite number, got \"3\"");
  EXPECT_EQ(messages[2], "/p/pose/1: must be a finite number, got \"a\"");
}

TEST(ParameterSchema, LiveChangesOnlyTouchTunableParameters) {
  ValidationIssues issues;
  const nlohmann::json current = kSchema.Resolve(nullptr, "/p", issues);
  const nlohmann::json updated = kSchema.ApplyChanges(current, {{"k1", 2.5}}, "/params", issues);
  EXPECT_TRUE(issues.empty());
  EXPECT_EQ(updated["k1"], 2.5);
  kSchema.ApplyChanges(current, {{"horizon", 5}}, "/params", issues);
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues.issues()[0].Message(), "/params/horizon: cannot be changed while the run goes (not tunable), got 5");
}

TEST(Validation, RendersInvalidUtf8AndLongValuesSafely) {
  const nlohmann::json bad = std::string("\xff\xfe bad");
  EXPECT_NO_THROW(RenderValue(bad));
  const std::string long_text(500, 'a');
  EXPECT_LE(RenderValue(long_text).size(), 90u);
  EXPECT_EQ(PointerToken("a/b~c"), "a~1b~0c");
}

}  // namespace
}  // namespace wmrlab

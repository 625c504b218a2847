// ChannelMetaJson (sim/channel_meanings.h): what GET /api/runs/{id} says of a run's channels: the
// unit of each, and for the solver's enumerated channels the meaning of each code and which
// codes are a problem, with the codes of the solver the scenario's controller uses.

#include <gtest/gtest.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include "sim/channel_meanings.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

TEST(ChannelMeanings, NloptCodesWithMeaningsAndFlags) {
  const json meta = ChannelMetaJson({"t", "x_e", "solver_status", "solver_failed"}, {"s", "m", "1", "1"},
                                    json{{"controller", {{"type", "rmpc"}, {"params", {{"solver", "nlopt"}}}}}});
  EXPECT_EQ(meta["t"], json({{"unit", "s"}}));
  EXPECT_EQ(meta["x_e"]["unit"], "m");
  EXPECT_EQ(meta["solver_status"]["unit"], "1");
  EXPECT_EQ(meta["solver_status"]["values"]["5"], "hit max evaluations");
  EXPECT_EQ(meta["solver_status"]["values"]["1"], "success");
  const auto& flagged = meta["solver_status"]["flagged"];
  EXPECT_NE(std::find(flagged.begin(), flagged.end(), "5"), flagged.end());
  EXPECT_NE(std::find(flagged.begin(), flagged.end(), "-1"), flagged.end());
  EXPECT_EQ(std::find(flagged.begin(), flagged.end(), "1"), flagged.end());  // success is no problem
  EXPECT_EQ(meta["solver_failed"]["values"]["1"], "failed");
}

TEST(ChannelMeanings, GaussNewtonCodesFoundInANestedControllerAndPerRobotChannels) {
  const json scenario = {{"controller",
                          {{"type", "cascade"},
                           {"params", {{"outer", {{"type", "rmpc"}, {"params", {{"solver", "gauss-newton-rti"}}}}}}}}}};
  const json meta = ChannelMetaJson({"solver_status_r2"}, {"1"}, scenario);
  EXPECT_EQ(meta["solver_status_r2"]["values"]["-1"], "QP infeasible");
  EXPECT_FALSE(meta["solver_status_r2"]["values"].contains("5"));
}

TEST(ChannelMeanings, MissingUnitsAndNoScenario) {
  const json meta = ChannelMetaJson({"a", "solver_status_rx"}, {}, json());
  EXPECT_EQ(meta["a"]["unit"], "");
  EXPECT_FALSE(meta["solver_status_rx"].contains("values"));  // not a robot suffix
  EXPECT_TRUE(SolverChannel("x_e", "nlopt").spec.name.empty());
}

}  // namespace
}  // namespace wmrlab

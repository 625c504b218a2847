// TuningAcks (server/api/tuning_acks.h): a viewer's accepted set_params is resolved by the
// params_changed event frame carrying the same params (with its time), in the order sent;
// sample frames resolve nothing; the final status frame resolves the rest with no time.

#include "server/api/tuning_acks.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::string EventFrame(double t, const json& params) {
  return json{{"type", "event"}, {"t", t}, {"kind", "params_changed"}, {"data", {{"params", params}, {"parameters", {}}}}}.dump();
}

TEST(TuningAcks, AnEventWithTheSameParamsResolvesTheFirstWaitingChangeWithItsTime) {
  TuningAcks acks;
  acks.Expect("a", json{{"k1", 2.0}});
  acks.Expect("b", json{{"k1", 2.0}});
  acks.Expect("c", json{{"k2", 1.0}});
  EXPECT_TRUE(acks.Seen(R"({"type":"sample","t":0.5,"values":[1,2]})").empty());
  EXPECT_TRUE(acks.Seen(EventFrame(0.6, {{"k3", 1.0}})).empty());  // a change of someone else (PATCH)
  auto resolved = acks.Seen(EventFrame(0.7, {{"k1", 2.0}}));
  ASSERT_EQ(resolved.size(), 1u);
  EXPECT_EQ(resolved[0].request_id, "a");
  EXPECT_EQ(resolved[0].t, 0.7);
  resolved = acks.Seen(EventFrame(0.8, {{"k2", 1.0}}));
  ASSERT_EQ(resolved.size(), 1u);
  EXPECT_EQ(resolved[0].request_id, "c");
  EXPECT_EQ(acks.waiting(), 1u);
  resolved = acks.Seen(R"({"end_time":1.0,"message":"","metrics":{},"status":"finished","type":"status"})");
  ASSERT_EQ(resolved.size(), 1u);
  EXPECT_EQ(resolved[0].request_id, "b");
  EXPECT_TRUE(std::isnan(resolved[0].t));
  EXPECT_EQ(acks.waiting(), 0u);
}

TEST(TuningAcks, ARefusedChangeIsForgotten) {
  TuningAcks acks;
  acks.Expect(1, json{{"k1", -1.0}});
  acks.Forget(1, json{{"k1", -1.0}});
  EXPECT_EQ(acks.waiting(), 0u);
  EXPECT_TRUE(acks.Seen(EventFrame(0.1, {{"k1", -1.0}})).empty());
}

}  // namespace
}  // namespace wmrlab

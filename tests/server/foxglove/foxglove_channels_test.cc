#include "server/foxglove/foxglove_channels.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace wmrlab {
namespace {

using nlohmann::json;

json CircleScenario(const std::string& plant_type, json plant_params = json::object()) {
  return {{"plant", {{"type", plant_type}, {"params", std::move(plant_params)}}},
          {"reference", {{"type", "circle"}, {"params", {{"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5}, {"phase", 0.0}}}}},
          {"controller", {{"type", "kanayama"}, {"params", json::object()}}},
          {"duration", 10.0}};
}

std::vector<std::string> Topics(const FoxgloveChannelSet& set) {
  std::vector<std::string> topics;
  for (const auto& channel : set.channels()) topics.push_back(channel.topic);
  return topics;
}

const FoxgloveMessage& Find(const std::vector<FoxgloveMessage>& messages, std::size_t channel) {
  for (const auto& message : messages)
    if (message.channel == channel) return message;
  throw std::runtime_error("no message on channel " + std::to_string(channel));
}

TEST(FoxgloveChannels, OneRobotHasTheFiveTopicsWithJsonSchemas) {
  FoxgloveChannelSet set(CircleScenario("unicycle"), {"t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref"},
                         {"s", "m", "m", "rad", "m", "m", "rad"});
  EXPECT_EQ(Topics(set), (std::vector<std::string>{"/robots/tf", "/robots/0/pose", "/scene", "/scene/static", "/state"}));
  for (const auto& channel : set.channels()) {
    EXPECT_EQ(channel.encoding, "json");
    EXPECT_EQ(channel.schema_encoding, "jsonschema");
    const json schema = json::parse(channel.schema);
    EXPECT_EQ(schema.at("type"), "object") << channel.topic;
    EXPECT_EQ(schema.at("title"), channel.schema_name) << channel.topic;
  }
  EXPECT_EQ(set.channels()[0].schema_name, "foxglove.FrameTransforms");
  EXPECT_EQ(set.channels()[1].schema_name, "foxglove.PoseInFrame");
  EXPECT_EQ(set.channels()[2].schema_name, "foxglove.SceneUpdate");
  const json state = json::parse(set.channels()[set.state_channel()].schema);
  EXPECT_EQ(state.at("properties").at("theta").at("description"), "theta [rad]");
  EXPECT_EQ(state.at("required").size(), 7u);
  EXPECT_FALSE(set.PerSample(set.static_channel()));
  EXPECT_TRUE(set.PerSample(set.state_channel()));
  EXPECT_EQ(set.FindTopic("/state"), set.state_channel());
  EXPECT_FALSE(set.FindTopic("/nope"));
}

TEST(FoxgloveChannels, ALayoutWithoutTimeIsRefused) {
  EXPECT_THROW(FoxgloveChannelSet(CircleScenario("unicycle"), {"x", "y"}, {}), std::invalid_argument);
}

TEST(FoxgloveChannels, ASampleGivesOneMessagePerChannelAtItsSimulatedTime) {
  auto set = std::make_shared<FoxgloveChannelSet>(CircleScenario("unicycle"),
                                                  std::vector<std::string>{"t", "x", "y", "theta", "solver_cost"},
                                                  std::vector<std::string>{"s", "m", "m", "rad", ""});
  FoxgloveSampleEncoder encoder(set);
  std::vector<FoxgloveMessage> messages;
  const double t = 1.25, x = 0.1 + 0.2, y = -1.0 / 3.0, theta = std::acos(-1.0) / 2;
  const std::vector<double> values = {t, x, y, theta, std::numeric_limits<double>::quiet_NaN()};
  encoder.SampleMessages(values, {}, messages);
  ASSERT_EQ(messages.size(), 4u);  // tf, pose, scene, state
  for (const auto& message : messages) EXPECT_EQ(message.log_time_ns, 1250000000u);

  const json state = json::parse(Find(messages, set->state_channel()).payload);
  EXPECT_EQ(state.at("x").get<double>(), x);  // bit for bit: shortest round-trip text
  EXPECT_EQ(state.at("y").get<double>(), y);
  EXPECT_TRUE(state.at("solver_cost").is_null());
  EXPECT_EQ(state.begin().key(), "solver_cost");  // (nlohmann sorts keys; the text keeps the layout order)
  EXPECT_EQ(Find(messages, set->state_channel()).payload.rfind("{\"t\":1.25,", 0), 0u);

  const json tf = json::parse(Find(messages, set->tf_channel()).payload);
  ASSERT_EQ(tf.at("transforms").size(), 1u);
  const json& transform = tf.at("transforms")[0];
  EXPECT_EQ(transform.at("parent_frame_id"), "world");
  EXPECT_EQ(transform.at("child_frame_id"), "robot_0");
  EXPECT_EQ(transform.at("timestamp"), (json{{"sec", 1}, {"nsec", 250000000}}));
  EXPECT_EQ(transform.at("translation").at("x").get<double>(), x);
  EXPECT_NEAR(transform.at("rotation").at("z").get<double>(), std::sin(theta / 2), 1e-15);
  EXPECT_NEAR(transform.at("rotation").at("w").get<double>(), std::cos(theta / 2), 1e-15);

  const json pose = json::parse(Find(messages, set->pose_channel(0)).payload);
  EXPECT_EQ(pose.at("frame_id"), "world");
  EXPECT_EQ(pose.at("pose").at("position").at("y").get<double>(), y);
}

TEST(FoxgloveChannels, TrailSegmentsAreSentOnceEachPeriodAndJoin) {
  auto set = std::make_shared<FoxgloveChannelSet>(CircleScenario("unicycle"), std::vector<std::string>{"t", "x", "y", "theta"},
                                                  std::vector<std::string>{});
  FoxgloveSampleEncoder encoder(set);
  std::vector<std::string> ids;
  std::vector<json> segments;
  std::size_t scenes = 0, with_trail = 0;
  // 0.35 s at dt = 0.01: segments close at t = 0.10, 0.20, 0.30 (kTrailPeriodNs = 0.1 s).
  for (std::size_t i = 0; i <= 35; ++i) {
    std::vector<FoxgloveMessage> messages;
    const double t = 0.01 * static_cast<double>(i);
    encoder.SampleMessages(std::vector<double>{t, t, 2 * t, 0.0}, {}, messages);
    const json scene = json::parse(Find(messages, set->scene_channel()).payload);
    ++scenes;
    bool trail = false;
    for (const auto& entity : scene.at("entities")) {
      const std::string id = entity.at("id");
      if (id.rfind("trail/robot_0/", 0) != 0) continue;
      trail = true;
      ids.push_back(id);
      segments.push_back(entity.at("lines")[0].at("points"));
      EXPECT_EQ(entity.at("lifetime"), (json{{"sec", 0}, {"nsec", 0}}));
    }
    with_trail += trail ? 1 : 0;
    // Every sample still has its /scene message; this layout has no markers, so between two
    // segments it is empty.
    if (!trail) {
      EXPECT_TRUE(scene.at("entities").empty()) << "t = " << t;
    }
  }
  EXPECT_EQ(scenes, 36u);
  EXPECT_EQ(ids, (std::vector<std::string>{"trail/robot_0/0", "trail/robot_0/1", "trail/robot_0/2"}));
  EXPECT_EQ(with_trail, 3u);
  ASSERT_EQ(segments.size(), 3u);
  EXPECT_EQ(segments[0].size(), 11u);  // t = 0.00 .. 0.10
  EXPECT_EQ(segments[1].size(), 11u);  // t = 0.10 .. 0.20: starts where the first ended
  EXPECT_DOUBLE_EQ(segments[1][0].at("x").get<double>(), segments[0].back().at("x").get<double>());
  EXPECT_DOUBLE_EQ(segments[1][0].at("x").get<double>(), 0.1);
  // Each point once, but for the joins.
  EXPECT_DOUBLE_EQ(segments[2].back().at("x").get<double>(), 0.3);
}

TEST(FoxgloveChannels, ALongSegmentIsCutAtItsPointCap) {
  auto set = std::make_shared<FoxgloveChannelSet>(CircleScenario("unicycle"), std::vector<std::string>{"t", "x", "y", "theta"},
                                                  std::vector<std::string>{});
  FoxgloveSampleEncoder encoder(set);
  std::size_t largest = 0, segments = 0;
  // dt = 1e-5 s: a period would hold 10 000 points.
  for (std::size_t i = 0; i < 3 * kTrailSegmentPoints; ++i) {
    std::vector<FoxgloveMessage> messages;
    const double t = 1e-5 * static_cast<double>(i);
    encoder.SampleMessages(std::vector<double>{t, t, t, 0.0}, {}, messages);
    const json scene = json::parse(Find(messages, set->scene_channel()).payload);
    for (const auto& entity : scene.at("entities"))
      if (std::string(entity.at("id")).rfind("trail/", 0) == 0) {
        ++segments;
        largest = std::max(largest, entity.at("lines")[0].at("points").size());
      }
  }
  EXPECT_EQ(largest, kTrailSegmentPoints);
  EXPECT_GE(segments, 2u);
}

TEST(FoxgloveChannels, StaticSceneHasTheReferencePathAndFrameLockedBodies) {
  auto set = std::make_shared<FoxgloveChannelSet>(CircleScenario("unicycle"), std::vector<std::string>{"t", "x", "y", "theta"},
                                                  std::vector<std::string>{});
  FoxgloveSampleEncoder encoder(set);
  const FoxgloveMessage message = encoder.StaticMessage(0);
  EXPECT_EQ(message.channel, set->static_channel());
  const json update = json::parse(message.payload);
  ASSERT_EQ(update.at("entities").size(), 2u);
  const json& path = update.at("entities")[0];
  EXPECT_EQ(path.at("id"), "reference/path");
  const json& points = path.at("lines")[0].at("points");
  EXPECT_EQ(points.size(), kReferencePathPoints);
  for (const auto& p : points) EXPECT_NEAR(std::hypot(p.at("x").get<double>(), p.at("y").get<double>()), 1.0, 2e-6);  // rounded to 1 µm
  const json& body = update.at("entities")[1];
  EXPECT_EQ(body.at("frame_id"), "robot_0");
  EXPECT_TRUE(body.at("frame_locked").get<bool>());
}

TEST(FoxgloveChannels, AGroupHasARobotPerFollowerAndItsFormationLinks) {
  json robot = {{"plant", {{"type", "unicycle"}, {"params", json::object()}}}};
  json follower = robot;
  follower["leader"] = 0;
  follower["distance"] = 0.5;
  follower["bearing"] = 3 * std::acos(-1.0) / 2;
  auto set = std::make_shared<FoxgloveChannelSet>(
      CircleScenario("group", {{"robots", {robot, follower}}}),
      std::vector<std::string>{"t", "x", "y", "theta", "r1_x", "r1_y", "r1_theta", "formation_error_r1"}, std::vector<std::string>{});
  EXPECT_EQ(set->robot_count(), 2u);
  EXPECT_EQ(Topics(*set), (std::vector<std::string>{"/robots/tf", "/robots/0/pose", "/robots/1/pose", "/scene", "/scene/static", "/state"}));
  FoxgloveSampleEncoder encoder(set);
  std::vector<FoxgloveMessage> messages;
  encoder.SampleMessages(std::vector<double>{0.5, 0.0, 0.0, 0.0, 0.1, -0.6, 0.0, 0.1}, {}, messages);
  EXPECT_EQ(json::parse(Find(messages, set->tf_channel()).payload).at("transforms").size(), 2u);
  const json scene = json::parse(Find(messages, set->scene_channel()).payload);
  const json* formation = nullptr;
  for (const auto& entity : scene.at("entities"))
    if (entity.at("id") == "formation") formation = &entity;
  ASSERT_NE(formation, nullptr);
  EXPECT_EQ(formation->at("lines")[0].at("type"), 2);  // a line list: leader -> follower
  const json& slot = formation->at("arrows")[0].at("pose").at("position");
  EXPECT_NEAR(slot.at("x").get<double>(), 0.0, 1e-12);  // 0.5 m to the leader's right
  EXPECT_NEAR(slot.at("y").get<double>(), -0.5, 1e-12);
}

TEST(FoxgloveChannels, AWmmDrawsItsWallAndTheEndEffectorIn3d) {
  auto set = std::make_shared<FoxgloveChannelSet>(
      CircleScenario("wmm", {{"wall_x", 2.5}}),
      std::vector<std::string>{"t", "x", "y", "theta", "ee_x", "ee_y", "ee_z", "ee_x_ref", "ee_y_ref", "ee_z_ref"}, std::vector<std::string>{});
  FoxgloveSampleEncoder encoder(set);
  const json update = json::parse(encoder.StaticMessage(0).payload);
  bool wall = false;
  for (const auto& entity : update.at("entities"))
    if (entity.at("id") == "wall") wall = std::abs(entity.at("cubes")[0].at("pose").at("position").at("x").get<double>() - 2.51) < 1e-12;
  EXPECT_TRUE(wall);
  std::vector<FoxgloveMessage> messages;
  for (int i = 0; i < 2; ++i)
    encoder.SampleMessages(std::vector<double>{0.1 * i, 0, 0, 0, 1.0, 0.5, 0.3 + 0.1 * i, 1, 0.5, 0.3}, {}, messages);
  json scene;
  for (const auto& message : messages)
    if (message.channel == set->scene_channel()) scene = json::parse(message.payload);  // the last sample's
  bool effector = false;
  for (const auto& entity : scene.at("entities"))
    if (entity.at("id") == "end_effector") effector = entity.at("spheres")[0].at("pose").at("position").at("z").get<double>() == 0.4;
  EXPECT_TRUE(effector);
}

TEST(FoxgloveChannels, TheHorizonIsDrawnWhileGivenThenDeleted) {
  auto set = std::make_shared<FoxgloveChannelSet>(CircleScenario("unicycle"), std::vector<std::string>{"t", "x", "y", "theta"},
                                                  std::vector<std::string>{});
  FoxgloveSampleEncoder encoder(set);
  const std::vector<Eigen::Vector3d> horizon = {{0, 0, 0}, {0.1, 0, 0}, {0.2, 0.05, 0.1}};
  auto scene_of = [&](std::span<const Eigen::Vector3d> predicted) {
    std::vector<FoxgloveMessage> messages;
    encoder.SampleMessages(std::vector<double>{0, 0, 0, 0}, predicted, messages);
    return json::parse(Find(messages, set->scene_channel()).payload);
  };
  const json with = scene_of(horizon);
  bool drawn = false;
  for (const auto& entity : with.at("entities"))
    if (entity.at("id") == "horizon") drawn = entity.at("lines")[0].at("points").size() == 3;
  EXPECT_TRUE(drawn);
  const json without = scene_of({});
  ASSERT_EQ(without.at("deletions").size(), 1u);
  EXPECT_EQ(without.at("deletions")[0].at("id"), "horizon");
  EXPECT_TRUE(scene_of({}).at("deletions").empty());
}

}  // namespace
}  // namespace wmrlab

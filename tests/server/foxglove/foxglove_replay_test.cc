#include "server/foxglove/foxglove_replay.h"

#include <chrono>
#include <cstring>
#include <deque>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/foxglove/foxglove_protocol.h"
#include "tests/server/foxglove/stored_circle_run.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

// A connection without sockets: text and binary frames recorded, posted tasks run by Pump()
// (delays ignored: the replay paces itself by the steady clock), no pool (jobs at once).
struct FakeConnection {
  std::vector<json> texts;
  std::vector<std::string> binaries;
  std::deque<std::function<void()>> tasks;
  std::size_t backlog = 0;
  bool closed = false;

  FoxgloveReplayOutput Output() {
    FoxgloveReplayOutput output;
    output.send_text = [this](std::string text) { texts.push_back(json::parse(text)); };
    output.send_binary = [this](std::string bytes) { binaries.push_back(std::move(bytes)); };
    output.post = [this](std::function<void()> task) { tasks.push_back(std::move(task)); };
    output.post_after = [this](std::chrono::milliseconds, std::function<void()> task) { tasks.push_back(std::move(task)); };
    output.offload = [](std::function<void()> job, bool) {
      job();
      return true;
    };
    output.backlog = [this] { return backlog; };
    output.close = [this] { closed = true; };
    output.session_id = "test";
    return output;
  }
  // Runs posted tasks until `done` or `seconds` pass.
  bool Pump(const std::function<bool()>& done, double seconds = 20) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      if (tasks.empty()) return done();
      auto task = std::move(tasks.front());
      tasks.pop_front();
      task();
    }
    return done();
  }
  bool Ended() const {
    for (const json& text : texts)
      if (text.value("op", "") == "status" && text.value("message", "").find("ended") != std::string::npos) return true;
    return false;
  }
  const json* Find(const std::string& op) const {
    for (const json& text : texts)
      if (text.value("op", "") == op) return &text;
    return nullptr;
  }
};

std::uint64_t U64(const std::string& bytes, std::size_t at) {
  std::uint64_t value = 0;
  for (int i = 7; i >= 0; --i) value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}
std::uint32_t U32(const std::string& bytes, std::size_t at) {
  std::uint32_t value = 0;
  for (int i = 3; i >= 0; --i) value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}

TEST(FoxgloveReplay, EveryStoredSampleOnceInOrderAcrossStoreChunksWithTimeFirst) {
  testing::ScratchDirectory scratch("wmrlab_foxglove_replay_test");
  Store store((scratch / "store.db").string());
  const std::size_t samples = 2 * kSamplesPerChunk + 345;  // three store chunks, many replay pages
  const std::int64_t id = StoreCircleRun(store, samples);
  FakeConnection connection;
  auto replay = std::make_shared<FoxgloveReplay>(FoxgloveReplayOptions{&store, id, kMaxReplaySpeed, "test"}, connection.Output());
  replay->Open();
  ASSERT_TRUE(connection.Pump([&] { return connection.Find("advertise") != nullptr; }));
  const json& info = connection.texts.front();
  EXPECT_EQ(info.at("op"), "serverInfo");
  EXPECT_EQ(info.at("capabilities"), json::array({"time"}));
  std::uint32_t state = 0, statics = 0;
  for (const json& channel : connection.Find("advertise")->at("channels")) {
    if (channel.at("topic") == "/run/" + std::to_string(id) + "/state") state = channel.at("id");
    if (channel.at("topic") == "/run/" + std::to_string(id) + "/scene/static") statics = channel.at("id");
  }
  ASSERT_NE(state, 0u);
  ASSERT_NE(statics, 0u);
  // Parameters are refused; nothing plays before a subscription.
  replay->OnText(R"({"op":"getParameters","parameterNames":[],"id":"x"})");
  EXPECT_EQ(connection.texts.back().at("level"), 2);
  EXPECT_TRUE(connection.binaries.empty());

  replay->OnText(json{{"op", "subscribe"}, {"subscriptions", {{{"id", 7}, {"channelId", state}}, {{"id", 8}, {"channelId", statics}}}}}.dump());
  ASSERT_TRUE(connection.Pump([&] { return connection.Ended(); }, 30));
  std::vector<std::uint64_t> state_times;
  std::size_t static_messages = 0, time_frames = 0;
  std::uint64_t clock = 0;
  for (const std::string& frame : connection.binaries) {
    if (frame[0] == kFoxgloveTimeOpcode) {
      ASSERT_EQ(frame.size(), 9u);
      EXPECT_GE(U64(frame, 1), clock);
      clock = U64(frame, 1);
      ++time_frames;
      continue;
    }
    ASSERT_EQ(frame[0], kFoxgloveMessageDataOpcode);
    const std::uint64_t ns = U64(frame, 5);
    EXPECT_LE(ns, clock) << "a message before its Time";
    if (U32(frame, 1) == 8) ++static_messages;
    if (U32(frame, 1) == 7) {
      const json payload = json::parse(frame.substr(13));
      EXPECT_EQ(payload.at("t").get<double>(), static_cast<double>(state_times.size()) * 0.01);
      state_times.push_back(ns);
    }
  }
  EXPECT_EQ(state_times.size(), samples);
  for (std::size_t i = 1; i < state_times.size(); ++i) ASSERT_GT(state_times[i], state_times[i - 1]) << i;
  EXPECT_EQ(static_messages, 1u);
  EXPECT_GE(time_frames, 2u);
  EXPECT_EQ(replay->samples_sent(), samples);
  EXPECT_FALSE(connection.closed);  // stays open after the end

  // At server stop: the channels are unadvertised.
  replay->ServerStopping();
  EXPECT_EQ(connection.texts.back().at("op"), "unadvertise");
}

TEST(FoxgloveReplay, AFullQueueHoldsTheReplayBackInsteadOfDropping) {
  testing::ScratchDirectory scratch("wmrlab_foxglove_replay_test");
  Store store((scratch / "store.db").string());
  const std::int64_t id = StoreCircleRun(store, 500);
  FakeConnection connection;
  auto replay = std::make_shared<FoxgloveReplay>(FoxgloveReplayOptions{&store, id, kMaxReplaySpeed, "test"}, connection.Output());
  replay->Open();
  ASSERT_TRUE(connection.Pump([&] { return connection.Find("advertise") != nullptr; }));
  connection.backlog = kReplayBacklogFrames;  // the client reads nothing
  replay->OnText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})");
  connection.Pump([] { return false; }, 0.3);  // 0.3 s at speed 100: 30 s simulated would be due
  EXPECT_TRUE(connection.binaries.empty());
  connection.backlog = 0;  // it reads again: the replay resumes where it was held, nothing lost
  ASSERT_TRUE(connection.Pump([&] { return connection.Ended(); }, 30));
  std::size_t messages = 0;
  for (const std::string& frame : connection.binaries) messages += frame[0] == kFoxgloveMessageDataOpcode ? 1 : 0;
  EXPECT_EQ(messages, 500u);
}

TEST(FoxgloveReplay, ARunGoneBeforeItIsReadIsReportedAndClosed) {
  testing::ScratchDirectory scratch("wmrlab_foxglove_replay_test");
  Store store((scratch / "store.db").string());
  FakeConnection connection;
  auto replay = std::make_shared<FoxgloveReplay>(FoxgloveReplayOptions{&store, 424242, 1.0, "test"}, connection.Output());
  replay->Open();
  ASSERT_TRUE(connection.Pump([&] { return connection.closed; }));
  EXPECT_EQ(connection.texts.back().at("level"), 2);
  EXPECT_NE(connection.texts.back().at("message").get<std::string>().find("424242"), std::string::npos);
}

}  // namespace
}  // namespace wmrlab

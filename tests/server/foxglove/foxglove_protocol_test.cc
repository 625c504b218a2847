// The Foxglove WebSocket protocol layer: frame encoding, client message parsing and its
// refusals (server/foxglove/foxglove_protocol.h), and one FoxgloveSession driven without
// sockets against a real run manager, with a stand-in channel set (the real one is
// server/foxglove/foxglove_channels.h, tested in foxglove_channels_test.cc; tests/interop/foxglove_live.test.mjs tries the whole
// endpoint with Foxglove's own client).

#include <gtest/gtest.h>

#include <chrono>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/foxglove/foxglove_protocol.h"
#include "server/foxglove/foxglove_scene.h"
#include "server/foxglove/foxglove_server.h"
#include "server/foxglove/foxglove_session.h"
#include "server/scenarios/presets.h"
#include "tests/server/server_fixture.h"
#include "wmrlab_source_dir.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::uint64_t ReadLittleEndian(const std::string& bytes, std::size_t offset, int size) {
  std::uint64_t value = 0;
  for (int i = size - 1; i >= 0; --i)
    value = (value << 8) | static_cast<unsigned char>(bytes[offset + static_cast<std::size_t>(i)]);
  return value;
}

TEST(FoxgloveProtocol, MessageDataFrameIsOpcodeSubscriptionTimestampPayloadLittleEndian) {
  const std::string frame = MessageDataFrame(0x01020304u, 0x1122334455667788ull, "{\"a\":1}");
  ASSERT_EQ(frame.size(), 1u + 4u + 8u + 7u);
  EXPECT_EQ(static_cast<unsigned char>(frame[0]), 0x01);
  EXPECT_EQ(static_cast<unsigned char>(frame[1]), 0x04);  // least significant byte first
  EXPECT_EQ(ReadLittleEndian(frame, 1, 4), 0x01020304u);
  EXPECT_EQ(ReadLittleEndian(frame, 5, 8), 0x1122334455667788ull);
  EXPECT_EQ(frame.substr(13), "{\"a\":1}");
}

TEST(FoxgloveProtocol, TimeFrameIsOpcodeTwoAndNanoseconds) {
  const std::string frame = TimeFrame(1'500'000'000ull);
  ASSERT_EQ(frame.size(), 9u);
  EXPECT_EQ(static_cast<unsigned char>(frame[0]), 0x02);
  EXPECT_EQ(ReadLittleEndian(frame, 1, 8), 1'500'000'000ull);
}

TEST(FoxgloveProtocol, ServerMessagesHaveTheSpecsFields) {
  const json info = json::parse(ServerInfoMessage({"parameters"}, {{"version", "1"}}, "s"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "wmrlab");
  EXPECT_EQ(info["capabilities"], json::array({"parameters"}));
  EXPECT_EQ(info["supportedEncodings"], json::array({"json"}));
  EXPECT_EQ(info["metadata"]["version"], "1");
  const json status = json::parse(StatusMessage(FoxgloveStatusLevel::kError, "bad"));
  EXPECT_EQ(status, (json{{"op", "status"}, {"level", 2}, {"message", "bad"}}));
  const json advertise = json::parse(AdvertiseMessage({{7, "/run/1/state", "json", "wmrlab.State", "{}", "jsonschema"}}));
  EXPECT_EQ(advertise["op"], "advertise");
  EXPECT_EQ(advertise["channels"][0]["id"], 7);
  EXPECT_EQ(advertise["channels"][0]["topic"], "/run/1/state");
  EXPECT_EQ(advertise["channels"][0]["schemaEncoding"], "jsonschema");
  EXPECT_EQ(json::parse(UnadvertiseMessage({7, 8})), (json{{"op", "unadvertise"}, {"channelIds", {7, 8}}}));
  const json values = json::parse(ParameterValuesMessage({{"/run/1/k1", 2.0}}, std::string("q")));
  EXPECT_EQ(values["op"], "parameterValues");
  EXPECT_EQ(values["id"], "q");
  EXPECT_EQ(values["parameters"][0], (json{{"name", "/run/1/k1"}, {"value", 2.0}}));
  EXPECT_FALSE(json::parse(ParameterValuesMessage(json::object(), std::nullopt)).contains("id"));
}

TEST(FoxgloveProtocol, ParsesWhatFoxgloveClientSends) {
  auto subscribe = std::get<FoxgloveSubscribe>(
      ParseFoxgloveClientMessage(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":1,"channelId":4}]})"));
  ASSERT_EQ(subscribe.subscriptions.size(), 2u);
  EXPECT_EQ(subscribe.subscriptions[1].id, 1u);
  EXPECT_EQ(subscribe.subscriptions[1].channel_id, 4u);
  auto unsubscribe =
      std::get<FoxgloveUnsubscribe>(ParseFoxgloveClientMessage(R"({"op":"unsubscribe","subscriptionIds":[4294967295]})"));
  EXPECT_EQ(unsubscribe.subscription_ids, std::vector<std::uint32_t>{4294967295u});
  auto get = std::get<FoxgloveGetParameters>(ParseFoxgloveClientMessage(R"({"op":"getParameters","parameterNames":[],"id":"r1"})"));
  EXPECT_TRUE(get.names.empty());
  EXPECT_EQ(get.request_id, "r1");
  auto set = std::get<FoxgloveSetParameters>(
      ParseFoxgloveClientMessage(R"({"op":"setParameters","parameters":[{"name":"/run/2/k1","value":1.5},{"name":"/run/2/q"}]})"));
  ASSERT_EQ(set.parameters.size(), 2u);
  EXPECT_EQ(set.parameters[0].value, 1.5);
  EXPECT_TRUE(set.parameters[1].value.is_null());  // the spec's "unset"
  EXPECT_FALSE(set.request_id);
  auto updates = std::get<FoxgloveParameterUpdates>(
      ParseFoxgloveClientMessage(R"({"op":"unsubscribeParameterUpdates","parameterNames":["/run/2/k1"]})"));
  EXPECT_FALSE(updates.subscribe);
}

// The refusal's message, or "" when the text parsed.
std::string Refusal(const std::string& text) {
  try {
    ParseFoxgloveClientMessage(text);
  } catch (const FoxgloveProtocolError& error) {
    return error.what();
  }
  return "";
}

TEST(FoxgloveProtocol, RefusesBadClientMessagesNamingFieldValueAndRule) {
  EXPECT_NE(Refusal("{not json").find("not JSON"), std::string::npos);
  EXPECT_NE(Refusal("[1]").find("must be a JSON object"), std::string::npos);
  EXPECT_NE(Refusal(R"({"subscriptions":[]})").find("\"op\""), std::string::npos);
  const std::string unknown = Refusal(R"({"op":"advertise","channels":[]})");
  EXPECT_NE(unknown.find("unknown op \"advertise\""), std::string::npos) << unknown;
  const std::string negative = Refusal(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})");
  EXPECT_NE(negative.find("subscriptions[0].id must be an integer from 0 to 4294967295, got -1"), std::string::npos)
      << negative;
  EXPECT_NE(Refusal(R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})").find("got 4294967296"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})").find("got 1.5"), std::string::npos);
  EXPECT_NE(Refusal(R"({"op":"subscribe","subscriptions":[{"id":1}]})").find("\"channelId\" is missing"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"op":"unsubscribe","subscriptionIds":"1"})").find("must be an array"), std::string::npos);
  EXPECT_NE(Refusal(R"({"op":"getParameters","parameterNames":[1]})").find("parameterNames[0] must be a string"),
            std::string::npos);
  EXPECT_NE(Refusal(R"({"op":"getParameters","parameterNames":[],"id":3})").find("\"id\" must be a string"),
            std::string::npos);
  std::string many = R"({"op":"unsubscribe","subscriptionIds":[)";
  for (std::size_t i = 0; i <= kMaxListEntries; ++i) many += (i ? ",1" : "1");
  many += "]}";
  EXPECT_NE(Refusal(many).find("1001 entries, at most 1000"), std::string::npos);
  const std::string big(kMaxClientMessageBytes + 1, ' ');
  EXPECT_NE(Refusal(big).find("over the limit"), std::string::npos);
  std::string deep(200, '[');
  deep += std::string(200, ']');
  EXPECT_NE(Refusal(deep), "");  // nesting capped before a DOM is built
}

Request UpgradeRequest(const std::string& target, const char* subprotocols) {
  Request request{http::verb::get, target, 11};
  request.set(http::field::host, "127.0.0.1:8080");
  request.set(http::field::connection, "Upgrade");
  request.set(http::field::upgrade, "websocket");
  if (subprotocols) request.set(http::field::sec_websocket_protocol, subprotocols);
  return request;
}

TEST(FoxgloveEndpoint, TheUpgradeMustOfferTheSubprotocolAndTheRateIsBounded) {
  RouterOptions options;
  options.token = "tok";
  Router router({}, {FoxgloveWebSocketRoute({})}, options);
  auto decision = router.Upgrade(UpgradeRequest("/foxglove?token=tok", nullptr));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::bad_request);
  const json body = json::parse(decision.refusal->body());
  EXPECT_EQ(body["error"]["code"], "missing_subprotocol");
  EXPECT_EQ(body["error"]["field"], "Sec-WebSocket-Protocol");
  decision = router.Upgrade(UpgradeRequest("/foxglove?token=tok", "json, foxglove.websocket.v2"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::bad_request);
  // The token is checked first: a stranger learns nothing about the endpoint.
  decision = router.Upgrade(UpgradeRequest("/foxglove", "foxglove.websocket.v1"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::unauthorized);
  decision = router.Upgrade(UpgradeRequest("/foxglove?token=tok", "json,  foxglove.websocket.v1"));
  EXPECT_FALSE(decision.refusal);
  ASSERT_NE(decision.route, nullptr);
  EXPECT_EQ(decision.route->subprotocol, "foxglove.websocket.v1");
  decision = router.Upgrade(UpgradeRequest("/foxglove?token=tok&rate=500", "foxglove.websocket.v1"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(json::parse(decision.refusal->body())["error"]["field"], "rate");
  // The replay's query (without a store the run itself is not looked up).
  EXPECT_FALSE(router.Upgrade(UpgradeRequest("/foxglove?token=tok&replay=1&speed=2.5", "foxglove.websocket.v1")).refusal);
  for (const auto& [query, field] : std::vector<std::pair<std::string, std::string>>{
           {"&replay=abc", "replay"}, {"&replay=-1", "replay"}, {"&replay=1&speed=0", "speed"},
           {"&replay=1&speed=100.5", "speed"}, {"&replay=1&speed=inf", "speed"}, {"&speed=2", "speed"},
           {"&replay=1&rate=30", "rate"}, {"&replay=1&sped=2", "sped"}}) {
    decision = router.Upgrade(UpgradeRequest("/foxglove?token=tok" + query, "foxglove.websocket.v1"));
    ASSERT_TRUE(decision.refusal) << query;
    EXPECT_EQ(decision.refusal->result(), http::status::bad_request) << query;
    EXPECT_EQ(json::parse(decision.refusal->body())["error"]["field"], field) << query;
  }
  // A plain GET of the endpoint says it is one.
  Request plain{http::verb::get, "/foxglove", 11};
  plain.set(http::field::host, "127.0.0.1:8080");
  EXPECT_EQ(router.Handle(plain).result(), http::status::upgrade_required);
}

// A stand-in channel set: one channel "/state" whose payload is {"t": the first value} (the
// layout's "t").
class StandInChannels : public RunChannelSet {
 public:
  const std::vector<LiveChannel>& channels() const override { return channels_; }
  void Messages(std::span<const double> values, std::span<const Eigen::Vector3d> /*horizon*/, bool /*with_static*/,
                std::vector<LiveMessage>& out) override {
    const double t = values.empty() ? 0.0 : values[0];
    out.push_back({0, SimulatedTimeNs(t), json{{"t", t}}.dump()});
  }

 private:
  std::vector<LiveChannel> channels_{{"/state", "wmrlab.State", R"({"type":"object"})"}};
};

// What the session sends, with the posted tasks run on the test thread (the "strand").
struct FakeConnection {
  std::mutex mutex;
  std::deque<std::function<void()>> tasks;
  std::vector<json> texts;
  std::vector<std::string> binaries;

  FoxgloveSessionOutput Output() {
    FoxgloveSessionOutput output;
    output.send_text = [this](std::string text) { texts.push_back(json::parse(text)); };
    output.send_binary = [this](std::string bytes) { binaries.push_back(std::move(bytes)); };
    output.post = [this](std::function<void()> task) {
      std::lock_guard<std::mutex> lock(mutex);
      tasks.push_back(std::move(task));
    };
    output.frames_dropped = [] { return std::uint64_t{0}; };
    output.viewer_key = this;
    return output;
  }
  void Drain() {
    while (true) {
      std::function<void()> task;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (tasks.empty()) return;
        task = std::move(tasks.front());
        tasks.pop_front();
      }
      task();
    }
  }
  const json* Find(const std::string& op, std::size_t from = 0) const {
    for (std::size_t i = from; i < texts.size(); ++i)
      if (texts[i].value("op", "") == op) return &texts[i];
    return nullptr;
  }
};

TEST(FoxgloveSession, AdvertisesARunStreamsItsSamplesRefusesBadInputAndUnadvertisesAtTheEnd) {
  testing::TestServer server;
  server.Start();
  FakeConnection connection;
  FoxgloveSessionOptions options;
  options.runs = &server.runs();
  options.store = &server.store();
  options.channel_sets = [](const json&, const std::vector<std::string>&, const std::vector<std::string>&) {
    return std::make_unique<StandInChannels>();
  };
  options.rate_hz = 120;
  options.version = "test";
  auto session = std::make_shared<FoxgloveSession>(options, connection.Output());
  session->Open();
  ASSERT_FALSE(connection.texts.empty());
  EXPECT_EQ(connection.texts[0]["op"], "serverInfo");

  json scenario = PresetLibrary(std::string(WMRLAB_SOURCE_DIR) + "/presets").Load("kanayama-circle");
  scenario["duration"] = 1.5;
  scenario["realtime_factor"] = 1.0;  // 1.5 s of wall time: frames at the client's rate
  const std::int64_t id = server.runs().Submit(scenario, std::string("kanayama-circle")).id;
  const std::string topic = "/run/" + std::to_string(id) + "/state";

  bool subscribed = false, probed = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!connection.Find("unadvertise") && std::chrono::steady_clock::now() < deadline) {
    session->SyncRuns();
    connection.Drain();
    const json* advertise = connection.Find("advertise");
    if (advertise && !subscribed) {
      ASSERT_EQ((*advertise)["channels"][0]["topic"], topic);
      const std::uint32_t channel = (*advertise)["channels"][0]["id"];
      session->OnText(json{{"op", "subscribe"}, {"subscriptions", {{{"id", 5}, {"channelId", channel}}}}}.dump());
      subscribed = true;
    }
    if (subscribed && !probed && connection.binaries.size() >= 3) {
      const std::size_t before = connection.texts.size();
      session->OnText(R"({"op":"unsubscribe","subscriptionIds":[99]})");
      session->OnText(R"({"op":"subscribe","subscriptions":[{"id":6,"channelId":12345}]})");
      session->OnText(json{{"op", "setParameters"}, {"parameters", {{{"name", "/run/" + std::to_string(id) + "/k1"}, {"value", -1}}}}, {"id", "s"}}.dump());
      session->OnText(R"({"op":"bogus"})");
      session->OnBinary(std::string("\x01\x00\x00\x00\x00", 5));
      std::vector<std::string> statuses;
      for (std::size_t i = before; i < connection.texts.size(); ++i)
        if (connection.texts[i]["op"] == "status" && connection.texts[i]["level"] == 2)
          statuses.push_back(connection.texts[i]["message"]);
      ASSERT_EQ(statuses.size(), 5u);
      EXPECT_NE(statuses[0].find("no subscription with id 99"), std::string::npos) << statuses[0];
      EXPECT_NE(statuses[1].find("channel 12345 is not advertised"), std::string::npos) << statuses[1];
      EXPECT_NE(statuses[2].find("/k1\" = -1: "), std::string::npos) << statuses[2];
      EXPECT_NE(statuses[3].find("unknown op \"bogus\""), std::string::npos) << statuses[3];
      EXPECT_NE(statuses[4].find("clientPublish"), std::string::npos) << statuses[4];
      const json* values = connection.Find("parameterValues", before);
      ASSERT_NE(values, nullptr);  // a refused set with an id is answered with the values that stand
      EXPECT_EQ((*values)["id"], "s");
      EXPECT_EQ((*values)["parameters"][0]["value"], 1.0);
      probed = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(probed);
  const json* unadvertise = connection.Find("unadvertise");
  ASSERT_NE(unadvertise, nullptr);
  EXPECT_EQ(session->advertised_channels(), 0u);
  // At most ~120 frames a second for 1.5 s, and timestamps that only go up.
  ASSERT_GE(connection.binaries.size(), 10u);
  EXPECT_LE(connection.binaries.size(), 250u);
  std::uint64_t last = 0;
  for (const std::string& frame : connection.binaries) {
    ASSERT_GE(frame.size(), 13u);
    EXPECT_EQ(frame[0], 0x01);
    EXPECT_EQ(ReadLittleEndian(frame, 1, 4), 5u);
    const std::uint64_t ns = ReadLittleEndian(frame, 5, 8);
    EXPECT_GT(ns, last);
    last = ns;
    const json payload = json::parse(frame.substr(13));
    EXPECT_EQ(SimulatedTimeNs(payload["t"].get<double>()), ns);
  }
  EXPECT_LE(last, 1'500'000'000u);
  // Ended runs are not joined again.
  const std::size_t texts = connection.texts.size();
  session->SyncRuns();
  connection.Drain();
  EXPECT_EQ(connection.texts.size(), texts);
  session->Close();
}

}  // namespace
}  // namespace wmrlab

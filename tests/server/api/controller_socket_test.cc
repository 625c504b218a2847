// External controllers through the server: over the WebSocket /ws/runs/{id}/control (a Beast
// client in this test speaking the fake law of tests/controllers/external/fake_controller_law.h),
// and as an operator-allowlisted command the server starts for each run and batch member.
// Kanayama's law gives the built-in kanayama's metrics exactly; a misbehaving controller ends
// its run with the right status and the server goes on running the next one.
#include <chrono>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fake_external_controller_path.h"  // generated: WMRLAB_FAKE_EXTERNAL_CONTROLLER
#include "tests/controllers/external/fake_controller_law.h"
#include "tests/server/server_fixture.h"
#include "tests/server/transport/loopback_clients.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using testing::HttpTestClient;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

std::string Fake(const std::string& mode) { return std::string(WMRLAB_FAKE_EXTERNAL_CONTROLLER) + " " + mode; }

json ExternalController(json params = json::object()) {
  json external = {{"period", 0.01}, {"parameters", {{"k1", 1.0}, {"k2", 4.0}, {"k3", 2.0}}}};
  external.merge_patch(params);
  return {{"type", "external"}, {"params", external}};
}

json ExternalRun(json params = json::object()) {
  return {{"preset", "kanayama-circle"}, {"overrides", {{"/controller", ExternalController(std::move(params))}}}};
}

// A controller on the WebSocket, speaking the fake law; throws when the upgrade is refused.
class ControlClient {
 public:
  ControlClient(unsigned short port, std::int64_t run) : ws_(context_) {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout{std::chrono::seconds(10), std::chrono::seconds(20), false});
    ws_.set_option(websocket::stream_base::decorator([](websocket::request_type& request) {
      request.set(beast::http::field::sec_websocket_protocol, "wmrlab.controller.v1");
    }));
    ws_.handshake("127.0.0.1:" + std::to_string(port), "/ws/runs/" + std::to_string(run) + "/control");
  }
  void Write(const std::string& text) { ws_.write(net::buffer(text)); }
  std::string Read(beast::error_code& ec) {
    buffer_.consume(buffer_.size());
    ws_.read(buffer_, ec);
    return ec ? std::string() : beast::buffers_to_string(buffer_.data());
  }
  // Says hello and answers until the end (or `steps` answers, then closes). Returns the steps answered.
  int Serve(testing::FakeControllerLaw& law, int steps = -1, const std::function<void(int)>& on_step = nullptr) {
    Write(*law.Hello());
    int answered = 0;
    for (;;) {
      beast::error_code ec;
      const std::string message = Read(ec);
      if (ec) return answered;
      bool done = false;
      if (auto answer = law.Answer(message, done)) {
        if (steps >= 0 && answered >= steps) {
          ws_.close(websocket::close_code::normal);
          return answered;
        }
        Write(*answer);
        if (on_step) on_step(answered);
        ++answered;
      }
      if (done) return answered;
    }
  }

 private:
  net::io_context context_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
};

// True when a controller connecting to `run` is turned away: the upgrade refused (409), or,
// when it raced another connection's attach, an error frame and the close.
bool Refused(unsigned short port, std::int64_t run) {
  try {
    ControlClient client(port, run);
    beast::error_code ec;
    const std::string frame = client.Read(ec);
    if (ec) return false;
    const json parsed = json::parse(frame);
    return parsed.is_object() && parsed.contains("type") && parsed["type"] == "error";
  } catch (const boost::system::system_error&) {
    return true;
  }
}

class ControllerSocketTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::TestServerOptions options;
    options.runs->controller_commands = {{"fake_kanayama", Fake("kanayama")},
                                         {"fake_silent", Fake("silent")},
                                         {"fake_garbage", Fake("garbage")},
                                         {"fake_exit", Fake("exit")}};
    options.research = true;
    server_.Start(options);
  }

  json Post(const std::string& target, const json& body, int expected = 201) {
    auto response = HttpTestClient(server_.port()).Send(http::verb::post, target, body.dump());
    EXPECT_EQ(response.result_int(), expected) << response.body();
    return json::parse(response.body());
  }
  json Get(const std::string& target) {
    auto response = HttpTestClient(server_.port()).Send(http::verb::get, target);
    EXPECT_EQ(response.result_int(), 200) << response.body();
    return json::parse(response.body());
  }
  json Ended(std::int64_t id) { return Get("/api/runs/" + std::to_string(id) + "?wait=30"); }
  json BuiltInMetrics() {
    const json run = Post("/api/runs", {{"preset", "kanayama-circle"}});
    return Ended(run["id"].get<std::int64_t>())["metrics"];
  }
  static const json* EventOf(const json& run, const std::string& kind) {
    for (const json& event : run["events"])
      if (event["kind"] == kind) return &event;
    return nullptr;
  }

  testing::TestServer server_;
};

TEST_F(ControllerSocketTest, KanayamaOverTheWebSocketEqualsTheBuiltIn) {
  const std::int64_t id = Post("/api/runs", ExternalRun())["id"].get<std::int64_t>();
  ControlClient client(server_.port(), id);
  testing::FakeControllerLaw law("kanayama");
  // One controller per run: a second connection is refused while the first holds the run. Asked
  // once the first has answered its first step, when it surely holds the run (asked right after
  // the first handshake, the second could reach the run first on a loaded machine).
  bool refused = false;
  EXPECT_EQ(client.Serve(law, -1, [&](int step) {
    if (step == 0) refused = Refused(server_.port(), id);
  }), 2001);
  EXPECT_TRUE(refused);
  const json run = Ended(id);
  ASSERT_EQ(run["status"], "finished") << run.dump();
  EXPECT_EQ(run["metrics"]["errors"], BuiltInMetrics()["errors"]);
  const json* hello = EventOf(run, "controller_hello");
  ASSERT_NE(hello, nullptr) << run.dump();
  EXPECT_EQ(hello->at("data")["name"], "fake-kanayama");
  EXPECT_EQ(hello->at("data")["version"], "1.0.0");
}

TEST_F(ControllerSocketTest, APatchedGainReachesTheControllerInTheNextStep) {
  const std::int64_t id = Post("/api/runs", ExternalRun())["id"].get<std::int64_t>();
  ControlClient client(server_.port(), id);
  testing::FakeControllerLaw law("kanayama");
  client.Serve(law, -1, [&](int step) {
    if (step != 100) return;
    auto response = HttpTestClient(server_.port())
                        .Send(http::verb::patch, "/api/runs/" + std::to_string(id) + "/params",
                              json{{"params", {{"parameters", {{"k1", 2.5}}}}}}.dump());
    EXPECT_EQ(response.result_int(), 200) << response.body();
    auto refused = HttpTestClient(server_.port())
                       .Send(http::verb::patch, "/api/runs/" + std::to_string(id) + "/params",
                             json{{"params", {{"parameters", {{"k1", 1000}}}}}}.dump());
    EXPECT_EQ(refused.result_int(), 400) << refused.body();
    EXPECT_NE(refused.body().find("/params/parameters/k1"), std::string::npos) << refused.body();
  });
  EXPECT_EQ(law.last_k1(), 2.5);
  EXPECT_EQ(Ended(id)["status"], "finished");
}

TEST_F(ControllerSocketTest, ASocketClosingMidRunEndsItDisconnected) {
  const std::int64_t id = Post("/api/runs", ExternalRun())["id"].get<std::int64_t>();
  {
    ControlClient client(server_.port(), id);
    testing::FakeControllerLaw law("kanayama");
    EXPECT_EQ(client.Serve(law, 20), 20);
  }
  const json run = Ended(id);
  EXPECT_EQ(run["status"], "controller_failed");
  EXPECT_NE(run["message"].get<std::string>().find("controller disconnected at t = 0.2 s"), std::string::npos)
      << run["message"];
  // Nobody may take the run over afterwards.
  EXPECT_TRUE(Refused(server_.port(), id));
}

TEST_F(ControllerSocketTest, NoControllerWithinTheConnectTimeoutIsAControllerTimeout) {
  const std::int64_t id = Post("/api/runs", ExternalRun({{"connect_timeout_s", 0.3}}))["id"].get<std::int64_t>();
  const json run = Ended(id);
  EXPECT_EQ(run["status"], "controller_timeout");
  EXPECT_NE(run["message"].get<std::string>().find("no hello"), std::string::npos) << run["message"];
}

TEST_F(ControllerSocketTest, AnAllowlistedCommandRunsAndIsRecorded) {
  const std::int64_t id = Post("/api/runs", ExternalRun({{"command", "fake_kanayama"}}))["id"].get<std::int64_t>();
  const json run = Ended(id);
  ASSERT_EQ(run["status"], "finished") << run.dump();
  EXPECT_EQ(run["metrics"]["errors"], BuiltInMetrics()["errors"]);
  const json* hello = EventOf(run, "controller_hello");
  ASSERT_NE(hello, nullptr);
  EXPECT_EQ(hello->at("data")["command"], "fake_kanayama=" + Fake("kanayama"));
  // The stored scenario names the command, so a rerun starts it again.
  EXPECT_EQ(run["scenario"]["controller"]["params"]["command"], "fake_kanayama");
  // A socket cannot take a run whose controller the server starts.
  const std::int64_t other = Post("/api/runs", ExternalRun({{"command", "fake_silent"}, {"timeout_s", 0.2}}))["id"];
  EXPECT_TRUE(Refused(server_.port(), other));
}

TEST_F(ControllerSocketTest, ACommandThatIsNotAllowlistedIsRefusedNamingTheField) {
  const json refused = Post("/api/runs", ExternalRun({{"command", "python3"}}), 400);
  EXPECT_NE(refused.dump().find("/controller/params/command"), std::string::npos) << refused.dump();
  EXPECT_NE(refused.dump().find("fake_kanayama"), std::string::npos) << refused.dump();
}

TEST_F(ControllerSocketTest, MisbehavingControllersEndTheirRunsAndTheServerGoesOn) {
  const std::int64_t silent = Post("/api/runs", ExternalRun({{"command", "fake_silent"}, {"timeout_s", 0.2}}))["id"];
  const std::int64_t garbage = Post("/api/runs", ExternalRun({{"command", "fake_garbage"}}))["id"];
  const std::int64_t gone = Post("/api/runs", ExternalRun({{"command", "fake_exit"}}))["id"];
  EXPECT_EQ(Ended(silent)["status"], "controller_timeout");
  const json bad = Ended(garbage);
  EXPECT_EQ(bad["status"], "controller_failed");
  EXPECT_NE(bad["message"].get<std::string>().find("u[1]"), std::string::npos) << bad["message"];
  const json exited = Ended(gone);
  EXPECT_EQ(exited["status"], "controller_failed");
  EXPECT_NE(exited["message"].get<std::string>().find("disconnected at t = 0.5 s"), std::string::npos) << exited["message"];
  EXPECT_NE(EventOf(exited, "controller_log"), nullptr);
  EXPECT_EQ(Ended(Post("/api/runs", {{"preset", "kanayama-circle"}})["id"])["status"], "finished");
}

TEST_F(ControllerSocketTest, ABatchStartsOneControllerPerMember) {
  const json batch = Post("/api/batches", {{"name", "external k1 sweep"},
                                           {"base", ExternalRun({{"command", "fake_kanayama"}})},
                                           {"mode", "grid"},
                                           {"parameters", {{{"pointer", "/controller/params/parameters/k1"},
                                                            {"values", {0.5, 1.0, 2.0, 4.0}}}}}});
  const std::string target = "/api/batches/" + std::to_string(batch["id"].get<std::int64_t>());
  json state;
  for (int i = 0; i < 300; ++i) {
    state = Get(target);
    if (state["status"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(state["status"], "finished") << state.dump();
  EXPECT_EQ(state["statuses"], json({{"finished", 4}})) << state.dump();
}

TEST_F(ControllerSocketTest, ATuningOfADeclaredGainStartsOneControllerPerTrial) {
  json base = ExternalRun({{"command", "fake_kanayama"}});
  base["overrides"]["/duration"] = 5;
  const json tuning = Post("/api/tunings", {{"name", "external k1 tune"},
                                           {"base", base},
                                           {"gains", {{{"pointer", "/controller/params/parameters/k1"}, {"min", 0.2}, {"max", 5}}}},
                                           {"objective", {{"terms", {{{"metric", "/errors/position_error/itae"}, {"weight", 1}}}}}},
                                           {"algorithm", "bobyqa"},
                                           {"budget", {{"trials", 6}}}});
  const json state = Get("/api/tunings/" + std::to_string(tuning["id"].get<std::int64_t>()) + "?wait=60");
  EXPECT_EQ(state["status"], "finished") << state.dump();
  ASSERT_EQ(state["trials"].size(), 6u) << state.dump();
  for (const json& trial : state["trials"]) EXPECT_EQ(trial["status"], "finished") << trial.dump();
  EXPECT_GT(state["improvement"].get<double>(), 0) << state.dump();  // k1 = 1 is not the best on 5 s
}

}  // namespace
}  // namespace wmrlab

// RunBroadcaster as a plain object: viewers are functions collecting frames.

#include "server/live/broadcaster.h"

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

using json = nlohmann::json;

struct Collected {
  std::vector<std::string> frames;
  int closes = 0;
};

ViewerHandle Collect(const std::shared_ptr<Collected>& into) {
  return {into.get(), [into](Frame frame) { into->frames.push_back(*frame); }, [into] { ++into->closes; }};
}

// A sample frame is open (completed by the session): close it as a session would.
json Parse(const std::string& frame) { return json::parse(frame.back() == ':' ? frame + "0}" : frame); }

class Feeder {
 public:
  explicit Feeder(RunBroadcaster& broadcaster) : broadcaster_(broadcaster) {
    broadcaster_.OnStart(ChannelLayout{{"t", "x"}});
  }
  void Feed(std::uint64_t count, double dt) {
    for (std::uint64_t i = 0; i < count; ++i, ++seq_) {
      values_[0] = static_cast<double>(seq_) * dt;
      values_[1] = 2 * values_[0];
      Sample sample;
      sample.seq = seq_;
      sample.t = values_[0];
      sample.values = values_;
      broadcaster_.OnSample(sample);
    }
  }

 private:
  RunBroadcaster& broadcaster_;
  std::uint64_t seq_ = 0;
  double values_[2] = {0, 0};
};

TEST(RunBroadcaster, HelloWaitsForTheStartThenSamplesAreDecimatedOpenFrames) {
  RunBroadcaster broadcaster(7);
  auto viewer = std::make_shared<Collected>();
  broadcaster.Join(Collect(viewer), 20.0, json{{"id", 7}});
  EXPECT_TRUE(viewer->frames.empty());  // channels unknown before the start
  Feeder feeder(broadcaster);
  ASSERT_EQ(viewer->frames.size(), 1u);
  const json hello = Parse(viewer->frames[0]);
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["run"]["id"], 7);
  EXPECT_EQ(hello["channels"], json::array({"t", "x"}));

  // 20,000 samples as fast as they come, the viewer at 20 Hz: the first sample is due at once,
  // then at most one frame per 50 ms slot of however long the feeding took (a loaded machine
  // only widens the bound), never one frame per sample. The rate itself is bench/'s business.
  const auto start = std::chrono::steady_clock::now();
  feeder.Feed(20000, 0.001);
  const double fed_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::size_t samples = viewer->frames.size() - 1;
  EXPECT_GE(samples, 1u);
  EXPECT_LE(static_cast<double>(samples), 2 + fed_seconds * 20) << fed_seconds << " s";
  EXPECT_LT(samples, 20000u / 2);
  std::uint64_t previous_seq = 0;
  for (std::size_t i = 1; i < viewer->frames.size(); ++i) {
    const json sample = Parse(viewer->frames[i]);
    ASSERT_EQ(sample["type"], "sample");
    if (i > 1) {
      EXPECT_GT(sample["seq"].get<std::uint64_t>(), previous_seq);  // in order, none twice
    }
    previous_seq = sample["seq"].get<std::uint64_t>();
  }
  const std::string& last = viewer->frames.back();
  EXPECT_EQ(last.substr(last.size() - 11), ",\"dropped\":");
  const json frame = Parse(last);
  EXPECT_EQ(frame["type"], "sample");
  EXPECT_DOUBLE_EQ(frame["values"][1].get<double>(), 2 * frame["t"].get<double>());
  EXPECT_FALSE(frame.contains("horizon"));
}

TEST(RunBroadcaster, LateJoinerGetsAtMostTwoThousandEvenlyStridedRowsThenStatusAndClose) {
  RunBroadcaster broadcaster(1);
  Feeder feeder(broadcaster);
  feeder.Feed(10000, 0.01);
  auto late = std::make_shared<Collected>();
  broadcaster.Join(Collect(late), 30.0, json{{"id", 1}});
  ASSERT_EQ(late->frames.size(), 1u);
  const json history = Parse(late->frames[0])["history"];
  EXPECT_TRUE(history["downsampled"].get<bool>());
  const json& t = history["values"]["t"];
  ASSERT_LE(t.size(), kHistoryRows);
  ASSERT_GE(t.size(), kHistoryRows / 2);
  const double step = t[1].get<double>() - t[0].get<double>();
  EXPECT_DOUBLE_EQ(t[0].get<double>(), 0.0);
  for (std::size_t i = 1; i < t.size(); ++i) ASSERT_NEAR(t[i].get<double>() - t[i - 1].get<double>(), step, 1e-9);
  EXPECT_EQ(history["values"]["x"][5], 2 * t[5].get<double>());

  broadcaster.OnEvent(RunEvent{1.5, "params_changed", {{"k1", 2}}});
  RunOutcome outcome;
  outcome.status = RunStatus::kStopped;
  outcome.end_time = 100;
  broadcaster.OnFinish(outcome);
  ASSERT_EQ(late->frames.size(), 3u);
  EXPECT_EQ(Parse(late->frames[1])["kind"], "params_changed");
  EXPECT_EQ(Parse(late->frames[2])["status"], "stopped");
  EXPECT_EQ(late->closes, 1);

  // After the finish: hello, the same status frame, closed.
  auto after = std::make_shared<Collected>();
  broadcaster.Join(Collect(after), 30.0, json{{"id", 1}});
  ASSERT_EQ(after->frames.size(), 2u);
  EXPECT_EQ(Parse(after->frames[0])["live"], false);
  EXPECT_EQ(after->frames[1], late->frames[2]);
  EXPECT_EQ(after->closes, 1);
  EXPECT_EQ(broadcaster.stats().viewers, 0u);
}

TEST(RunBroadcaster, LeaveAndSetRate) {
  RunBroadcaster broadcaster(2);
  Feeder feeder(broadcaster);
  auto a = std::make_shared<Collected>(), b = std::make_shared<Collected>();
  broadcaster.Join(Collect(a), 30.0, json::object());
  broadcaster.Join(Collect(b), 30.0, json::object());
  EXPECT_TRUE(broadcaster.SetRate(a.get(), 5.0));
  broadcaster.Leave(b.get());
  EXPECT_FALSE(broadcaster.SetRate(b.get(), 5.0));
  const auto start = std::chrono::steady_clock::now();
  feeder.Feed(10, 0.01);
  feeder.Feed(10, 0.01);
  const double fed_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(b->frames.size(), 1u);  // hello only: nothing after leaving
  // a: hello, then the first sample at once (a new rate restarts the schedule), then at most one
  // frame per 200 ms slot the feeding took (normally none: 20 samples take microseconds).
  ASSERT_GE(a->frames.size(), 2u);
  EXPECT_EQ(Parse(a->frames[0])["type"], "hello");
  EXPECT_EQ(Parse(a->frames[1])["seq"], 0);
  EXPECT_LE(static_cast<double>(a->frames.size()), 3 + fed_seconds * 5) << fed_seconds << " s";
}

}  // namespace
}  // namespace wmrlab

#include "sim/simulator.h"

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "sim/parameters.h"
#include "sim/unicycle_plant.h"

namespace wmrlab {
namespace {

// A reference standing still at the origin.
class FixedReference final : public Reference {
 public:
  std::string type() const override { return "fixed"; }
  ReferencePoint At(double t) const override {
    ReferencePoint p;
    p.t = t;
    return p;
  }
};

// Commands v = gain·t, ω = 0, counts its calls; fails on request; `gain` is tunable.
class RampController final : public Controller {
 public:
  explicit RampController(double period, double gain = 1.0, int fail_at_call = -1)
      : period_(period), gain_(gain), fail_at_call_(fail_at_call) {}
  std::string type() const override { return "ramp"; }
  double period() const override { return period_; }
  int command_size() const override { return 2; }
  std::vector<ChannelSpec> diagnostic_channels() const override { return {{"calls", "1", "Compute calls so far"}}; }
  void Reset(const Observation&, const ReferencePoint&) override { calls = 0; }
  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    ++calls;
    observed_times.push_back(in.observation.t);
    out.command << gain_ * in.observation.t, 0.0;
    out.diagnostics[0] = calls;
    if (calls == fail_at_call_) {
      out.failed = true;
      out.failure_message = "ramp gave up";
    }
  }
  nlohmann::json parameters() const override { return {{"gain", gain_}}; }
  ValidationIssues ValidateChanges(const nlohmann::json& changes, const std::string& pointer) const override {
    ValidationIssues issues;
    schema_.ApplyChanges(parameters(), changes, pointer, issues);
    return issues;
  }
  void ApplyChanges(const nlohmann::json& changes) override { gain_ = changes.value("gain", gain_); }

  int calls = 0;
  std::vector<double> observed_times;

 private:
  double period_, gain_;
  int fail_at_call_;
  ParameterSchema schema_{Tunable(Positive(Real("gain", 1.0, "m/s^2", "ramp slope")))};
};

class CollectingSink final : public SampleSink {
 public:
  void OnStart(const ChannelLayout& l) override { layout = l; }
  void OnSample(const Sample& s) override {
    rows.emplace_back(s.values.begin(), s.values.end());
    if (stop_after > 0 && rows.size() == static_cast<std::size_t>(stop_after) && simulation) simulation->RequestStop();
    if (change_at > 0 && rows.size() == static_cast<std::size_t>(change_at) && simulation)
      change_issues = simulation->RequestParameterChange({{"gain", 3.0}});
  }
  void OnEvent(const RunEvent& e) override { events.push_back(e); }
  void OnFinish(const RunOutcome& o) override { finished = o; }
  double Value(std::size_t row, const std::string& name) const { return rows.at(row).at(layout.IndexOf(name)); }

  ChannelLayout layout;
  std::vector<std::vector<double>> rows;
  std::vector<RunEvent> events;
  RunOutcome finished;
  Simulation* simulation = nullptr;
  int stop_after = 0, change_at = 0;
  ValidationIssues change_issues;
};

struct Harness {
  RampController* controller = nullptr;
  std::unique_ptr<Simulation> simulation;
};

// `duration` seconds at dt = 0.01 s, every integration step recorded (100 Hz): the setting
// most tests here read sample by sample.
RunSettings EveryStep(double duration) {
  RunSettings config;
  config.duration = duration;
  config.dt = 0.01;
  config.record.rate = 100;
  return config;
}

Harness Make(double period, RunSettings config, double gain = 1.0, int fail_at_call = -1,
             UnicycleParams plant_params = {}) {
  Harness h;
  auto controller = std::make_unique<RampController>(period, gain, fail_at_call);
  h.controller = controller.get();
  h.simulation = std::make_unique<Simulation>(std::make_unique<UnicyclePlant>(plant_params, nlohmann::json::object()),
                                              std::make_unique<FixedReference>(), std::move(controller),
                                              std::vector<std::unique_ptr<Disturbance>>{}, SensorNoise{}, config);
  return h;
}

RunOutcome RunWith(Simulation& simulation, CollectingSink& sink) {
  SampleSink* sinks[] = {&sink};
  sink.simulation = &simulation;
  return simulation.Run(sinks);
}

TEST(Simulation, HoldsTheCommandBetweenControlTicks) {
  RunSettings config = EveryStep(1.0);
  Harness h = Make(0.1, config);
  CollectingSink sink;
  const RunOutcome outcome = RunWith(*h.simulation, sink);
  EXPECT_EQ(outcome.status, RunStatus::kFinished);
  EXPECT_EQ(h.controller->calls, 11);  // t = 0, 0.1, ..., 1.0
  ASSERT_EQ(sink.rows.size(), 101u);
  // Within [0.1, 0.2) the command stays at its value from t = 0.1.
  for (std::size_t k = 10; k < 20; ++k) EXPECT_NEAR(sink.Value(k, "u0"), 0.1, 1e-12) << k;
  EXPECT_NEAR(sink.Value(20, "u0"), 0.2, 1e-12);
  // With v held piecewise constant, x is the exact sum of the held segments: Σ 0.1·k·0.1.
  double expected_x = 0;
  for (int k = 0; k < 10; ++k) expected_x += 0.1 * k * 0.1;
  EXPECT_NEAR(sink.Value(100, "x"), expected_x, 1e-12);
  EXPECT_DOUBLE_EQ(outcome.end_time, 1.0);
}

TEST(Simulation, LayoutNamesPlantInputsReferenceErrorsAndDiagnostics) {
  Harness h = Make(0.1, RunSettings{});
  const auto& names = h.simulation->layout().names;
  const std::vector<std::string> expected = {"t",   "x",     "y",     "theta", "u0",      "u1",   "x_ref", "y_ref",
                                             "theta_ref", "v_ref", "omega_ref", "x_e", "y_e", "theta_e", "calls"};
  EXPECT_EQ(names, expected);
  // Each channel's unit from the same table, the diagnostic's from the controller's declaration.
  const std::vector<std::string> units = {"s", "m", "m", "rad", "m/s", "rad/s", "m",  "m",
                                          "rad", "m/s", "rad/s", "m", "m", "rad", "1"};
  EXPECT_EQ(h.simulation->layout().units, units);
}

TEST(Simulation, RecordsOnlyTheRequestedChannelsAtTheRequestedRate) {
  RunSettings config;
  config.duration = 2.0;
  config.dt = 0.001;
  config.record.rate = 10;
  config.record.channels = {"x", "u0"};
  Harness h = Make(0.01, config);
  CollectingSink sink;
  RunWith(*h.simulation, sink);
  EXPECT_EQ(sink.layout.names, (std::vector<std::string>{"t", "x", "u0"}));
  ASSERT_EQ(sink.rows.size(), 21u);
  EXPECT_NEAR(sink.rows[5][0], 0.5, 1e-12);
}

TEST(Simulation, StopsWithinOneStepOfTheRequest) {
  RunSettings config = EveryStep(100.0);
  Harness h = Make(0.01, config);
  CollectingSink sink;
  sink.stop_after = 50;
  const RunOutcome outcome = RunWith(*h.simulation, sink);
  EXPECT_EQ(outcome.status, RunStatus::kStopped);
  EXPECT_EQ(sink.rows.size(), 50u);
  EXPECT_NEAR(outcome.end_time, 0.49, 1e-9);
  EXPECT_EQ(sink.finished.status, RunStatus::kStopped);
}

TEST(Simulation, DetectsDivergenceAndKeepsWhatCameBefore) {
  RunSettings config = EveryStep(100.0);
  // v = 1e6·t leaves the 10 km bound after a fraction of a second.
  Harness h = Make(0.01, config, 1e6);
  CollectingSink sink;
  const RunOutcome outcome = RunWith(*h.simulation, sink);
  EXPECT_EQ(outcome.status, RunStatus::kDiverged);
  EXPECT_NE(outcome.message.find("bounds"), std::string::npos);
  ASSERT_FALSE(sink.rows.empty());
  EXPECT_LT(outcome.end_time, 1.0);
  // Every recorded state is inside the bound; the one that left it was not recorded.
  for (const auto& row : sink.rows) EXPECT_LT(std::fabs(row[1]), 1e4);
  EXPECT_NEAR(outcome.end_time, sink.rows.back()[0] + 0.01, 1e-9);
  // Metrics are still written, and finite.
  EXPECT_TRUE(outcome.metrics.contains("errors"));
  EXPECT_FALSE(outcome.metrics.dump().find("null") != std::string::npos &&
               outcome.metrics["errors"]["x_e"]["e_max"].is_null());
}

TEST(Simulation, ReportsControllerFailureAsAStatus) {
  RunSettings config;
  config.duration = 10.0;
  config.dt = 0.01;
  Harness h = Make(0.1, config, 1.0, 5);
  CollectingSink sink;
  const RunOutcome outcome = RunWith(*h.simulation, sink);
  EXPECT_EQ(outcome.status, RunStatus::kControllerFailed);
  EXPECT_EQ(outcome.message, "ramp gave up");
  EXPECT_NEAR(outcome.end_time, 0.4, 1e-9);
}

TEST(Simulation, AppliesALiveParameterChangeAtTheNextTickAndRecordsIt) {
  RunSettings config = EveryStep(1.0);
  Harness h = Make(0.1, config);
  CollectingSink sink;
  sink.change_at = 25;  // after the sample at t = 0.24
  RunWith(*h.simulation, sink);
  EXPECT_TRUE(sink.change_issues.empty()) << sink.change_issues.Message();
  ASSERT_EQ(sink.events.size(), 1u);
  EXPECT_EQ(sink.events[0].kind, "params_changed");
  EXPECT_NEAR(sink.events[0].t, 0.3, 1e-12);
  EXPECT_NEAR(sink.Value(29, "u0"), 0.2, 1e-12);      // old gain until the tick at 0.3
  EXPECT_NEAR(sink.Value(30, "u0"), 3.0 * 0.3, 1e-12);  // new gain from it
}

TEST(Simulation, AScheduledChangeReplaysALiveOneSampleForSample) {
  RunSettings config = EveryStep(1.0);
  Harness live = Make(0.1, config);
  CollectingSink live_sink;
  live_sink.change_at = 25;
  RunWith(*live.simulation, live_sink);
  ASSERT_EQ(live_sink.events.size(), 1u);

  Harness replay = Make(0.1, config);
  const ValidationIssues issues =
      replay.simulation->ScheduleParameterChanges({{live_sink.events[0].t, live_sink.events[0].data["params"]}});
  EXPECT_TRUE(issues.empty()) << issues.Message();
  CollectingSink replay_sink;
  RunWith(*replay.simulation, replay_sink);
  EXPECT_EQ(replay_sink.rows, live_sink.rows);
  ASSERT_EQ(replay_sink.events.size(), 1u);
  EXPECT_EQ(replay_sink.events[0].t, live_sink.events[0].t);
  EXPECT_EQ(replay_sink.events[0].data, live_sink.events[0].data);
}

TEST(Simulation, RefusesAScheduledChangeNamingItsIndex) {
  Harness h = Make(0.1, RunSettings{});
  const ValidationIssues issues = h.simulation->ScheduleParameterChanges({{0.5, {{"gain", 2.0}}}, {-1.0, {{"gain", -3.0}}}});
  ASSERT_EQ(issues.size(), 2u);
  EXPECT_EQ(issues.issues()[0].pointer, "/changes/1/t");
  EXPECT_EQ(issues.issues()[1].pointer, "/changes/1/params/gain");
}

TEST(Simulation, RejectsAnInvalidLiveChangeWithTheField) {
  Harness h = Make(0.1, RunSettings{});
  const ValidationIssues bad = h.simulation->RequestParameterChange({{"gain", -1.0}});
  ASSERT_EQ(bad.size(), 1u);
  EXPECT_EQ(bad.issues()[0].Message(), "/params/gain: must be > 0, got -1.0");
  const ValidationIssues unknown = h.simulation->RequestParameterChange({{"k9", 1.0}});
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown.issues()[0].pointer, "/params/k9");
}

TEST(Simulation, SameConfigurationGivesIdenticalSamples) {
  RunSettings config;
  config.duration = 3.0;
  config.dt = 0.001;
  UnicycleParams params;
  params.initial_pose = {0.3, -0.1, 0.5};
  Harness a = Make(0.01, config, 1.0, -1, params), b = Make(0.01, config, 1.0, -1, params);
  CollectingSink sa, sb;
  RunWith(*a.simulation, sa);
  RunWith(*b.simulation, sb);
  ASSERT_EQ(sa.rows.size(), sb.rows.size());
  EXPECT_EQ(sa.rows, sb.rows);
}

TEST(Simulation, PacesToTheRealTimeFactor) {
  RunSettings config;
  config.duration = 0.5;
  config.dt = 0.001;
  config.realtime_factor = 2.0;  // 0.5 s simulated in 0.25 s wall
  Harness h = Make(0.01, config);
  CollectingSink sink;
  const RunOutcome outcome = RunWith(*h.simulation, sink);
  EXPECT_GE(outcome.wall_seconds, 0.24);
}

TEST(Simulation, RefusesAControllerWhoseCommandDoesNotFitThePlant) {
  class WideController final : public Controller {
   public:
    std::string type() const override { return "wide"; }
    double period() const override { return 0; }
    int command_size() const override { return 3; }
    void Reset(const Observation&, const ReferencePoint&) override {}
    void Compute(const ControllerInput&, ControllerOutput&) override {}
    nlohmann::json parameters() const override { return nlohmann::json::object(); }
    ValidationIssues ValidateChanges(const nlohmann::json&, const std::string&) const override { return {}; }
    void ApplyChanges(const nlohmann::json&) override {}
  };
  Simulation simulation(std::make_unique<UnicyclePlant>(UnicycleParams{}, nlohmann::json::object()),
                        std::make_unique<FixedReference>(), std::make_unique<WideController>(), {}, SensorNoise{},
                        RunSettings{});
  const RunOutcome outcome = simulation.Run({});
  EXPECT_EQ(outcome.status, RunStatus::kControllerFailed);
  EXPECT_NE(outcome.message.find("commands 3 inputs"), std::string::npos);
}

}  // namespace
}  // namespace wmrlab

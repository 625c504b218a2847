// From scenario JSON to a running Simulation (controllers/assembly/simulation_builder.h): the checks that
// need built objects, seeding, determinism and divergence. The real plants are used; the
// reference, disturbance and controllers are small test-only entries declared here so that the
// rules are tested whatever the production registries hold.

#include "controllers/assembly/simulation_builder.h"

#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "controllers/models/kanayama_law.h"
#include "sim/sample_recorder.h"

namespace wmrlab {
namespace {

using nlohmann::json;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// x_r = speed·t along the x axis.
class LineReference final : public Reference {
 public:
  explicit LineReference(double speed) : speed_(speed) {}
  std::string type() const override { return "line"; }
  ReferencePoint At(double t) const override {
    ReferencePoint p;
    p.t = t;
    p.pose = {speed_ * t, 0.0, 0.0};
    p.v = speed_;
    p.velocity = {speed_, 0.0};
    return p;
  }

 private:
  double speed_;
};

// A drift on ẏ whose sign depends on the seed and list position, so tests can see both arrive.
class DriftDisturbance final : public Disturbance {
 public:
  DriftDisturbance(double rate, std::uint64_t seed, int index)
      : rate_(rate * NoiseStream(seed, static_cast<std::uint64_t>(index)).Gaussian(0)) {}
  std::string type() const override { return "drift"; }
  void AddTo(double, PlantDisturbance& out) const override { out.pose_rate.y() += rate_; }

 private:
  double rate_;
};

// Kanayama's law with a period, or an open-loop constant command; fixed-size, no allocation.
class TestController final : public Controller {
 public:
  TestController(const json& params, int command_size, bool open_loop)
      : params_(params), command_size_(command_size), open_loop_(open_loop) {}
  std::string type() const override { return open_loop_ ? "constant" : "tracker"; }
  double period() const override { return params_.value("period", 0.0); }
  int command_size() const override { return command_size_; }
  std::vector<ChannelSpec> diagnostic_channels() const override { return {{"ticks", "1"}}; }
  void Reset(const Observation&, const ReferencePoint&) override { ticks_ = 0; }
  void Compute(const ControllerInput& in, ControllerOutput& out) override {
    out.diagnostics[0] = static_cast<double>(++ticks_);
    if (open_loop_) {
      const double v = params_.at("nan_at").get<double>() >= 0 && in.observation.t >= params_.at("nan_at").get<double>()
                           ? std::nan("")
                           : params_.at("v").get<double>();
      out.command.setConstant(v);
      return;
    }
    const Eigen::Vector3d error = TrackingError(in.observation.pose, in.reference.pose);
    const KanayamaGains gains{params_.at("k").get<double>(), params_.at("k").get<double>(),
                              params_.at("k").get<double>()};
    out.command.head<2>() = KanayamaLaw(error, in.reference.v, in.reference.omega, gains);
  }
  json parameters() const override { return params_; }
  ValidationIssues ValidateChanges(const json&, const std::string& pointer) const override {
    ValidationIssues issues;
    issues.Add(pointer, "nothing is tunable");
    return issues;
  }
  void ApplyChanges(const json&) override {}

 private:
  json params_;
  int command_size_;
  bool open_loop_;
  long ticks_ = 0;
};

struct TestCatalogs {
  ReferenceCatalog references;
  DisturbanceCatalog disturbances;
  ControllerCatalog controllers;

  TestCatalogs() {
    references.Add({"line", "straight line along x", ParameterSchema{Real("speed", 0.5, "m/s", "")},
                    [](const json& p) -> std::unique_ptr<Reference> {
                      return std::make_unique<LineReference>(p.at("speed").get<double>());
                    },
                    nullptr});
    disturbances.Add({"drift", "seeded lateral drift", ParameterSchema{Real("rate", 0.01, "m/s", "")},
                      [](const json& p, std::uint64_t seed, int index) -> std::unique_ptr<Disturbance> {
                        return std::make_unique<DriftDisturbance>(p.at("rate").get<double>(), seed, index);
                      },
                      nullptr});
    controllers.Add({"tracker", "Kanayama law",
                     ParameterSchema{Positive(Real("k", 2, "1/s", "")), AtLeast(Real("period", 0.01, "s", ""), 0)},
                     [](const json& p, const ControllerContext&) -> std::unique_ptr<Controller> {
                       return std::make_unique<TestController>(p, 2, false);
                     },
                     nullptr});
    controllers.Add({"constant", "open loop",
                     ParameterSchema{Real("v", 1, "", ""), Real("nan_at", -1, "s", "t from which NaN is sent"),
                                     AtLeast(Real("period", 0.01, "s", ""), 0)},
                     [](const json& p, const ControllerContext&) -> std::unique_ptr<Controller> {
                       return std::make_unique<TestController>(p, 2, true);
                     },
                     nullptr});
    controllers.Add({"three-inputs", "commands one input too many", ParameterSchema{},
                     [](const json& p, const ControllerContext&) -> std::unique_ptr<Controller> {
                       return std::make_unique<TestController>(p, 3, true);
                     },
                     nullptr});
    controllers.Add({"dynamic-only", "refuses kinematic plants", ParameterSchema{},
                     [](const json&, const ControllerContext& context) -> std::unique_ptr<Controller> {
                       throw ValidationError("", "needs a diffdrive plant (it uses the inertia matrix), not " +
                                                     context.plant.type());
                     },
                     nullptr});
    controllers.Add({"broken", "throws from its factory", ParameterSchema{},
                     [](const json&, const ControllerContext&) -> std::unique_ptr<Controller> {
                       throw std::runtime_error("no solver available");
                     },
                     nullptr});
  }
  SimulationCatalogs catalogs() const { return {Plants(), references, disturbances, controllers}; }
};

json TrackingScenario() {
  return json::parse(R"({
    "name": "line tracking",
    "plant": {"type": "unicycle", "params": {"initial_pose": [0, 0.3, 0.2]}},
    "reference": {"type": "line", "params": {"speed": 0.5}},
    "controller": {"type": "tracker", "params": {"k": 2, "period": 0.01}},
    "disturbances": [{"type": "drift"}],
    "sensor_noise": {"position_std": 0.002, "heading_std": 0.001},
    "duration": 5, "dt": 0.001, "seed": 11
  })");
}

class SimulationBuilderTest : public ::testing::Test {
 protected:
  std::vector<std::string> Messages(const json& input) {
    try {
      ParseScenario(input, registries_.catalogs());
    } catch (const ValidationError& error) {
      std::vector<std::string> messages;
      for (const auto& issue : error.issues()) messages.push_back(issue.Message());
      return messages;
    }
    return {};
  }
  // Parses, builds and runs `input`, recording every sample.
  RunOutcome Run(const json& input, SampleRecorder& recorder) {
    const Scenario scenario = ParseScenario(input, registries_.catalogs());
    auto simulation = BuildSimulation(scenario, registries_.catalogs());
    SampleSink* sinks[] = {&recorder};
    return simulation->Run(sinks);
  }

  TestCatalogs registries_;
};

TEST_F(SimulationBuilderTest, BuildsAndRunsAValidScenario) {
  SampleRecorder recorder;
  const RunOutcome outcome = Run(TrackingScenario(), recorder);
  EXPECT_EQ(outcome.status, RunStatus::kFinished) << outcome.message;
  EXPECT_DOUBLE_EQ(outcome.end_time, 5.0);
  EXPECT_EQ(outcome.steps, 5000u);
  const auto& names = recorder.layout().names;
  ASSERT_GE(names.size(), 6u);
  EXPECT_THAT(std::vector<std::string>(names.begin(), names.begin() + 6), ElementsAre("t", "x", "y", "theta", "u0", "u1"));
  EXPECT_GE(recorder.layout().IndexOf("ticks"), 0);
  // Recorded once per control tick (record.rate 0): 5 s at 0.01 s, plus t = 0.
  EXPECT_EQ(recorder.size(), 501u);
  // The closed loop tracks despite noise and drift: the lateral error shrinks from 0.3 m.
  const auto y = recorder.Column("y");  // the reference runs along y = 0
  EXPECT_DOUBLE_EQ(y.front(), 0.3);
  EXPECT_LT(std::fabs(y.back()), 0.1);
}

TEST_F(SimulationBuilderTest, RecordsOnlyTheChannelsAsked) {
  json input = TrackingScenario();
  input["record"] = {{"rate", 100}, {"channels", {"x", "u1"}}};
  SampleRecorder recorder;
  Run(input, recorder);
  EXPECT_THAT(recorder.layout().names, ElementsAre("t", "x", "u1"));
  EXPECT_EQ(recorder.size(), 501u);
}

TEST_F(SimulationBuilderTest, RejectsControlPeriodShorterThanDt) {
  json input = TrackingScenario();
  input["dt"] = 0.01;
  input["controller"]["params"]["period"] = 0.001;
  EXPECT_THAT(Messages(input), ElementsAre("/controller/params/period: the control period must be >= dt (0.01 s) "
                                           "or 0 (every step), got 0.001 s"));
  input["controller"]["params"]["period"] = 0;  // every step
  EXPECT_THAT(Messages(input), ElementsAre());
}

TEST_F(SimulationBuilderTest, RejectsUnknownRecordChannel) {
  json input = TrackingScenario();
  input["record"] = {{"channels", {"x", "altitude"}}};
  const auto messages = Messages(input);
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_THAT(messages[0], HasSubstr("/record/channels/1: must be a channel of this simulation (t, x, y, theta, u0"));
  EXPECT_THAT(messages[0], HasSubstr("ticks)"));
  EXPECT_THAT(messages[0], ::testing::EndsWith(", got \"altitude\""));
}

TEST_F(SimulationBuilderTest, ReportsAFactoryRefusalUnderTheController) {
  json input = TrackingScenario();
  input["controller"] = {{"type", "dynamic-only"}};
  EXPECT_THAT(Messages(input),
              ElementsAre("/controller: needs a diffdrive plant (it uses the inertia matrix), not unicycle"));
  input["controller"] = {{"type", "broken"}};
  EXPECT_THAT(Messages(input), ElementsAre("/controller: could not be built: no solver available"));
}

TEST_F(SimulationBuilderTest, RejectsControllerThatDoesNotFitThePlant) {
  json input = TrackingScenario();
  input["controller"] = {{"type", "three-inputs"}};
  EXPECT_THAT(Messages(input),
              ElementsAre("/controller/type: must command the plant's 2 inputs (unicycle), got \"three-inputs\", "
                          "which commands 3"));
}

TEST_F(SimulationBuilderTest, BuildChecksComeWithTheOtherProblems) {
  json input = TrackingScenario();
  input["seed"] = -1;
  input["record"] = {{"channels", {"speed"}}};
  input["dt"] = 0.02;
  const auto messages = Messages(input);
  ASSERT_EQ(messages.size(), 3u);
  EXPECT_EQ(messages[0], "/seed: must be an integer in [0, 9007199254740992], got -1");
  EXPECT_THAT(messages[1], HasSubstr("/controller/params/period: the control period must be >= dt (0.02 s)"));
  EXPECT_THAT(messages[2], HasSubstr("/record/channels/0: must be a channel of this simulation"));
}

TEST_F(SimulationBuilderTest, BuildSimulationChecksAScenarioMadeInCode) {
  Scenario scenario = ParseScenario(TrackingScenario(), registries_.catalogs());
  scenario.duration = -3;
  scenario.controller.params["k"] = 0;
  try {
    BuildSimulation(scenario, registries_.catalogs());
    FAIL() << "expected a ValidationError";
  } catch (const ValidationError& error) {
    EXPECT_THAT(std::string(error.what()), HasSubstr("/controller/params/k: must be > 0, got 0"));
    EXPECT_THAT(std::string(error.what()), HasSubstr("/duration: must be in (0, 86400] s, got -3"));
  }
}

// --- determinism -------------------------------------------------------------------------

bool BitIdentical(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST_F(SimulationBuilderTest, SameScenarioAndSeedGiveBitIdenticalSamples) {
  SampleRecorder first, second;
  const RunOutcome a = Run(TrackingScenario(), first);
  const RunOutcome b = Run(TrackingScenario(), second);
  ASSERT_GT(first.size(), 100u);
  EXPECT_TRUE(BitIdentical(first.values(), second.values()));
  EXPECT_EQ(a.metrics.dump(), b.metrics.dump());
}

TEST_F(SimulationBuilderTest, AnotherSeedChangesANoisyRun) {
  json other = TrackingScenario();
  other["seed"] = 12;
  SampleRecorder first, second;
  Run(TrackingScenario(), first);
  Run(other, second);
  ASSERT_EQ(first.size(), second.size());
  EXPECT_FALSE(BitIdentical(first.values(), second.values()));
  // Same start: the first sample's true state is seed-independent.
  EXPECT_EQ(first.row(0)[1], second.row(0)[1]);
}

TEST_F(SimulationBuilderTest, WithoutNoiseTheSeedChangesNothing) {
  json a = TrackingScenario(), b = TrackingScenario();
  for (json* input : {&a, &b}) {
    input->erase("sensor_noise");
    input->erase("disturbances");
  }
  b["seed"] = 999;
  SampleRecorder first, second;
  Run(a, first);
  Run(b, second);
  EXPECT_TRUE(BitIdentical(first.values(), second.values()));
}

TEST_F(SimulationBuilderTest, EachDisturbanceGetsTheSeedAndItsPosition) {
  // Two drifts of one scenario draw different streams; the same list under another seed differs.
  json input = TrackingScenario();
  input.erase("sensor_noise");
  input["controller"] = {{"type", "constant"}, {"params", {{"v", 0}}}};
  input["disturbances"] = {{{"type", "drift"}}};
  SampleRecorder one;
  Run(input, one);
  input["disturbances"] = {{{"type", "drift"}, {"params", {{"rate", 0}}}}, {{"type", "drift"}}};
  SampleRecorder second_slot;
  Run(input, second_slot);
  EXPECT_NE(one.Column("y").back(), second_slot.Column("y").back());
}

// --- divergence --------------------------------------------------------------------------

TEST_F(SimulationBuilderTest, HugeCommandEndsTheRunAsDivergedKeepingEarlierSamples) {
  json input = TrackingScenario();
  input["controller"] = {{"type", "constant"}, {"params", {{"v", 1e300}, {"period", 0}}}};
  input["record"] = {{"rate", 1000}};
  SampleRecorder recorder;
  const RunOutcome outcome = Run(input, recorder);
  EXPECT_EQ(outcome.status, RunStatus::kDiverged);
  EXPECT_FALSE(outcome.message.empty());
  // The first step already leaves the bounds: the loop stops there, after the t = 0 sample.
  EXPECT_LE(outcome.steps, 1u);
  EXPECT_LE(outcome.end_time, 0.001 + 1e-12);
  ASSERT_GE(recorder.size(), 1u);
  for (double value : recorder.Column("x")) EXPECT_TRUE(std::isfinite(value));
  // The metrics stay writable JSON.
  EXPECT_NO_THROW((void)outcome.metrics.dump());
}

TEST_F(SimulationBuilderTest, NanCommandEndsTheRunAsDivergedWithinOneStep) {
  json input = TrackingScenario();
  input["controller"] = {{"type", "constant"}, {"params", {{"v", 0.1}, {"nan_at", 1.0}, {"period", 0}}}};
  input["record"] = {{"rate", 1000}};
  SampleRecorder recorder;
  const RunOutcome outcome = Run(input, recorder);
  EXPECT_EQ(outcome.status, RunStatus::kDiverged);
  EXPECT_NEAR(outcome.end_time, 1.001, 1e-9);
  // Samples up to t = 1 were kept (1001 of them), and every recorded state is finite.
  EXPECT_EQ(recorder.size(), 1001u);
  for (double value : recorder.Column("x")) EXPECT_TRUE(std::isfinite(value));
  ASSERT_TRUE(recorder.outcome().has_value());
  EXPECT_EQ(recorder.outcome()->status, RunStatus::kDiverged);
}

}  // namespace
}  // namespace wmrlab

// Determinism and divergence through the production path: ParseScenario + BuildSimulation with
// the built-in registries, a dynamic plant, a cascade, seeded noise and seeded disturbances.
// Every comparison is of the whole recorded series, bit for bit (memcmp: NaN-safe).

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "controllers/assembly/simulation_builder.h"
#include "sim/sample_recorder.h"
#include "tests/controllers/closed_loop_run.h"

namespace wmrlab {
namespace {

using nlohmann::json;

// Paper 000's platform under Kanayama + computed torque, with every seeded source switched on:
// sensor noise on pose and velocity, and a Gaussian torque disturbance.
json NoisyCascade() {
  return json::parse(R"({
    "name": "noisy cascade",
    "plant": {"type": "diffdrive", "params": {"initial_pose": [1.2, 0.1, 1.5]}},
    "reference": {"type": "circle", "params": {"center": [0, 0], "radius": 1, "rate": 0.3}},
    "controller": {"type": "cascade", "params": {
      "outer": {"type": "kanayama", "params": {"period": 0.01}},
      "inner": {"type": "computed-torque", "params": {}}}},
    "disturbances": [{"type": "gaussian", "params": {"std": 0.2, "hold": 0.02}},
                     {"type": "paper000-torque"}],
    "sensor_noise": {"position_std": 0.002, "heading_std": 0.002, "velocity_std": 0.01},
    "duration": 4, "dt": 0.001, "seed": 42,
    "record": {"rate": 1000}
  })");
}

struct Recorded {
  RunOutcome outcome;
  SampleRecorder samples;
};

void RunScenario(const json& input, Recorded& out) {
  auto simulation = BuildSimulation(ParseScenario(input));
  SampleSink* sinks[] = {&out.samples};
  out.outcome = simulation->Run(sinks);
}

bool BitIdentical(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(Determinism, SameScenarioAndSeedGiveBitIdenticalSamples) {
  Recorded first, second;
  RunScenario(NoisyCascade(), first);
  RunScenario(NoisyCascade(), second);
  ASSERT_EQ(first.outcome.status, RunStatus::kFinished) << first.outcome.message;
  EXPECT_EQ(first.samples.size(), 4001u);
  EXPECT_TRUE(BitIdentical(first.samples.values(), second.samples.values()));
  EXPECT_EQ(first.outcome.metrics, second.outcome.metrics);
}

// The original JSON straight into the components, with no Scenario and no ToJson on the way:
// each spec resolved by its own registry, the loop's settings and the sensor noise read from
// the JSON as written.
void RunDirectly(const json& input, Recorded& out) {
  const std::uint64_t seed = input.at("seed").get<std::uint64_t>();
  const double dt = input.at("dt").get<double>();
  auto plant = testing::MakePlant(input.at("plant"));
  auto controller = testing::MakeController(input.at("controller"), *plant, dt, seed);
  ValidationIssues issues;
  const json reference = References().ResolveSpec(input.at("reference"), "/reference", issues);
  std::vector<std::unique_ptr<Disturbance>> disturbances;
  for (std::size_t i = 0; i < input.at("disturbances").size(); ++i) {
    const json d = Disturbances().ResolveSpec(input["disturbances"][i], "/disturbances/" + std::to_string(i), issues);
    issues.ThrowIfAny();
    disturbances.push_back(Disturbances().Find(d["type"])->make(d["params"], seed, static_cast<int>(i)));
  }
  issues.ThrowIfAny();
  const json& noise_json = input.at("sensor_noise");
  SensorNoise noise;
  noise.position_std = noise_json.at("position_std").get<double>();
  noise.heading_std = noise_json.at("heading_std").get<double>();
  noise.velocity_std = noise_json.at("velocity_std").get<double>();
  noise.stream = NoiseStream(seed, kSensorNoiseStream);
  RunSettings config;
  config.duration = input.at("duration").get<double>();
  config.dt = dt;
  config.seed = seed;
  config.record.rate = input.at("record").at("rate").get<double>();
  Simulation simulation(std::move(plant), References().Find(reference["type"])->make(reference["params"]),
                        std::move(controller), std::move(disturbances), noise, config);
  SampleSink* sinks[] = {&out.samples};
  out.outcome = simulation.Run(sinks);
}

TEST(Determinism, TheCanonicalFormRunsTheSameAsTheOriginal) {
  // What the server stores (ToJson of the parsed scenario), run through the production path,
  // must give the run the original JSON describes, built without any canonical form: a field
  // ToJson dropped or rounded (a noise std, a disturbance's hold, the record rate, the seed)
  // makes the two differ.
  const json canonical = ToJson(ParseScenario(NoisyCascade()));
  ASSERT_NE(canonical, NoisyCascade());  // defaults written out: the two texts are not the same
  Recorded original, replayed;
  RunDirectly(NoisyCascade(), original);
  RunScenario(canonical, replayed);
  ASSERT_EQ(original.outcome.status, RunStatus::kFinished) << original.outcome.message;
  EXPECT_EQ(original.samples.size(), 4001u);
  EXPECT_EQ(original.samples.layout().names, replayed.samples.layout().names);
  EXPECT_TRUE(BitIdentical(original.samples.values(), replayed.samples.values()));
}

TEST(Determinism, AnotherSeedGivesAnotherNoisyRun) {
  json other = NoisyCascade();
  other["seed"] = 43;
  Recorded first, second;
  RunScenario(NoisyCascade(), first);
  RunScenario(other, second);
  ASSERT_EQ(first.samples.size(), second.samples.size());
  EXPECT_FALSE(BitIdentical(first.samples.values(), second.samples.values()));
  // Both still track: noise changes the path, not the outcome.
  EXPECT_EQ(second.outcome.status, RunStatus::kFinished);
  const auto x_a = first.samples.Column("x"), x_b = second.samples.Column("x");
  EXPECT_EQ(x_a.front(), x_b.front());  // same start
  EXPECT_NE(x_a.back(), x_b.back());
}

TEST(Divergence, HugeOpenLoopTorqueEndsAsDivergedWithinOneStep) {
  json input = NoisyCascade();
  input["controller"] = json::parse(R"({"type": "open-loop", "params": {"commands": [[0, 1, 1], [1, 1e300, -1e300]]}})");
  Recorded run;
  RunScenario(input, run);
  EXPECT_EQ(run.outcome.status, RunStatus::kDiverged);
  // The torque switches at t = 1 s; the step from 1.000 to 1.001 leaves the bounds.
  EXPECT_NEAR(run.outcome.end_time, 1.001, 1e-9);
  EXPECT_EQ(run.outcome.steps, 1000u);
  ASSERT_EQ(run.samples.size(), 1001u);  // t = 0 .. 1.000, all kept
  for (double v : run.samples.values()) ASSERT_TRUE(std::isfinite(v));
  EXPECT_NO_THROW((void)run.outcome.metrics.dump());
}

}  // namespace
}  // namespace wmrlab

#pragma once
// Test helper: builds a run from catalog specs (as a scenario would) and records every sample.

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "controllers/controller_catalog.h"
#include "sim/catalog.h"
#include "sim/simulator.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab::testing {

struct RecordedRun {
  RunOutcome outcome;
  ChannelLayout layout;
  std::vector<std::vector<double>> rows;
  std::vector<std::size_t> predicted_pose_counts;  // per sample

  double Value(std::size_t row, const std::string& name) const {
    const int index = layout.IndexOf(name);
    EXPECT_GE(index, 0) << "no channel " << name;
    return index < 0 ? std::nan("") : rows.at(row).at(static_cast<std::size_t>(index));
  }
  double Last(const std::string& name) const { return Value(rows.size() - 1, name); }
  // Largest |channel| over the samples with t >= from.
  double MaxAbs(const std::string& name, double from = 0.0) const {
    double peak = 0;
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (Value(i, "t") >= from) peak = std::max(peak, std::fabs(Value(i, name)));
    return peak;
  }
  double MaxPositionError(double from = 0.0) const {
    double peak = 0;
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (Value(i, "t") >= from) peak = std::max(peak, std::hypot(Value(i, "x_e"), Value(i, "y_e")));
    return peak;
  }
};

class RecordingSink final : public SampleSink {
 public:
  explicit RecordingSink(RecordedRun& run) : run_(run) {}
  void OnStart(const ChannelLayout& layout) override { run_.layout = layout; }
  void OnSample(const Sample& sample) override {
    run_.rows.emplace_back(sample.values.begin(), sample.values.end());
    run_.predicted_pose_counts.push_back(sample.predicted_poses.size());
  }
  void OnFinish(const RunOutcome& outcome) override { run_.outcome = outcome; }

 private:
  RecordedRun& run_;
};

// An output sized as the loop sizes it, for tests that call Compute directly.
inline ControllerOutput SizedOutput(const Controller& controller) {
  ControllerOutput out;
  out.command = Eigen::VectorXd::Zero(controller.command_size());
  out.diagnostics = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(controller.diagnostic_channels().size()));
  return out;
}

// Resolves and builds the controller for `plant` (throws ValidationError like a scenario would).
inline std::unique_ptr<Controller> MakeController(const nlohmann::json& spec, const Plant& plant, double dt = 1e-3,
                                                  std::uint64_t seed = 1) {
  ValidationIssues issues;
  const nlohmann::json resolved = Controllers().ResolveSpec(spec, "/controller", issues);
  issues.ThrowIfAny();
  return MakeController(*Controllers().Find(resolved["type"]), resolved["params"], ControllerContext{plant, dt, seed});
}

inline std::unique_ptr<Plant> MakePlant(const nlohmann::json& spec) {
  ValidationIssues issues;
  const nlohmann::json resolved = Plants().ResolveSpec(spec, "/plant", issues);
  issues.ThrowIfAny();
  return Plants().Find(resolved["type"])->make(resolved["params"]);
}

// The ValidationError message of building `controller_spec` for the plant `plant_spec` (its
// issues one per line), or "" when it builds: for the tests of what a controller refuses.
inline std::string Refusal(const nlohmann::json& controller_spec, const nlohmann::json& plant_spec) {
  const auto plant = MakePlant(plant_spec);
  try {
    MakeController(controller_spec, *plant);
  } catch (const ValidationError& error) {
    return error.what();
  }
  return "";
}

inline RecordedRun RunClosedLoop(const nlohmann::json& plant_spec, const nlohmann::json& reference_spec,
                                 const nlohmann::json& controller_spec, const nlohmann::json& disturbance_specs,
                                 double duration, double dt = 1e-3, double record_rate = 0.0, std::uint64_t seed = 1) {
  ValidationIssues issues;
  auto plant = MakePlant(plant_spec);
  const nlohmann::json reference = References().ResolveSpec(reference_spec, "/reference", issues);
  std::vector<std::unique_ptr<Disturbance>> disturbances;
  for (std::size_t i = 0; i < disturbance_specs.size(); ++i) {
    const nlohmann::json d =
        Disturbances().ResolveSpec(disturbance_specs[i], "/disturbances/" + std::to_string(i), issues);
    issues.ThrowIfAny();
    disturbances.push_back(Disturbances().Find(d["type"])->make(d["params"], seed, static_cast<int>(i)));
  }
  issues.ThrowIfAny();
  auto controller = MakeController(controller_spec, *plant, dt, seed);
  RunSettings config;
  config.duration = duration;
  config.dt = dt;
  config.seed = seed;
  config.record.rate = record_rate;
  Simulation simulation(std::move(plant), References().Find(reference["type"])->make(reference["params"]),
                        std::move(controller), std::move(disturbances), SensorNoise{}, config);
  RecordedRun run;
  RecordingSink sink(run);
  SampleSink* sinks[] = {&sink};
  simulation.Run(sinks);
  return run;
}

// Runs presets/<name>.json as written (noise-free presets only: the sensor noise streams are
// the scenario builder's business).
// `patch` (an RFC 7386 merge patch) changes the preset first, e.g. to swap a solver.
inline RecordedRun RunPreset(const std::string& name, const nlohmann::json& patch = nullptr) {
  std::ifstream file(std::string(WMRLAB_SOURCE_DIR) + "/presets/" + name + ".json");
  EXPECT_TRUE(file.good()) << name;
  nlohmann::json preset = nlohmann::json::parse(file);
  if (!patch.is_null()) preset.merge_patch(patch);
  const nlohmann::json noise = preset.value("sensor_noise", nlohmann::json::object());
  for (const auto& [key, value] : noise.items())
    EXPECT_EQ(value, 0) << "RunPreset handles noise-free presets only: " << key;
  return RunClosedLoop(preset.at("plant"), preset.at("reference"), preset.at("controller"),
                       preset.value("disturbances", nlohmann::json::array()), preset.at("duration").get<double>(),
                       preset.at("dt").get<double>(), preset.at("record").value("rate", 0.0),
                       preset.value("seed", std::uint64_t{1}));
}

}  // namespace wmrlab::testing

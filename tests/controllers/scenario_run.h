#pragma once
// Test helper: runs a scenario (a preset file, possibly with sensor noise) through the production
// scenario parser and simulation builder, recording every sample.

#include <cmath>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "tests/controllers/closed_loop_run.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab::testing {

inline nlohmann::json LoadPreset(const std::string& name) {
  std::ifstream file(std::string(WMRLAB_SOURCE_DIR) + "/presets/" + name + ".json");
  EXPECT_TRUE(file.good()) << name;
  return nlohmann::json::parse(file);
}

inline RecordedRun RunScenario(const nlohmann::json& scenario_json) {
  const Scenario scenario = ParseScenario(scenario_json);
  auto simulation = BuildSimulation(scenario);
  RecordedRun run;
  RecordingSink sink(run);
  SampleSink* sinks[] = {&sink};
  simulation->Run(sinks);
  return run;
}

// RMS, largest |value| and final |value| of a recorded channel over the samples with t >= from.
struct ChannelFigures {
  double rms = 0, max = 0, final = 0;
};

inline ChannelFigures Figures(const RecordedRun& run, const std::string& name, double from = 0.0) {
  ChannelFigures f;
  double sum = 0;
  int count = 0;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    if (run.Value(i, "t") < from) continue;
    const double value = run.Value(i, name);
    sum += value * value;
    f.max = std::max(f.max, std::fabs(value));
    ++count;
  }
  f.rms = count > 0 ? std::sqrt(sum / count) : 0.0;
  f.final = std::fabs(run.Last(name));
  return f;
}

// The same for the difference of two channels (an estimate against its truth).
inline ChannelFigures DifferenceFigures(const RecordedRun& run, const std::string& a, const std::string& b,
                                        double from = 0.0) {
  ChannelFigures f;
  double sum = 0;
  int count = 0;
  for (std::size_t i = 0; i < run.rows.size(); ++i) {
    if (run.Value(i, "t") < from) continue;
    const double value = run.Value(i, a) - run.Value(i, b);
    sum += value * value;
    f.max = std::max(f.max, std::fabs(value));
    ++count;
  }
  f.rms = count > 0 ? std::sqrt(sum / count) : 0.0;
  f.final = std::fabs(run.Last(a) - run.Last(b));
  return f;
}

}  // namespace wmrlab::testing
